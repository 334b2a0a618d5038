"""Reacquire-Plume: cloverleaf casting around the last detection point (Li et al. T-RO 2006, Fig. 5).

Active from the tick Maintain-Plume's λ expires (it sees this itself: t − T_last > λ in its own
record of detections) until the cloverleaf is complete or ``max_duration`` has passed; then it goes
inactive and Find-Plume (always active, lower layer) resumes. A new detection ends it at once, since
Maintain-Plume (t − T_last ≤ λ) takes over.

The cloverleaf: first back to the last detection point P = (x_last, y_last), then a sequence of
petals, each a loop of radius r through P (polygon of ``n_segments`` waypoints), its axis at an
angle to the up-flow direction of the low-pass filtered measured flow when the petal starts.
Defaults cast across the flow to both sides, slightly up-flow (plume meander moves the plume
sideways; the source is up-flow), then down-flow (in case the vehicle passed the source).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cpt_ros.fields import FieldError, check, spec

from .geometry import FlowFilter, heading_to
from .types import Command, DetectionParams, Sensing

__all__ = ["ReacquirePlume", "ReacquirePlumeParams", "petal_waypoints"]

NAME = "reacquire_plume"


@dataclass(frozen=True)
class ReacquirePlumeParams:
    """Parameters of Reacquire-Plume.

    Attributes
    ----------
    detection : threshold and λ, shared with Maintain-Plume.
    leaf_radius : r, m, radius of each petal (a petal reaches 2r from P). Default 5.0: 10 m of reach
        covers the plume's lateral meander over one petal (~16 s at 2 m/s, half the ~31 s
        large-meander period), while 3 petals still end within a minute.
    leaf_angles : rad, petal axes relative to up-flow; the sign is mirrored so the first petal goes
        to the side of P away from the vehicle (the side Track-Out has not searched). Default
        (+60°, −60°, 180°).
    n_segments : waypoints per petal. Default 8 (45° of arc, 3.8 m chords for r = 5 m: a 2 m turn
        radius vehicle follows them closely).
    accept_radius : m, a waypoint counts as reached within this distance. Default 1.0 (0.5 s at 2 m/s).
    max_duration : s, the casting is abandoned this long after it started. Default 60.0: the
        default cloverleaf is ~100 m of path (~50 s at 2 m/s) plus margin for turns.
    speed : m/s. Default 2.0 (same as tracing, so λ-based timing stays comparable).
    flow_tau : s, measured-flow low-pass time constant. Default 2.0.
    """

    detection: DetectionParams = field(default_factory=DetectionParams)
    leaf_radius: float = spec(5.0, lo=0.1, hi=1000.0, unit="m")
    leaf_angles: tuple[float, ...] = spec((1.0472, -1.0472, 3.1416), lo=-2.0 * math.pi, hi=2.0 * math.pi,
                                          min_length=1, max_length=16, unit="rad")
    n_segments: int = spec(8, lo=2, hi=1000)
    accept_radius: float = spec(1.0, lo=0.01, hi=100.0, unit="m")
    max_duration: float = spec(60.0, lo=0.0, hi=1e6, unit="s")
    speed: float = spec(2.0, lo=0.0, hi=20.0, unit="m/s")
    flow_tau: float = spec(2.0, lo=0.0, hi=100.0, unit="s")

    def __post_init__(self):
        if not isinstance(self.detection, DetectionParams):
            raise FieldError("detection", f"{type(self.detection).__name__} is not a DetectionParams", type(self))
        check(self)


def petal_waypoints(
    px: float, py: float, axis: float, radius: float, n_segments: int, ccw: bool
) -> list[tuple[float, float]]:
    """Waypoints of one cloverleaf petal: a loop of ``radius`` (m) through P = (px, py) whose centre
    lies along ``axis`` (rad, ENU) from P, traversed CCW or CW, ending back at P."""
    cx, cy = px + radius * math.cos(axis), py + radius * math.sin(axis)
    theta0 = axis + math.pi  # P seen from the centre
    sgn = 1.0 if ccw else -1.0
    pts = []
    for j in range(1, n_segments + 1):
        th = theta0 + sgn * 2.0 * math.pi * j / n_segments
        pts.append((cx + radius * math.cos(th), cy + radius * math.sin(th)))
    pts[-1] = (px, py)  # close exactly on P
    return pts


class ReacquirePlume:
    """Reacquire-Plume behavior (cloverleaf casting).

    Attributes
    ----------
    phase : "idle", "return" (to P), "petal_<k>", or "done" (casting ended without re-contact).
    """

    def __init__(self, params: ReacquirePlumeParams | None = None) -> None:
        self.params = params or ReacquirePlumeParams()
        self._flow = FlowFilter(self.params.flow_tau)
        self.reset()

    def reset(self) -> None:
        self._flow.reset()
        self.t_last: float | None = None
        self.x_last = math.nan
        self.y_last = math.nan
        self._episode_open = False  # a loss of contact that has not been cast for yet
        self._t_start: float | None = None
        self._waypoints: list[tuple[float, float]] = []
        self._leaf = -1
        self._mirror = 1.0
        self.phase = "idle"

    def _end(self) -> Command:
        self._episode_open = False
        self._t_start = None
        self.phase = "done"
        return Command(NAME, False)

    def step(self, s: Sensing) -> Command:
        """One control tick: cloverleaf command while casting, else inactive."""
        p = self.params
        self._flow.update(s.t, s.flow_u, s.flow_v)
        if p.detection.detect(s.concentration):
            self.t_last, self.x_last, self.y_last = s.t, s.x, s.y
            self._episode_open = True
            self._t_start = None
            self.phase = "idle"
            return Command(NAME, False)
        if not self._episode_open or self.t_last is None or s.t - self.t_last <= p.detection.lambda_s:
            if not self._episode_open and self.phase != "done":
                self.phase = "idle"
            return Command(NAME, False)

        if self._t_start is None:
            self._start(s)
        if s.t - self._t_start > p.max_duration:
            return self._end()
        # Follow the waypoints; build the next petal when the current list is used up.
        while (
            self._waypoints and math.hypot(self._waypoints[0][0] - s.x, self._waypoints[0][1] - s.y) <= p.accept_radius
        ):
            self._waypoints.pop(0)
            if not self._waypoints and not self._next_petal():
                return self._end()
        wx, wy = self._waypoints[0]
        return Command(NAME, True, heading_to(s.x, s.y, wx, wy), p.speed)

    def _start(self, s: Sensing) -> None:
        self._t_start = s.t
        up = self._flow.upflow
        # Cross-flow offset of the vehicle from P; petals start on the other side.
        cross = -math.sin(up) * (s.x - self.x_last) + math.cos(up) * (s.y - self.y_last)
        self._mirror = -1.0 if cross > 0.0 else 1.0
        self._leaf = -1
        self._waypoints = [(self.x_last, self.y_last)]
        self.phase = "return"

    def _petal(self, k: int) -> list[tuple[float, float]]:
        """Petal k's waypoints with the current up-flow estimate (fixed once the petal starts)."""
        p = self.params
        axis = self._flow.upflow + self._mirror * p.leaf_angles[k]
        # Alternate the sense of rotation so consecutive petals leave P on opposite sides, like a
        # cloverleaf rather than a spiral.
        ccw = (k % 2 == 0) == (self._mirror > 0)
        return petal_waypoints(self.x_last, self.y_last, axis, p.leaf_radius, p.n_segments, ccw)

    def _next_petal(self) -> bool:
        self._leaf += 1
        if self._leaf >= len(self.params.leaf_angles):
            return False
        self._waypoints = self._petal(self._leaf)
        self.phase = f"petal_{self._leaf}"
        return True

    def plan(self) -> list[tuple[float, float]]:
        """The planned path for display (the layer node publishes it on cpt/plan/<layer> when the
        phase changes): ``planned_petals`` end to end (each leg starts where the last ended, at P)."""
        return [pt for leg in self.planned_petals() for pt in leg]

    def planned_petals(self) -> list[list[tuple[float, float]]]:
        """The cloverleaf still to fly while casting, for display (read-only): the rest of the
        current leg (the return to P or the current petal), then every later petal with the current
        up-flow estimate (a petal's axis is fixed when it starts, so later ones may still turn
        with the flow); [] when not casting."""
        if self.phase != "return" and not self.phase.startswith("petal_"):
            return []
        out = [list(self._waypoints)] if self._waypoints else []
        return out + [self._petal(k) for k in range(self._leaf + 1, len(self.params.leaf_angles))]
