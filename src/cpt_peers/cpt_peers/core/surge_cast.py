"""Surge-cast: surge up-flow in the plume, GSL's three cross-flow casts once it is lost.

After Kennedy & Marsh (Science 184, 1974: the moth's upwind surge and its cross-wind casting when
the odor is lost) as robots use it (Li, Farrell & Cardé, Adaptive Behavior 9, 2001), with the moves
of the ``surge_cast`` strategy of MAPIRlab GasSourceLocalization (``SurgeCast::setCastGoal``), the
implementation users compare with. Written for cpt from that description; the surge, the LCDP and
the hand-back are ``cpt_peers.core.surge``.

GSL's cast, in the flow frame frozen when contact is lost (û up-flow, ĉ = û rotated +90°, GSL's
``wind_direction + π/2``), from the vehicle's position P there, with the step s (GSL's ``step``
parameter, its surge step too):

1. one step to the +ĉ side: to P + s·ĉ;
2. two steps back across: to P − s·ĉ;
3. two more steps the same way: to P − 3s·ĉ (GSL's ``maxNumberOfCasts = 2`` repeats the second
   move once);

no along-flow component. A hit on any leg ends the cast with a surge; after the third leg the
plume counts as lost ("Gas plume completely Lost!") and GSL's exploration (a local random walk,
``cpt_peers.core.surge``) waits for it, then the layer hands back: Find-Plume sweeps.
The casts are not symmetric about P — GSL's second and third moves go the same way — and cpt
keeps that. cpt adds only ``max_duration`` (a cast that cannot finish, e.g. held up by an
obstacle, is abandoned).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cpt_ros.fields import spec

from .surge import DeclareRule, Leg, Surge, SurgeParams, declare_field

__all__ = ["CAST_OFFSETS", "SurgeCast", "SurgeCastDeclare", "SurgeCastParams"]

NAME = "surge_cast"
#: the cast's waypoints across the flow from the loss point, in steps (GSL: +s, then -2s twice)
CAST_OFFSETS = (1.0, -1.0, -3.0)


@dataclass(frozen=True)
class SurgeCastDeclare(DeclareRule):
    """Surge-cast's own declaration rule (``behaviors.surge_cast.declare``; see ``DeclareRule``).
    Defaults from its tuning (``tune_surge_cast``, seed 7): SIZ_T, ε_T = 8 m, N_dec = 3."""

    method: str = declare_field("method", "siz_t")
    eps_t: float = declare_field("eps_t", 8.0)
    n_dec: int = declare_field("n_dec", 3)


@dataclass(frozen=True)
class SurgeCastParams(SurgeParams):
    """Surge-cast (the surge's fields, then the cast's).

    Attributes
    ----------
    cast_step : s, m, GSL's ``step``: the first cast goes s across the flow, the next two 2s back
        across. Default 4.0, from the tuning (GSL sets its step per environment, 0.5–0.8 m in its
        own experiments).
    explore_duration : as the surge's; default 0.0, from the tuning: the plume lost up-flow of the
        source does not come back to a random walk there, Find-Plume's sweep finds it sooner.
    """

    cast_step: float = spec(4.0, lo=0.0, strict=True, hi=1000.0, unit="m")
    explore_duration: float = spec(0.0, lo=0.0, hi=1e6, unit="s")


class SurgeCast(Surge):
    """Surge-cast layer: surge, LCDP, GSL's cast; inactive otherwise (Find-Plume below it sweeps)."""

    NAME = NAME
    SEARCH = "cast"

    def __init__(self, params: SurgeCastParams | None = None) -> None:
        super().__init__(params or SurgeCastParams())

    def _plan(self, x: float, y: float, upflow: float) -> list[Leg]:
        s = self.params.cast_step
        cx, cy = -math.sin(upflow), math.cos(upflow)  # up-flow rotated +90 deg
        legs, prev = [], 0.0
        for k in CAST_OFFSETS:
            side = 1.0 if k * s > prev else -1.0
            legs.append(Leg(x + cx * k * s, y + cy * k * s, side * cx, side * cy))
            prev = k * s
        return legs
