"""Declare-Source layer behavior: after a declaration, return home (Sec. IV; Fig. 3b).

Inactive until told of a declaration (``on_declared``, from /cpt/declared_source); then it subsumes
the plume-tracing layers and drives home, optionally visiting the declared point first (e.g. to let
Source-Verification take an image there, Sec. V). The paper returns home directly, hence the
default ``visit_declared=False``. At home it stays active with speed 0, so no lower layer takes the
vehicle away again, and reports ``mission_complete``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cpt_ros.fields import check, spec

from .geometry import heading_to, over_ground
from .types import Command, Sensing

__all__ = ["DeclareSource", "DeclareSourceParams"]

NAME = "declare_source"


@dataclass(frozen=True)
class DeclareSourceParams:
    """Parameters of the Declare-Source layer.

    Attributes
    ----------
    home_x, home_y : m, the home location (paper: (80, −30)).
    visit_declared : go to the declared point before home. Default False, as in the paper.
    home_radius : m, mission complete within this distance of home. Default 2.0 (scenario
        mission.home_radius).
    declared_radius : m, the declared point counts as visited within this distance. Default 1.0:
        inside the camera's ~2 m footprint (camera.trigger_radius 1.5 m).
    speed : m/s. Default 3.0: a transit with no sensing requirement, faster than tracing (2.0) and
        below the vehicle's 4 m/s limit.
    dwell_s : s held (speed 0) over the declared point when visiting it, for Source-Verification's
        picture. Default 3.0: longer than the camera's 1 s settle time plus a few ticks.
    speed_over_ground : the vehicle holds the commanded speed over ground (vehicle.speed_mode
        ground, the default); False: through water, and the transit commands are compensated with
        the measured current so the vehicle makes ``speed`` over ground towards its goal.
    max_speed : m/s, the vehicle's speed limit (vehicle.max_speed), the bound of that compensation.
    """

    home_x: float = spec(80.0, lo=-1e5, hi=1e5, unit="m")
    home_y: float = spec(-30.0, lo=-1e5, hi=1e5, unit="m")
    visit_declared: bool = spec(False)
    home_radius: float = spec(2.0, lo=0.01, hi=100.0, unit="m")
    declared_radius: float = spec(1.0, lo=0.01, hi=100.0, unit="m")
    speed: float = spec(3.0, lo=0.0, hi=20.0, unit="m/s")
    dwell_s: float = spec(3.0, lo=0.0, hi=1e4, unit="s")
    speed_over_ground: bool = spec(True)
    max_speed: float = spec(4.0, lo=0.0, hi=20.0, unit="m/s")

    def __post_init__(self):
        check(self)


class DeclareSource:
    """Declare-Source behavior.

    Attributes
    ----------
    phase : "idle" (no declaration yet), "to_declared", "to_home", "complete".
    declared : the declared point (x, y), m, or None.
    mission_complete : True once home has been reached after a declaration.
    """

    def __init__(self, params: DeclareSourceParams | None = None) -> None:
        self.params = params or DeclareSourceParams()
        self.reset()

    def reset(self) -> None:
        self.declared: tuple[float, float] | None = None
        self.phase = "idle"
        self.mission_complete = False
        self._t_arrived = 0.0

    def on_declared(self, x: float, y: float) -> None:
        """A source has been declared at (x, y), m. Later calls (re-publications) are ignored."""
        if self.declared is not None:
            return
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"declared source must be finite, got ({x}, {y})")
        self.declared = (float(x), float(y))
        self.phase = "to_declared" if self.params.visit_declared else "to_home"

    def step(self, s: Sensing) -> Command:
        """One control tick: inactive before a declaration; then heading/speed to the next goal."""
        p = self.params
        if self.declared is None:
            return Command(NAME, False)
        if self.phase == "to_declared":
            dx, dy = self.declared
            dist = math.hypot(dx - s.x, dy - s.y)
            if dist <= p.declared_radius:
                self.phase, self._t_arrived = "at_declared", s.t
            else:
                # slow down on the last metres: at full speed the turn radius (speed / yaw rate) can
                # exceed the arrival radius and the vehicle would orbit the point for ever
                return self._go(s, heading_to(s.x, s.y, dx, dy), min(p.speed, max(0.5, dist)))
        if self.phase == "at_declared":
            if s.t - self._t_arrived < p.dwell_s:
                return Command(NAME, True, s.yaw, 0.0)  # hold over the point: the camera's picture
            self.phase = "to_home"
        if self.phase == "to_home":
            if math.hypot(p.home_x - s.x, p.home_y - s.y) <= p.home_radius:
                self.phase = "complete"
                self.mission_complete = True
            else:
                return self._go(s, heading_to(s.x, s.y, p.home_x, p.home_y), p.speed)
        return Command(NAME, True, s.yaw, 0.0)  # complete: hold at home

    def _go(self, s: Sensing, heading: float, speed: float) -> Command:
        """A transit command: as it is over ground, compensated with the measured current through water."""
        if not self.params.speed_over_ground:
            heading, speed = over_ground(heading, speed, s.flow_u, s.flow_v, self.params.max_speed)
        return Command(NAME, True, heading, speed)
