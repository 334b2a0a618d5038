"""Surge-spiral: surge up-flow in the plume, GSL's outward square spiral once it is lost.

After Hayes, Martinoli & Goodman, "Distributed odor source localization" (IEEE Sensors J. 2(3),
2002: the spiral-surge algorithm — spiral until a hit, surge upwind, spiral again when the hits
stop), with the moves of the ``surge_spiral`` strategy of MAPIRlab GasSourceLocalization
(``SurgeSpiral::nextGoalSpiral``). Written for cpt from that description; the surge, the LCDP and the
hand-back are ``cpt_peers.core.surge``.

GSL's spiral, from the vehicle's position P and heading when contact is lost (up-flow after the
surge: cpt takes the up-flow direction û of that moment), with the first step s₀ (GSL's
``initSpiralStep``) and the increment d (``spiralStep_increment``): leg i = 1, 2, ... turns 90°
to the right of the previous one (the first to the right of û: a clockwise spiral) and is
``s₀ + ⌊i/2⌋·d`` long — s₀, s₀+d, s₀+d, s₀+2d, s₀+2d, ... — so parallel legs of successive turns
lie d apart: a plume wider than d cannot slip between two.

Where cpt differs, and why:

* GSL's spiral is unbounded (it ends only at a hit or an obstacle); cpt's ends before the first
  waypoint farther than ``spiral_max_radius`` from P (or after ``max_duration``) and hands back to
  Find-Plume, whose sweep covers the area faster than a spiral grown beyond a few plume widths.
* As GSL's code is written, ``SurgeSpiral::setCastGoal`` never marks the movement as recovering
  the plume (``SurgeCast`` does), so its plume-tracking state machine treats every spiral goal as
  a lost surge and restarts the spiral at each stop: the spiral never grows past its first leg.
  cpt flies the spiral ``nextGoalSpiral`` describes (the same geometry as GSL's ``Spiral``
  algorithm), which is what the strategy is documented to do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cpt_ros.fields import spec

from .surge import DeclareRule, Leg, Surge, SurgeParams, declare_field

__all__ = ["SurgeSpiral", "SurgeSpiralDeclare", "SurgeSpiralParams", "spiral_legs"]

NAME = "surge_spiral"


@dataclass(frozen=True)
class SurgeSpiralDeclare(DeclareRule):
    """Surge-spiral's own declaration rule (``behaviors.surge_spiral.declare``; see ``DeclareRule``).
    Defaults from its tuning (``tune_surge_spiral``, seed 7): refined."""

    method: str = declare_field("method", "refined")
    eps_t: float = declare_field("eps_t", 6.0)
    n_dec: int = declare_field("n_dec", 6)


@dataclass(frozen=True)
class SurgeSpiralParams(SurgeParams):
    """Surge-spiral (the surge's fields, then the spiral's).

    Attributes
    ----------
    spiral_step : s₀, m, GSL's ``initSpiralStep``: the first leg. Default 4.0: the vehicle's turn
        diameter (2 x 2 m at 2 m/s, 1 rad/s), the shortest leg it flies as a leg.
    spiral_gap : d, m, GSL's ``spiralStep_increment``: every second leg is this much longer, so
        successive turns are d apart. Default 4.0: twice the plume's width near the source.
    spiral_max_radius : m, the spiral ends before its first waypoint farther than this from where
        contact was lost. Default 24.0, from the tuning (12 m did worse).
    max_duration : as the surge's; default 180.0: only a spiral held up (an obstacle) is cut short,
        GSL's spiral has no time limit and cpt's ends at ``spiral_max_radius``.
    explore_duration : as the surge's; default 0.0: GSL's spiral is unbounded and explores only
        when obstacles block it, so after cpt's bounded spiral the layer hands back to Find-Plume.
    """

    spiral_step: float = spec(4.0, lo=0.1, hi=1000.0, unit="m")
    spiral_gap: float = spec(4.0, lo=0.1, hi=1000.0, unit="m")  # >= 0.1 m: at most ~4 x 10^4 legs
    spiral_max_radius: float = spec(24.0, lo=0.0, strict=True, hi=1000.0, unit="m")
    max_duration: float = spec(180.0, lo=0.0, strict=True, hi=1e6, unit="s")
    explore_duration: float = spec(0.0, lo=0.0, hi=1e6, unit="s")


def spiral_legs(x: float, y: float, heading: float, step: float, gap: float, max_radius: float) -> list[Leg]:
    """GSL's square spiral from (x, y) with the given initial heading (rad): legs turning right,
    s₀, s₀+d, s₀+d, s₀+2d, ..., up to the last waypoint within ``max_radius`` of (x, y)."""
    legs: list[Leg] = []
    wx, wy = x, y
    i = 1
    while True:
        d = heading - i * math.pi / 2.0
        length = step + (i // 2) * gap
        ux, uy = math.cos(d), math.sin(d)
        nx, ny = wx + length * ux, wy + length * uy
        if math.hypot(nx - x, ny - y) > max_radius:
            return legs
        legs.append(Leg(nx, ny, ux, uy))
        wx, wy = nx, ny
        i += 1


class SurgeSpiral(Surge):
    """Surge-spiral layer: surge, LCDP, GSL's square spiral; inactive otherwise (Find-Plume below it sweeps)."""

    NAME = NAME
    SEARCH = "spiral"

    def __init__(self, params: SurgeSpiralParams | None = None) -> None:
        super().__init__(params or SurgeSpiralParams())

    def _plan(self, x: float, y: float, upflow: float) -> list[Leg]:
        p: SurgeSpiralParams = self.params
        return spiral_legs(x, y, upflow, p.spiral_step, p.spiral_gap, p.spiral_max_radius)
