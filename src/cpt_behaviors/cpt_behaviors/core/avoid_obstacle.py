"""Avoid-Obstacle: the top subsumption layer — steer around sonar contacts, escape when stuck.

After Li & Carter 2006 and the field-test lesson of Li et al. Sec. VI: rocks are seen by the sonar
and avoided by choosing the free heading closest to the one the lower layers want; kelp is *not*
seen by the sonar, so it is detected by its effect — no progress over ground despite a commanded
speed, with the measured current telling drift from blockage — and escaped by backing out along
the track the vehicle came in on. The place where the vehicle got stuck is then remembered as a
virtual (soft) obstacle, so the steering goes around the kelp bed instead of back into it.

Inputs: ``Sensing`` (navigation pose, measured current), an optional :class:`SonarScan`
(sensor_msgs/LaserScan fields, base_link angles) and the last command the vehicle was given
(:meth:`AvoidObstacle.notify_command`, the arbiter's output — /cpt/guidance in the graph).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .geometry import wrap_angle
from .types import Command, Sensing

__all__ = ["AvoidObstacle", "AvoidObstacleParams", "SonarScan", "StuckDetector"]

NAME = "avoid_obstacle"


@dataclass(frozen=True)
class SonarScan:
    """One sonar sweep, as sensor_msgs/LaserScan: beam i at ``angle_min + i·angle_increment`` (rad,
    relative to the vehicle's yaw); ``ranges`` in m, +inf (or > range_max, or NaN) = no return."""

    angle_min: float
    angle_increment: float
    ranges: tuple[float, ...]
    range_max: float = math.inf

    def points(self, x: float, y: float, yaw: float) -> np.ndarray:
        """Map-frame (n, 2) positions of the valid returns seen from pose (x, y, yaw)."""
        r = np.asarray(self.ranges, dtype=float)
        a = yaw + self.angle_min + self.angle_increment * np.arange(r.size)
        ok = np.isfinite(r) & (r <= self.range_max) & (r >= 0.0)
        return np.column_stack([x + r[ok] * np.cos(a[ok]), y + r[ok] * np.sin(a[ok])])


@dataclass(frozen=True)
class AvoidObstacleParams:
    """Parameters of Avoid-Obstacle (m, s, rad, m/s).

    Attributes
    ----------
    safety_distance : a contact closer than this along the direction of travel (within the
        corridor) activates the behavior. Default 8.0: 4 s at 2 m/s, twice the room a 2 m turn
        radius (2 m/s at 1 rad/s) needs to turn 90°.
    release_distance : while active, the wanted heading must be free this far before the behavior
        lets go, and the chosen heading must be free this far (hysteresis). Default 12.0.
    clearance : half-width of the corridor that must be free along a heading. Default 3.0:
        the turn radius plus 1 m of margin, so the vehicle passes a rock with room for a turn.
    heading_step : spacing of the candidate headings, rad. Default 5°.
    contact_memory : s, sonar returns are remembered (map frame) this long, so a rock that left
        the ±90° field of view while passing it is still avoided. Default 10.0.
    max_contacts : remembered returns at most (oldest dropped). Default 3000 (10 s of 61 beams at 5 Hz).
    speed : speed while steering around, m/s; None = the wanted speed. Default None.
    stuck_window : s of track over which progress is judged. Default 4.0 (8 m at 2 m/s: noise in the
        navigation and turns average out; a trapped vehicle is found within 4 s).
    progress_ratio : stuck when the made-good displacement falls short of the expected one by more
        than this fraction of it. Default 0.5 (kelp's ×0.3 speed, a blocked vehicle's 0, are caught;
        a 20 % speed-loop error is not).
    min_expected_speed : below this expected ground speed (m/s) progress says nothing (e.g. heading
        into an equal current through water). Default 0.5.
    speed_over_ground : True if the guidance holds the commanded speed over ground (the simulator's
        ``vehicle.speed_mode: ground``); False if through water, when the measured current is added
        to the expected ground velocity. Default True.
    escape_duration : s, longest escape manoeuvre. Default 12.0.
    escape_speed : m/s. Default 2.0.
    soft_radius : m, a stuck point becomes a virtual obstacle of this radius (a kelp bed's extent;
        the sonar cannot tell). Default 10.0.
    max_soft : virtual obstacles kept (oldest dropped). Default 16.
    track_memory : s of own track kept to back out along. Default 60.0.
    """

    safety_distance: float = 8.0
    release_distance: float = 12.0
    clearance: float = 3.0
    heading_step: float = math.radians(5.0)
    contact_memory: float = 10.0
    max_contacts: int = 3000
    speed: float | None = None
    stuck_window: float = 4.0
    progress_ratio: float = 0.5
    min_expected_speed: float = 0.5
    speed_over_ground: bool = True
    escape_duration: float = 12.0
    escape_speed: float = 2.0
    soft_radius: float = 10.0
    max_soft: int = 16
    track_memory: float = 60.0


class StuckDetector:
    """No progress over ground despite a commanded speed, drift explained by the measured current.

    Over the last ``stuck_window`` s: expected displacement E = Σ (speed·(cos ψ, sin ψ) [+ current
    if through water])·Δt from the commands in effect; made-good D from navigation. Stuck when
    |E| ≥ min_expected_speed·window and the shortfall along E, (E − D)·Ê, exceeds progress_ratio·|E|.
    """

    def __init__(self, params: AvoidObstacleParams) -> None:
        self.params = params
        self.reset()

    def reset(self) -> None:
        # (t, x, y, EX, EY): navigation position and the cumulative expected displacement up to t
        self._hist: deque[tuple[float, float, float, float, float]] = deque()
        self._prev: tuple[float, float, float] | None = None  # yaw, u, v of the previous tick

    def update(self, s: Sensing, speed_cmd: float) -> bool:
        """Feed one tick (``speed_cmd``: the speed commanded since the previous tick); True if stuck."""
        p = self.params
        if self._hist:
            t0, _, _, ex, ey = self._hist[-1]
            dt = s.t - t0
            if dt <= 0.0:
                return False
            yaw0, u0, v0 = self._prev
            ex += speed_cmd * math.cos(yaw0) * dt
            ey += speed_cmd * math.sin(yaw0) * dt
            if not p.speed_over_ground and math.isfinite(u0) and math.isfinite(v0):
                ex, ey = ex + u0 * dt, ey + v0 * dt  # through water the vehicle drifts with the current
        else:
            ex = ey = 0.0
        self._hist.append((s.t, s.x, s.y, ex, ey))
        self._prev = (s.yaw, s.flow_u, s.flow_v)
        while len(self._hist) > 1 and self._hist[1][0] <= s.t - p.stuck_window + 1e-9:
            self._hist.popleft()
        t0, x0, y0, ex0, ey0 = self._hist[0]
        span = s.t - t0
        if span < p.stuck_window - 1e-9:
            return False
        ex, ey = ex - ex0, ey - ey0
        e = math.hypot(ex, ey)
        if e < p.min_expected_speed * span:
            return False
        dx, dy = s.x - x0, s.y - y0
        shortfall = ((ex - dx) * ex + (ey - dy) * ey) / e
        return shortfall > p.progress_ratio * e


class AvoidObstacle:
    """Avoid-Obstacle behavior (highest priority).

    Attributes
    ----------
    phase : "idle", "avoid" (steering around contacts) or "escape" (backing out after being stuck).
    soft : remembered virtual obstacles (x, y) of radius ``soft_radius`` (stuck points).
    stuck_events : how often the stuck detector fired.
    """

    def __init__(self, params: AvoidObstacleParams | None = None) -> None:
        self.params = params or AvoidObstacleParams()
        self._stuck = StuckDetector(self.params)
        self.reset()

    def reset(self) -> None:
        self._stuck.reset()
        self._contacts = np.zeros((0, 3))  # t, x, y
        self.soft: deque[tuple[float, float]] = deque(maxlen=self.params.max_soft)
        self._track: deque[tuple[float, float, float]] = deque()
        self._want: tuple[float, float] | None = None  # the lower layers' heading, speed
        self._speed_cmd = 0.0
        self._escape_until = -math.inf
        self._escape_goal: tuple[float, float] | None = None
        self.stuck_events = 0
        self.phase = "idle"

    def notify_command(self, cmd: Command) -> None:
        """The command the vehicle follows from now on (the arbiter's output / guidance)."""
        self._speed_cmd = cmd.speed if cmd.active else 0.0
        if cmd.behavior != NAME and cmd.active:
            self._want = (cmd.heading, cmd.speed)

    # -- world model ------------------------------------------------------------------------------
    def _remember(self, s: Sensing, scan: SonarScan | None) -> None:
        p = self.params
        c = self._contacts
        c = c[s.t - c[:, 0] <= p.contact_memory] if c.size else c
        if scan is not None:
            pts = scan.points(s.x, s.y, s.yaw)
            if pts.size:
                c = np.vstack([c, np.column_stack([np.full(len(pts), s.t), pts])])
        self._contacts = c[-p.max_contacts:]
        self._track.append((s.t, s.x, s.y))
        while self._track and s.t - self._track[0][0] > p.track_memory:
            self._track.popleft()

    def blocked(self, x: float, y: float, heading: float, lookahead: float) -> bool:
        """Whether the corridor of half-width ``clearance`` along ``heading`` (rad) from (x, y) holds a
        remembered sonar contact within ``lookahead`` m, or crosses a virtual soft obstacle."""
        p = self.params
        ux, uy = math.cos(heading), math.sin(heading)
        if self._contacts.size:
            rx = self._contacts[:, 1] - x
            ry = self._contacts[:, 2] - y
            along = rx * ux + ry * uy
            perp = np.abs(rx * uy - ry * ux)
            if np.any((along > 0.0) & (along < lookahead) & (perp < p.clearance)):
                return True
        for cx, cy in self.soft:
            rx, ry = cx - x, cy - y
            along = rx * ux + ry * uy
            if math.hypot(rx, ry) < p.soft_radius:
                if along > 0.0:  # inside the remembered bed: only headings leaving it are free
                    return True
                continue
            t = min(max(along, 0.0), lookahead)
            if math.hypot(rx - t * ux, ry - t * uy) < p.soft_radius and along > 0.0:
                return True
        return False

    def _free_heading(self, s: Sensing, want: float, lookahead: float) -> float | None:
        """The free heading closest to ``want`` (alternating sides, ``heading_step`` apart), or None."""
        n = int(math.ceil(math.pi / self.params.heading_step))
        for k in range(n + 1):
            for sgn in ((1,) if k == 0 else (1, -1)):
                h = wrap_angle(want + sgn * k * self.params.heading_step)
                if not self.blocked(s.x, s.y, h, lookahead):
                    return h
        return None

    def _escape_heading(self, s: Sensing) -> float:
        """Back out: towards the most recent own track point outside every remembered soft obstacle."""
        if self._escape_goal is not None:
            return math.atan2(self._escape_goal[1] - s.y, self._escape_goal[0] - s.x)
        return wrap_angle(s.yaw + math.pi)

    def _start_escape(self, s: Sensing) -> None:
        p = self.params
        self.stuck_events += 1
        self.soft.append((s.x, s.y))
        self._escape_goal = None
        for _, tx, ty in reversed(self._track):
            if all(math.hypot(tx - cx, ty - cy) > p.soft_radius for cx, cy in self.soft):
                self._escape_goal = (tx, ty)
                break
        self._escape_until = s.t + p.escape_duration
        self._stuck.reset()

    # -- behavior ---------------------------------------------------------------------------------
    def step(self, s: Sensing, scan: SonarScan | None = None) -> Command:
        """One control tick: steer-around / escape command, or inactive."""
        p = self.params
        self._remember(s, scan)
        if self._stuck.update(s, self._speed_cmd) and self.phase != "escape":
            self._start_escape(s)
        if s.t < self._escape_until:
            goal = self._escape_goal
            if goal is None or math.hypot(goal[0] - s.x, goal[1] - s.y) > 1.0:
                self.phase = "escape"
                return Command(NAME, True, self._escape_heading(s), p.escape_speed)
            self._escape_until = -math.inf  # reached the way out
        if self.phase == "escape":
            self._stuck.reset()
        want_h, want_v = self._want if self._want is not None else (s.yaw, 0.0)
        look = p.release_distance if self.phase == "avoid" else p.safety_distance
        if not self.blocked(s.x, s.y, want_h, look):
            self.phase = "idle"
            return Command(NAME, False)
        self.phase = "avoid"
        speed = want_v if p.speed is None else p.speed
        h = self._free_heading(s, want_h, p.release_distance)
        if h is None:
            h = self._free_heading(s, want_h, p.clearance)
        if h is None:  # boxed in: turn back the way the vehicle came, slowly
            return Command(NAME, True, wrap_angle(s.yaw + math.pi), 0.5 * speed)
        return Command(NAME, True, h, speed)
