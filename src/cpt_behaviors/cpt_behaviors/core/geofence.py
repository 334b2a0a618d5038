"""Geofence: the operating area as the top safety layer — turn back when outside, abort when carried out.

Nothing else watches the area: Find-Plume reverses its legs inside it, but a through-water vehicle
in a strong current (or a plume that leads out of the area) can leave it while the lower layers
keep searching. The fence lies ``margin`` m outside the area (``area.x``, ``area.y``), so the turns
of the lower layers at the area's edge never trip it. Outside the fence the layer takes over and
heads for the nearest point of the area shrunk by the margin (over ground; in through-water speed
mode compensated with the measured current), until the vehicle is back inside the area itself
(hysteresis of one margin). Outside the fence for more than ``abort_after`` s in one stretch
(the vehicle is carried out faster than it can return) the mission is aborted: one ``abort``
output with the reason (the node publishes it on cpt/abort; the runner's world side and the
launcher report it in the mission JSON) and the layer then holds (speed 0, current heading).
"""

from __future__ import annotations

from dataclasses import dataclass

from cpt_ros.fields import check, spec

from .find_plume import _check_area
from .geometry import heading_to, over_ground
from .types import Command, Sensing

__all__ = ["Geofence", "GeofenceParams"]

NAME = "geofence"


@dataclass(frozen=True)
class GeofenceParams:
    """Parameters of the geofence.

    Attributes
    ----------
    x_min, x_max, y_min, y_max : the operating area, m (scenario area.x, area.y).
    margin : m, the fence lies this far outside the area; back inside the area the layer hands back.
        Default 10.0: the lower layers' turns at the area's edge (Find-Plume reverses 6 m inside it)
        never reach it, while a vehicle tracing a plume past the edge is turned back within a few
        seconds (the paper's simulation has no geofence: 2 % of its missions go up to 22 m out).
    speed : m/s over ground towards the area. Default 2.0: as tracing; below the vehicle's limit.
    abort_after : s outside the fence in one stretch before the mission is aborted (inf = never).
        Default 60.0: at 2 m/s a vehicle that can make way is back well within it (a 10 m margin
        takes 5 s); one carried out for a minute is not returning by itself.
    speed_over_ground : the vehicle holds the commanded speed over ground (vehicle.speed_mode
        ground); False: through water, and the return command is compensated with the measured current.
    max_speed : m/s, the vehicle's speed limit (vehicle.max_speed), the bound of that compensation.
    """

    x_min: float = spec(0.0, lo=-1e5, hi=1e5, unit="m")
    x_max: float = spec(100.0, lo=-1e5, hi=1e5, unit="m")
    y_min: float = spec(-50.0, lo=-1e5, hi=1e5, unit="m")
    y_max: float = spec(50.0, lo=-1e5, hi=1e5, unit="m")
    margin: float = spec(10.0, lo=0.0, hi=1e4, unit="m")
    speed: float = spec(2.0, lo=0.0, strict=True, hi=20.0, unit="m/s")
    abort_after: float = spec(60.0, lo=0.0, strict=True, allow_inf=True, unit="s")
    speed_over_ground: bool = spec(True)
    max_speed: float = spec(4.0, lo=0.0, hi=20.0, unit="m/s")

    def __post_init__(self):
        check(self)
        _check_area(self)


class Geofence:
    """The geofence layer (see the module docstring).

    Attributes
    ----------
    phase : "inside", "returning" (outside the fence, or back between fence and area) or "aborted".
    outside_since : s, when the vehicle last crossed the fence outwards (None while inside it).
    reason : why the mission was aborted, or None.
    """

    #: the abort (its reason, once)
    OUTPUTS = ("abort",)

    def __init__(self, params: GeofenceParams | None = None) -> None:
        self.params = params or GeofenceParams()
        self.reset()

    def reset(self) -> None:
        self.phase = "inside"
        self.outside_since: float | None = None
        self.reason: str | None = None
        self._new_abort: str | None = None

    def beyond(self, x: float, y: float) -> float:
        """How far (x, y) lies outside the area, m (0 inside it)."""
        p = self.params
        return max(p.x_min - x, x - p.x_max, p.y_min - y, y - p.y_max, 0.0)

    def _target(self, x: float, y: float) -> tuple[float, float]:
        """The nearest point of the area shrunk by the margin (the area's centre line if it is narrower)."""
        p = self.params
        mx = min(p.margin, 0.5 * (p.x_max - p.x_min))
        my = min(p.margin, 0.5 * (p.y_max - p.y_min))
        return min(max(x, p.x_min + mx), p.x_max - mx), min(max(y, p.y_min + my), p.y_max - my)

    def step(self, s: Sensing) -> Command:
        """One control tick: inactive inside; the way back outside the fence; a hold once aborted."""
        p = self.params
        if self.phase == "aborted":
            return Command(NAME, True, s.yaw, 0.0)
        d = self.beyond(s.x, s.y)
        if d > p.margin:
            if self.outside_since is None:
                self.outside_since = s.t
            self.phase = "returning"
            if s.t - self.outside_since > p.abort_after:
                self.phase = "aborted"
                self.reason = self._new_abort = (
                    f"outside the operating area for more than {p.abort_after:g} s "
                    f"({d:.1f} m beyond it at ({s.x:.1f}, {s.y:.1f}) m)")
                return Command(NAME, True, s.yaw, 0.0)
        else:
            self.outside_since = None
            if d <= 0.0:
                self.phase = "inside"
        if self.phase == "inside":
            return Command(NAME, False)
        gx, gy = self._target(s.x, s.y)
        heading, speed = heading_to(s.x, s.y, gx, gy), p.speed
        if not p.speed_over_ground:
            heading, speed = over_ground(heading, speed, s.flow_u, s.flow_v, p.max_speed)
        return Command(NAME, True, heading, speed)

    def pop_abort(self) -> str | None:
        """The abort reason of the last step, once; else None."""
        r, self._new_abort = self._new_abort, None
        return r
