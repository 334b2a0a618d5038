"""Avoid-Obstacle: the top subsumption layer — steer around sonar contacts, escape when stuck.

After Li & Carter 2006 and the field-test lesson of Li et al. Sec. VI: rocks are seen by the sonar
and avoided by choosing the free heading closest to the one the lower layers want; kelp is *not*
seen by the sonar, so it is detected by its effect — no progress over ground despite a commanded
speed, with the measured current telling drift from blockage — and escaped by backing out along
the track the vehicle came in on. The place where the vehicle got stuck is then remembered as a
virtual (soft) obstacle, so the steering goes around the kelp bed instead of back into it.

"Free" is judged on the path the vehicle will actually fly, not on a straight ray: a heading
command makes the vehicle turn at its maximum turn rate (radius speed / turn_rate: 2 m at 2 m/s)
along the shorter way and then run straight, so the candidate path is that arc plus a straight
leg, sampled every ``path_step`` m, and it is free when every sample keeps ``clearance`` from every
remembered sonar return and stays out of the virtual obstacles. A straight-ray test misses the
arc, which is where a turning vehicle meets a rock beside it.

Activation (idle → avoid): the path of the wanted command hits a contact within its turn plus
``safety_distance``. Release (avoid → idle): that path is free for its turn plus
``release_distance`` (hysteresis). While avoiding, the free heading with the least deviation from
the wanted one is commanded; deviating to the other side than on the previous tick costs
``side_penalty`` extra (no dithering between passing left and right of a rock).

Inputs: ``Sensing`` (navigation pose, measured current), an optional :class:`SonarScan`
(sensor_msgs/LaserScan fields, base_link angles), the last command the vehicle was given
(:meth:`AvoidObstacle.notify_command`, the arbiter's output — /cpt/guidance in the graph) and,
optionally, the lower layers' wish while Avoid-Obstacle suppresses them
(:meth:`AvoidObstacle.notify_wanted`); without it the last lower-layer command the vehicle followed
is taken as the wish.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from cpt_ros.fields import check, spec
from cpt_ros.types import Input, lower_wish  # noqa: F401  (lower_wish: the rule for notify_wanted)

from .geometry import wrap_angle
from .types import Command, Sensing

__all__ = ["AvoidObstacle", "AvoidObstacleParams", "SonarScan", "StuckDetector", "lower_wish", "predict_paths"]

NAME = "avoid_obstacle"
_TWO_PI = 2.0 * math.pi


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
    safety_distance : a contact on the wanted path (its turn, then this far straight) activates the
        behavior. Default 8.0: 4 s at 2 m/s, room to turn 90° (2 m radius) and pass at clearance.
    release_distance : while active, the wanted path must be free for its turn plus this far before
        the behavior lets go, and a chosen heading must be free this far (hysteresis). Default 12.0.
    clearance : m every path sample keeps from every sonar return. Default 2.0: at the 30 m range
        3° beams are 1.6 m apart, so a path 2 m from each return cannot slip between two into the rock.
    heading_step : spacing of the candidate headings, rad. Default 5° (72 candidates).
    turn_rate : rad/s the path prediction assumes, the vehicle's maximum yaw rate. Default 1.0
        (vehicle.max_turn_rate of the paper scenario: 2 m turn radius at 2 m/s); a scenario sets it
        from its vehicle.max_turn_rate (cpt_mission.params), never separately.
    path_step : m between samples of a predicted path. Default 1.0: between two samples the path is
        still ≥ sqrt(clearance² − 0.5²) = 1.94 m from every return.
    min_speed : m/s commanded when no heading is free at the wanted speed (a tighter turn, radius
        min_speed / turn_rate). Default 1.0 (1 m radius).
    side_penalty : rad of extra deviation charged for passing on the other side than on the previous
        tick. Default 30°: a side is kept unless the other is clearly better.
    contact_memory : s, sonar returns are remembered (map frame) this long, so a rock behind the
        ±90° field of view is still avoided while turning beside it. Default 120.0 (rocks do not move;
        covers circling a rock and a 60 s Reacquire cloverleaf next to it).
    contact_cell : m, returns are kept one per cell of this size (the latest). Default 0.5: a 5 m
        rock is ~60 cells however long it is watched; well under the clearance.
    max_contacts : remembered cells at most (oldest dropped). Default 3000.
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
        to the expected ground velocity (and to the predicted paths). Default True.
    escape_duration : s, longest escape manoeuvre. Default 12.0.
    escape_speed : m/s. Default 2.0.
    held_ratio : the vehicle is held (entangled) when over the last second it made good less than this
        fraction of the expected displacement. Default 0.15: kelp's drag leaves ~0.3, entanglement 0;
        held on the way out, the escape turns back again.
    escape_margin : m of own track the way out lies behind the last point of normal progress (the
        kelp's edge as the vehicle met it). Default 2.0: clear of the edge by a turn radius.
    escape_turn : rad the escape first turns the vehicle away from its yaw when it got stuck, before
        heading for the way out. Default 150°: backing out means reversing course, and an entangled
        vehicle frees itself only by turning well away (a kelp bed's release turn is 90°).
    soft_radius : m, a stuck point becomes a virtual obstacle (disc) of this radius (the sonar cannot
        tell a kelp bed's extent). Default 4.0: keeps the vehicle out of the part of the bed it
        just met without walling off the water around it; more of a bed is learnt by further stuck
        events (each costs a few seconds once the escape turns back at once).
    soft_offset : m the virtual disc's centre lies ahead of the stuck point along the direction the
        vehicle was trying to go. Default 2.0: the detector fires ~2 m inside a bed, which lies
        ahead, so the disc reaches 2 m behind the stuck point (about the bed's edge) and 6 m ahead.
    soft_memory : s a virtual obstacle is kept. Default 300.0: the disc is a guess from one stuck
        point; forgetting it after 5 min lets the plume behaviors back where the plume leads (a
        re-entry costs one more stuck event) instead of walling off that water for the mission.
    max_soft : virtual obstacles kept (oldest dropped). Default 16.
    track_memory : s of own track kept to back out along. Default 60.0.
    """

    safety_distance: float = spec(8.0, lo=0.0, hi=1000.0, unit="m")
    release_distance: float = spec(12.0, lo=0.0, hi=1000.0, unit="m")
    clearance: float = spec(2.0, lo=0.0, hi=100.0, unit="m")
    heading_step: float = spec(0.0873, lo=1e-3, hi=math.pi, unit="rad")
    turn_rate: float = spec(1.0, lo=0.01, hi=100.0, unit="rad/s")
    path_step: float = spec(1.0, lo=0.05, hi=100.0, unit="m")
    min_speed: float = spec(1.0, lo=0.0, hi=20.0, unit="m/s")
    side_penalty: float = spec(0.5236, lo=0.0, hi=2.0 * math.pi, unit="rad")
    contact_memory: float = spec(120.0, lo=0.0, hi=1e6, unit="s")
    contact_cell: float = spec(0.5, lo=0.01, hi=100.0, unit="m")
    max_contacts: int = spec(3000, lo=1, hi=1_000_000)
    speed: float | None = spec(None, lo=0.0, hi=20.0, unit="m/s")
    stuck_window: float = spec(4.0, lo=1e-3, hi=1e6, unit="s")
    progress_ratio: float = spec(0.5, lo=0.0, hi=1.0)
    min_expected_speed: float = spec(0.5, lo=0.0, hi=20.0, unit="m/s")
    speed_over_ground: bool = spec(True)
    escape_duration: float = spec(12.0, lo=0.0, hi=1e6, unit="s")
    escape_speed: float = spec(2.0, lo=0.0, hi=20.0, unit="m/s")
    held_ratio: float = spec(0.15, lo=0.0, hi=1.0)
    escape_margin: float = spec(2.0, lo=0.0, hi=1000.0, unit="m")
    escape_turn: float = spec(2.618, lo=0.0, hi=math.pi, unit="rad")
    soft_radius: float = spec(4.0, lo=0.0, hi=1e4, unit="m")
    soft_offset: float = spec(2.0, lo=-1e4, hi=1e4, unit="m")
    soft_memory: float = spec(300.0, lo=0.0, hi=1e6, unit="s")
    max_soft: int = spec(16, lo=0, hi=1_000_000)
    track_memory: float = spec(60.0, lo=0.0, hi=1e6, unit="s")

    def __post_init__(self):
        check(self)


