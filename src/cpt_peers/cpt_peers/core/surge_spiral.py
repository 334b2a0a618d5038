"""Surge-spiral: surge up-flow in the plume, an Archimedean spiral once it is lost.

After Hayes, Martinoli & Goodman, "Distributed odor source localization" (IEEE Sensors J. 2(3),
2002: the spiral-surge algorithm — spiral until a hit, surge upwind, spiral again when the hits
stop), as the surge_spiral strategy of MAPIRlab GasSourceLocalization runs it. Written for cpt from
those descriptions; the surge and the LCDP are ``cpt_peers.core.surge``.

The spiral, centred on the vehicle's position C when contact is lost:

    r(θ) = b·θ,   b = gap / (2π),   p(θ) = C + r(θ)·(cos(θ + θ₀), sin(θ + θ₀)),

counter-clockwise, θ₀ = the up-flow direction then (it opens towards the source), so successive
turns are ``spiral_gap`` apart — a plume of that width cannot slip between two. The vehicle pursues
the spiral: its goal is the first point p(θ) (θ only increases) at least ``lookahead`` ahead, so a
vehicle with a turn radius larger than the innermost turns still follows it outwards instead of
orbiting a point it cannot reach. The spiral gives up at ``spiral_max_radius`` (or after
``max_duration``): Find-Plume sweeps again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cpt_behaviors.core.geometry import heading_to
from cpt_behaviors.core.types import Sensing
from cpt_ros.fields import spec

from .surge import Surge, SurgeParams

__all__ = ["SurgeSpiral", "SurgeSpiralParams", "spiral_point"]

NAME = "surge_spiral"


@dataclass(frozen=True)
class SurgeSpiralParams(SurgeParams):
    """Surge-spiral (the surge's fields, then the spiral's).

    Attributes
    ----------
    spiral_gap : m between successive turns of the spiral. Default 4.0: twice the plume's width
        5 m down-flow of the source, about the vehicle's turn diameter (2 x 2 m at 2 m/s, 1 rad/s).
    spiral_max_radius : m, the spiral gives up at this radius. Default 12.0: three turns, ~110 m of
        path (~57 s at 2 m/s), as long as Reacquire-Plume's 60 s cloverleaf.
    lookahead : m, the pursuit distance along the spiral. Default 2.0 (the turn radius at 2 m/s).
    """

    spiral_gap: float = spec(4.0, lo=0.1, hi=100.0, unit="m")
    spiral_max_radius: float = spec(12.0, lo=0.0, strict=True, hi=1000.0, unit="m")
    lookahead: float = spec(2.0, lo=0.1, hi=100.0, unit="m")


def spiral_point(cx: float, cy: float, b: float, theta: float, theta0: float) -> tuple[float, float]:
    """p(θ) of the Archimedean spiral r = b·θ about (cx, cy), m."""
    r = b * theta
    return cx + r * math.cos(theta + theta0), cy + r * math.sin(theta + theta0)


class SurgeSpiral(Surge):
    """Surge-spiral layer: surge, LCDP, spiral; inactive otherwise (Find-Plume below it sweeps)."""

    NAME = NAME

    def __init__(self, params: SurgeSpiralParams | None = None) -> None:
        super().__init__(params or SurgeSpiralParams())
        self._theta = 0.0

    def _start_search(self, s: Sensing) -> None:
        self._centre = (s.x, s.y)
        self._theta0 = self._flow.upflow
        self._b = self.params.spiral_gap / (2.0 * math.pi)
        self._theta = 0.0
        self.phase = "spiral"

    def _search(self, s: Sensing) -> float | None:
        p: SurgeSpiralParams = self.params
        cx, cy = self._centre
        while True:
            if self._b * self._theta > p.spiral_max_radius:
                return None
            gx, gy = spiral_point(cx, cy, self._b, self._theta, self._theta0)
            if math.hypot(gx - s.x, gy - s.y) >= p.lookahead:
                return heading_to(s.x, s.y, gx, gy)
            # arc length ds = sqrt(r² + b²) dθ: advance ~0.25 m of spiral per step
            self._theta += 0.25 / math.hypot(self._b * self._theta, self._b)
