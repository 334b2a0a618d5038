"""Surge-cast: surge up-flow in the plume, cast across the flow with growing width once it is lost.

After Kennedy & Marsh (Science 184, 1974: the moth's upwind surge and its cross-wind casting of
increasing amplitude when the odor is lost) as robots use it (Li, Farrell & Cardé, Adaptive Behavior
9, 2001; the surge_cast strategy of MAPIRlab GasSourceLocalization). Written for cpt from those
descriptions; the surge and the LCDP are ``cpt_peers.core.surge``.

The cast, in the flow frame frozen when contact is lost (û up-flow, ĉ = û rotated +90°), from the
vehicle's position P there: leg k (k = 0, 1, ...) runs to the waypoint

    P + ĉ · σ_k · w_k − û · (k + 1) · d,    w_k = w_0 + k · g,    σ_k = σ_0 · (−1)^k,

i.e. across the flow alternately left and right of the loss line with a half-width growing by g
per leg and a drift d down-flow per leg (a moth that stays lost drifts downwind, and the surge
carried the vehicle λ·v up-flow of its last hit, so the cast moves back over it). The first leg
goes to the side of the loss line the vehicle is not on; a leg ends when the vehicle has crossed
to within ``accept_radius`` of its half-width (a line: a turn circle cannot miss it). The cast gives up after its widest leg
(half-width ≤ ``cast_max_width``) or after ``max_duration``: Find-Plume sweeps again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cpt_behaviors.core.geometry import heading_to
from cpt_behaviors.core.types import Sensing
from cpt_ros.fields import spec

from .surge import Surge, SurgeParams

__all__ = ["SurgeCast", "SurgeCastParams"]

NAME = "surge_cast"


@dataclass(frozen=True)
class SurgeCastParams(SurgeParams):
    """Surge-cast (the surge's fields, then the cast's).

    Attributes
    ----------
    cast_width : w_0, m, half-width of the first cast leg. Default 2.0: about the plume's half-width
        5 m down-flow of the source (Farrell plume of the paper scenario).
    cast_growth : g, m, the half-width grows by this per leg. Default 2.0.
    cast_max_width : m, no leg is wider than this (the first always runs). Default 12.0: six legs,
        ~80 m of path (~40 s at 2 m/s), within the 60 s of Reacquire-Plume's cloverleaf.
    cast_drift : d, m down-flow per leg. Default 1.0: after four legs the cast is back at the
        along-flow position of the last hit (λ·v = 4 m behind the vehicle).
    accept_radius : m, a leg ends this close to its cross-flow extent. Default 1.0 (as
        Reacquire-Plume's waypoints).
    """

    cast_width: float = spec(2.0, lo=0.0, strict=True, hi=1000.0, unit="m")
    cast_growth: float = spec(2.0, lo=0.0, hi=1000.0, unit="m")
    cast_max_width: float = spec(12.0, lo=0.0, strict=True, hi=1000.0, unit="m")
    cast_drift: float = spec(1.0, lo=0.0, hi=100.0, unit="m")
    accept_radius: float = spec(1.0, lo=0.01, hi=100.0, unit="m")


class SurgeCast(Surge):
    """Surge-cast layer: surge, LCDP, cast; inactive otherwise (Find-Plume below it sweeps)."""

    NAME = NAME

    def __init__(self, params: SurgeCastParams | None = None) -> None:
        super().__init__(params or SurgeCastParams())
        self._waypoint: tuple[float, float] | None = None
        self._leg = 0

    def _start_search(self, s: Sensing) -> None:
        up = self._flow.upflow
        self._origin = (s.x, s.y)
        self._up = (math.cos(up), math.sin(up))
        self._cross = (-self._up[1], self._up[0])
        # the vehicle's side of the loss line through the last hit; the first leg crosses it
        off = (s.x - self.x_last) * self._cross[0] + (s.y - self.y_last) * self._cross[1]
        self._side = -1.0 if off > 0.0 else 1.0
        self._leg = 0
        self._waypoint = self._leg_end(0)
        self.phase = "cast_0"

    def _leg_end(self, k: int) -> tuple[float, float] | None:
        p: SurgeCastParams = self.params
        w = p.cast_width + k * p.cast_growth
        if k > 0 and w > p.cast_max_width:
            return None
        side = self._side * (1.0 if k % 2 == 0 else -1.0)
        back = (k + 1) * p.cast_drift
        ox, oy = self._origin
        return (ox + self._cross[0] * side * w - self._up[0] * back,
                oy + self._cross[1] * side * w - self._up[1] * back)

    def _leg_done(self, s: Sensing) -> bool:
        """A leg ends when the vehicle is within ``accept_radius`` of its cross-flow extent (a line, not
        a point: a vehicle whose turn circle misses a waypoint still crosses the line)."""
        p: SurgeCastParams = self.params
        side = self._side * (1.0 if self._leg % 2 == 0 else -1.0)
        w = p.cast_width + self._leg * p.cast_growth
        off = (s.x - self._origin[0]) * self._cross[0] + (s.y - self._origin[1]) * self._cross[1]
        return side * off >= w - p.accept_radius

    def _search(self, s: Sensing) -> float | None:
        while self._waypoint is not None and self._leg_done(s):
            self._leg += 1
            self._waypoint = self._leg_end(self._leg)
            self.phase = f"cast_{self._leg}"
        if self._waypoint is None:
            return None
        return heading_to(s.x, s.y, *self._waypoint)