def predict_paths(x: float, y: float, yaw: float, headings, speed: float, turn_rate: float,
                  straight: float, step: float, drift: tuple[float, float] = (0.0, 0.0)):
    """Sampled paths of heading commands: turn along the shorter way at ``turn_rate`` then straight.

    The guidance turns the yaw toward the commanded heading at ≤ turn_rate (the simulator's kernel:
    the shorter way, wrap to [−π, π)), so at speed v the vehicle flies an arc of radius v/turn_rate
    until aligned, then a straight leg of ``straight`` m. ``drift`` (m/s, the current, through-water
    guidance only) is added over the time of flight. Returns (px, py, s, valid): (n, K) sample
    positions every ``step`` m of path length s (K,), and which samples lie on each path.
    """
    h = np.atleast_1d(np.asarray(headings, dtype=float))
    d = (h - yaw + math.pi) % _TWO_PI - math.pi
    v = max(float(speed), 1e-3)
    r = v / turn_rate
    arc = r * np.abs(d)
    total = arc + straight
    k = max(1, int(math.ceil(float(total.max()) / step)))
    s = step * np.arange(1, k + 1)
    sig = np.sign(d)[:, None]
    sa = np.minimum(s[None, :], arc[:, None])
    th = yaw + sig * sa / r
    px = x + sig * r * (np.sin(th) - math.sin(yaw))
    py = y - sig * r * (np.cos(th) - math.cos(yaw))
    rest = np.maximum(s[None, :] - arc[:, None], 0.0)
    px = px + rest * np.cos(h)[:, None]
    py = py + rest * np.sin(h)[:, None]
    if drift[0] or drift[1]:
        px = px + drift[0] * s[None, :] / v
        py = py + drift[1] * s[None, :] / v
    valid = s[None, :] <= total[:, None] + 1e-9
    return px, py, s, valid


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
        self.expected = (0.0, 0.0)  # E over the last judged window, m (the intended direction of travel)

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
        self.expected = (ex, ey)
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
    soft : remembered virtual obstacles (x, y) of radius ``soft_radius`` (from stuck points).
    stuck_events : how often the stuck detector fired.
    """

    #: the tick's sonar scan with its Sensing; after tick k-1 the lower layers' wish, then the guidance
    INPUTS = (Input("sensing"), Input("scan"), Input("wanted", -1), Input("command", -1))
    #: candidates evaluated per batch (cheapest first); the first batch holding a free one decides
    BATCH = 12

    def __init__(self, params: AvoidObstacleParams | None = None) -> None:
        self.params = params or AvoidObstacleParams()
        self._stuck = StuckDetector(self.params)
        self.reset()

    def reset(self) -> None:
        self._stuck.reset()
        self._ct = np.zeros(0)  # contact cells: time last seen, position, cell key
        self._cxy = np.zeros((0, 2))
        self._ckey = np.zeros(0, dtype=np.int64)
        self._crow: dict[int, int] = {}  # cell key -> row
        self.soft: deque[tuple[float, float]] = deque(maxlen=self.params.max_soft)
        self._soft_t: deque[float] = deque(maxlen=self.params.max_soft)  # when each was made
        # own track: t, x, y, cumulative expected displacement EX, EY, and whether the last second
        # made normal progress (a "free" point: open water, the way back out of kelp)
        self._track: deque[tuple[float, float, float, float, float, bool]] = deque()
        self._prev_pose: tuple[float, float, float] = (0.0, math.nan, math.nan)  # yaw, u, v
        self._want: tuple[float, float] | None = None  # the lower layers' heading, speed
        self._wanted_live = False  # notify_wanted is in use (the runner tells the lower layers' wish)
        self._speed_cmd = 0.0
        self._escape_until = -math.inf
        self._escape_goal: tuple[float, float] | None = None
        self._escape_back: float | None = None  # heading of the turn-back stage, None once turned
        self._held = False  # no motion over the last second despite a commanded speed
        self._side = 0  # side of the wanted heading chosen on the previous avoiding tick (+1 left, -1 right)
        self.stuck_events = 0
        self.phase = "idle"

    def notify_command(self, cmd: Command) -> None:
        """The command the vehicle follows from now on (the arbiter's output / guidance)."""
        self._speed_cmd = cmd.speed if cmd.active else 0.0
        if cmd.behavior != NAME and cmd.active and not self._wanted_live:
            self._want = (cmd.heading, cmd.speed)

    def notify_wanted(self, cmd: Command | None) -> None:
        """Optional: what the lower layers want this tick (the highest active command below this layer,
        None if none bids). Keeps the wanted heading current while Avoid-Obstacle suppresses them."""
        self._wanted_live = True
        self._want = (cmd.heading, cmd.speed) if cmd is not None and cmd.active else None

    @property
    def contacts(self) -> np.ndarray:
        """Remembered sonar returns, (n, 2) map-frame positions (one per ``contact_cell``)."""
        return self._cxy

    # -- world model ------------------------------------------------------------------------------
    def _remember(self, s: Sensing, scan: SonarScan | None) -> None:
        p = self.params
        pts = scan.points(s.x, s.y, s.yaw) if scan is not None else np.zeros((0, 2))
        if pts.size:  # one remembered return per cell: the first position, the latest time
            cell = np.floor(pts / p.contact_cell).astype(np.int64)
            rows, n = self._crow, len(self._ct)
            seen, new = [], []
            for i, k in enumerate((cell[:, 0] * 2_000_003 + cell[:, 1]).tolist()):
                r = rows.get(k)
                if r is None:
                    rows[k] = n + len(new)
                    new.append((i, k))
                elif r < n:
                    seen.append(r)
            if seen:
                self._ct[seen] = s.t
            if new:
                idx = [i for i, _ in new]
                self._ct = np.concatenate([self._ct, np.full(len(idx), s.t)])
                self._cxy = np.vstack([self._cxy, pts[idx]])
                self._ckey = np.concatenate([self._ckey, np.array([k for _, k in new], dtype=np.int64)])
        if self._ct.size and (s.t - self._ct.min() > p.contact_memory or self._ct.size > p.max_contacts):
            keep = np.flatnonzero(s.t - self._ct <= p.contact_memory)
            keep = keep[np.argsort(self._ct[keep], kind="stable")[-p.max_contacts:]]  # the newest
            keep.sort()
            self._ct, self._cxy, self._ckey = self._ct[keep], self._cxy[keep], self._ckey[keep]
            self._crow = {int(k): i for i, k in enumerate(self._ckey.tolist())}
        while self._soft_t and s.t - self._soft_t[0] > p.soft_memory:
            self._soft_t.popleft()
            self.soft.popleft()
        ex = ey = 0.0
        free = False
        self._held = False
        if self._track:
            t0, _, _, ex, ey, _ = self._track[-1]
            yaw0, u0, v0 = self._prev_pose
            dt = max(s.t - t0, 0.0)
            ex += self._speed_cmd * math.cos(yaw0) * dt
            ey += self._speed_cmd * math.sin(yaw0) * dt
            if not p.speed_over_ground and math.isfinite(u0) and math.isfinite(v0):
                ex, ey = ex + u0 * dt, ey + v0 * dt
            for i in range(len(self._track) - 1, -1, -1):  # the point ~1 s back
                tb, xb, yb, exb, eyb, _ = self._track[i]
                if s.t - tb >= 1.0 - 1e-9:
                    e = math.hypot(ex - exb, ey - eyb)
                    if e >= p.min_expected_speed * (s.t - tb):
                        short = ((ex - exb - (s.x - xb)) * (ex - exb) + (ey - eyb - (s.y - yb)) * (ey - eyb)) / e
                        free = short <= p.progress_ratio * e
                        self._held = short > (1.0 - p.held_ratio) * e
                    break
        self._track.append((s.t, s.x, s.y, ex, ey, free))
        self._prev_pose = (s.yaw, s.flow_u, s.flow_v)
        while self._track and s.t - self._track[0][0] > p.track_memory:
            self._track.popleft()

    def _first_conflict(self, s: Sensing, headings, speed: float, straight: float, soft: bool = True
                        ) -> np.ndarray:
        """Path length (m) at which each heading command's predicted path first conflicts: comes
        within ``clearance`` of a sonar return or enters a virtual obstacle; inf if never."""
        p = self.params
        drift = (0.0, 0.0)
        if not p.speed_over_ground and math.isfinite(s.flow_u) and math.isfinite(s.flow_v):
            drift = (s.flow_u, s.flow_v)
        px, py, sl, valid = predict_paths(s.x, s.y, s.yaw, headings, speed, p.turn_rate, straight,
                                          p.path_step, drift)
        conflict = np.zeros(px.shape, dtype=bool)
        reach = float(sl[-1]) + p.clearance + p.path_step
        c = self._near(s, reach)
        if len(c):
            d0 = np.hypot(c[:, 0] - s.x, c[:, 1] - s.y)
            # already inside the clearance (a late return): only getting closer is a conflict
            thr = np.minimum(p.clearance, np.maximum(d0 - 0.1, 0.0))
            d2 = (px[..., None] - c[:, 0]) ** 2 + (py[..., None] - c[:, 1]) ** 2
            conflict |= np.any(d2 < thr * thr, axis=-1)
        if soft:
            for cx, cy in self.soft:
                d0 = math.hypot(s.x - cx, s.y - cy)
                if d0 - p.soft_radius > reach:
                    continue
                # inside a remembered bed only going deeper is a conflict (the way out is free)
                r = p.soft_radius if d0 >= p.soft_radius else d0 - p.clearance
                if r > 0.0:
                    conflict |= (px - cx) ** 2 + (py - cy) ** 2 < r * r
        conflict &= valid
        hit = conflict.any(axis=1)
        return np.where(hit, sl[np.argmax(conflict, axis=1)], np.inf)

    def _near(self, s: Sensing, reach: float) -> np.ndarray:
        c = self._cxy
        if not len(c):
            return c
        return c[(np.abs(c[:, 0] - s.x) < reach) & (np.abs(c[:, 1] - s.y) < reach)]

    def _anything_near(self, s: Sensing, reach: float) -> bool:
        if len(self._near(s, reach)):
            return True
        return any(math.hypot(s.x - cx, s.y - cy) < self.params.soft_radius + reach for cx, cy in self.soft)

    def path_free(self, s: Sensing, heading: float, speed: float, straight: float, soft: bool = True) -> bool:
        """Whether the path of the command (heading, speed) is free for its turn plus ``straight`` m."""
        return bool(np.isinf(self._first_conflict(s, [heading], speed, straight, soft)[0]))

    def _choose(self, s: Sensing, want: float, speed: float, soft: bool = True) -> tuple[float, float]:
        """(heading, speed): the free heading with the least deviation from ``want`` (plus the side
        penalty), free for ``release_distance``; else the same at ``min_speed``; else the heading
        whose path stays free the longest, at ``min_speed``."""
        p = self.params
        n = int(round(math.pi / p.heading_step))
        k = np.arange(-n + 1, n + 1)
        dev = np.abs(k) * p.heading_step
        side = np.sign(k)
        cost = dev + np.where((self._side != 0) & (side != 0) & (side != self._side), p.side_penalty, 0.0)
        order = np.argsort(cost, kind="stable")
        h_all = (want + k * p.heading_step + math.pi) % _TWO_PI - math.pi
        # a command nearly opposite the yaw has no well-defined turn side: left out this tick
        ok = np.abs((h_all - s.yaw + math.pi) % _TWO_PI - math.pi) < math.pi - 0.5 * p.heading_step
        order = order[ok[order]]
        best = (-1.0, want)
        speeds = (speed,) if speed <= p.min_speed else (speed, p.min_speed)
        for v in speeds:
            for i in range(0, len(order), self.BATCH):
                sel = order[i:i + self.BATCH]
                fc = self._first_conflict(s, h_all[sel], v, p.release_distance, soft)
                free = np.isinf(fc)
                if free.any():
                    j = sel[int(np.argmax(free))]
                    self._side = int(side[j])
                    return float(h_all[j]), v
                if v == speeds[-1] and fc.max() > best[0]:
                    best = (float(fc.max()), float(h_all[sel[int(np.argmax(fc))]]))
        self._side = 0
        return best[1], speeds[-1]

    # -- stuck ------------------------------------------------------------------------------------
    def _start_escape(self, s: Sensing) -> None:
        p = self.params
        self.stuck_events += 1
        ex, ey = self._stuck.expected
        e = math.hypot(ex, ey)
        ux, uy = (ex / e, ey / e) if e > 0.0 else (math.cos(s.yaw), math.sin(s.yaw))
        c = self._near(s, 2.0 * p.clearance)
        near_rock = bool(len(c)) and bool(np.any(np.hypot(c[:, 0] - s.x, c[:, 1] - s.y) < 2.0 * p.clearance))
        if not near_rock:  # stuck at a seen rock: the rock is already remembered; elsewhere it is kelp
            cx, cy = s.x + p.soft_offset * ux, s.y + p.soft_offset * uy
            if not any(math.hypot(cx - qx, cy - qy) < 0.5 * p.soft_radius for qx, qy in self.soft):
                self.soft.append((cx, cy))
                self._soft_t.append(s.t)
        # the way out: back along the own track to the last point of normal progress (where the
        # vehicle entered the kelp), then a further escape_margin m of track, clear of the edge
        self._escape_goal = None
        back, last = None, None
        for _, tx, ty, _, _, free in reversed(self._track):
            if back is None:
                if free:
                    back, last = 0.0, (tx, ty)
                continue
            back += math.hypot(tx - last[0], ty - last[1])
            last = (tx, ty)
            if back >= p.escape_margin:
                break
        if last is not None:
            self._escape_goal = last
        self._turn_back(s)
        self._escape_until = s.t + p.escape_duration
        self._stuck.reset()

    def _turn_back(self, s: Sensing) -> None:
        """Turn ``escape_turn`` away from the present yaw, on the side of the way out (the shorter way
        is ambiguous near 180°): backing out reverses course, and frees an entangled vehicle."""
        side = 1.0 if wrap_angle(self._escape_heading(s) - s.yaw) >= 0.0 else -1.0
        self._escape_back = wrap_angle(s.yaw + side * self.params.escape_turn)

    def _escape_heading(self, s: Sensing) -> float:
        """Back out: towards the way out (:meth:`_start_escape`), else opposite the yaw."""
        if self._escape_goal is not None:
            return math.atan2(self._escape_goal[1] - s.y, self._escape_goal[0] - s.x)
        return wrap_angle(s.yaw + math.pi)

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
                if self._escape_back is not None and abs(wrap_angle(s.yaw - self._escape_back)) < math.radians(20.0):
                    self._escape_back = None  # turned round: now for the way out
                elif self._escape_back is None and self._held:
                    self._turn_back(s)  # caught (again) on the way out: turn hard away from here
                want = self._escape_back if self._escape_back is not None else self._escape_heading(s)
                if self.path_free(s, want, p.escape_speed, p.safety_distance, soft=False):
                    return Command(NAME, True, want, p.escape_speed)
                h, v = self._choose(s, want, p.escape_speed, soft=False)  # back out, but not into a rock
                return Command(NAME, True, h, v)
            self._escape_until = -math.inf  # reached the way out
        if self.phase == "escape":
            self._stuck.reset()
            self.phase = "idle"
        if self._want is None or self._want[1] <= 0.0:  # nobody bids, or the wish is to hold still
            self.phase = "idle"
            return Command(NAME, False)
        want_h, want_v = self._want
        v = want_v if p.speed is None else p.speed
        look = p.release_distance if self.phase == "avoid" else p.safety_distance
        pv = max(v, p.min_speed)
        reach = pv / p.turn_rate * abs(wrap_angle(want_h - s.yaw)) + look + p.clearance + p.path_step
        if not self._anything_near(s, reach) or self.path_free(s, want_h, pv, look):
            self.phase = "idle"
            self._side = 0
            return Command(NAME, False)
        self.phase = "avoid"
        h, v = self._choose(s, want_h, pv)
        return Command(NAME, True, h, v)
