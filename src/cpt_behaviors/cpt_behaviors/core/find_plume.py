"""Find-Plume: cross-flow zig-zag sweeps over the operating area (lowest subsumption layer).

Abstracted from search theory for a source in a flow (Sabelis & Schippers 1984; Dusenberry 1989, refs
[18], [19] of Li et al.): a plume extends down-flow of its source, so legs *across* the flow cut it
wherever it is, and a slow up-flow progression between legs moves the sweep towards the source.
All directions are taken relative to the low-pass filtered *measured* flow, never to a fixed axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cpt_ros.fields import FieldError, check, spec

from .geometry import FlowFilter, wrap_angle
from .types import Command, Sensing

__all__ = ["FindPlume", "FindPlumeParams"]

NAME = "find_plume"


@dataclass(frozen=True)
class FindPlumeParams:
    """Parameters of Find-Plume.

    Attributes
    ----------
    x_min, x_max, y_min, y_max : operating area, m (paper: [0, 100] × [-50, 50]).
    speed : m/s. Default 2.5: searching is area-limited, so faster than tracing (2.0), well below
        the vehicle's 4 m/s limit.
    sweep_angle : rad, tilt of each leg from pure cross-flow towards the progression direction.
        Default 15°: each 100 m leg advances ~27 m along the flow, so the 100 m area is swept in
        about four legs while every leg stays within 15° of perpendicular to the plume.
    margin : m, a leg (and the up-/down-flow progression) reverses this far inside the area boundary.
        Default 6.0: a reversal is a ~150° turn that may swing outwards by up to two turn radii
        (2 × 2.5 m at 2.5 m/s and the 1 rad/s yaw-rate limit) plus one tick of travel, so the
        vehicle stays inside the area; the strip lost at the edges is far from any plume of interest.
    flow_tau : s, time constant of the measured-flow low-pass. Default 2.0: ~6x noise reduction at
        10 Hz, lag far below the ~31 s large-meander period.
    """

    x_min: float = spec(0.0, lo=-1e5, hi=1e5, unit="m")
    x_max: float = spec(100.0, lo=-1e5, hi=1e5, unit="m")
    y_min: float = spec(-50.0, lo=-1e5, hi=1e5, unit="m")
    y_max: float = spec(50.0, lo=-1e5, hi=1e5, unit="m")
    speed: float = spec(2.5, lo=0.0, hi=20.0, unit="m/s")
    sweep_angle: float = spec(0.2618, lo=0.0, hi=1.5, unit="rad")
    margin: float = spec(6.0, lo=0.0, hi=1000.0, unit="m")
    flow_tau: float = spec(2.0, lo=0.0, hi=100.0, unit="s")

    def __post_init__(self):
        check(self)
        _check_area(self)


def _check_area(p) -> None:
    """x_min < x_max and y_min < y_max (the area the sweep or the map covers)."""
    for lo, hi in (("x_min", "x_max"), ("y_min", "y_max")):
        if not getattr(p, lo) < getattr(p, hi):
            raise FieldError(hi, f"{getattr(p, hi)!r} is not above {lo} ({getattr(p, lo)!r}); allowed {hi} > {lo}",
                             type(p))


class FindPlume:
    """Find-Plume behavior; always active (the default layer of the subsumption architecture).

    State: ``cross`` (+1: legs to the left of up-flow, -1: right) and ``along`` (+1: progress up-flow,
    -1: down-flow, after the up-flow edge has been reached).
    """

    def __init__(self, params: FindPlumeParams | None = None) -> None:
        self.params = params or FindPlumeParams()
        self._flow = FlowFilter(self.params.flow_tau)
        self.reset()

    def reset(self) -> None:
        self._flow.reset()
        self.cross = 0  # 0 = not chosen yet (chosen on the first tick from the vehicle's position)
        self.along = 1

    # -- geometry ---------------------------------------------------------------------------------
    def _directions(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Unit up-flow vector and unit cross-flow vector (up-flow rotated +90°)."""
        psi = self._flow.upflow
        up = (math.cos(psi), math.sin(psi))
        return up, (-up[1], up[0])

    def _room(self, x: float, y: float, d: tuple[float, float]) -> float:
        """Distance from (x, y) along unit vector d to the area boundary, m."""
        p = self.params
        best = math.inf
        for pos, comp, lo, hi in ((x, d[0], p.x_min, p.x_max), (y, d[1], p.y_min, p.y_max)):
            if comp > 1e-9:
                best = min(best, (hi - pos) / comp)
            elif comp < -1e-9:
                best = min(best, (lo - pos) / comp)
        return best

    def _outward(self, x: float, y: float, d: tuple[float, float]) -> bool:
        """True if (x, y) is within the margin of a boundary face and d points out through it."""
        p = self.params
        m = p.margin
        return (
            (x >= p.x_max - m and d[0] > 1e-9)
            or (x <= p.x_min + m and d[0] < -1e-9)
            or (y >= p.y_max - m and d[1] > 1e-9)
            or (y <= p.y_min + m and d[1] < -1e-9)
        )

    def _upflow_extent(self, up: tuple[float, float]) -> tuple[float, float]:
        """Min and max of the up-flow coordinate s = p·up over the corners of the area shrunk by the
        margin (the part the sweep actually reaches), m."""
        p = self.params
        m = p.margin
        s = [cx * up[0] + cy * up[1] for cx in (p.x_min + m, p.x_max - m) for cy in (p.y_min + m, p.y_max - m)]
        return min(s), max(s)

    def step(self, s: Sensing) -> Command:
        """One control tick: returns the sweep heading (always active)."""
        p = self.params
        self._flow.update(s.t, s.flow_u, s.flow_v)
        up, cr = self._directions()
        s_here = s.x * up[0] + s.y * up[1]
        s_lo, s_hi = self._upflow_extent(up)
        if self.cross == 0:
            # Start across the flow towards the side with more room (from home (80, -30) with a +x
            # flow: +y, which crosses the plume axis after ~30 m).
            room_l = self._room(s.x, s.y, cr)
            room_r = self._room(s.x, s.y, (-cr[0], -cr[1]))
            self.cross = 1 if room_l >= room_r else -1
        # The progression reverses at the up-flow (down-flow) extreme of the area, measured along the
        # flow rather than at a face, so a diagonal flow still sweeps into the up-flow corner.
        if self.along > 0 and s_here >= s_hi - 0.5 * p.margin:
            self.along = -1
        elif self.along < 0 and s_here <= s_lo + 0.5 * p.margin:
            self.along = 1
        ca, sa = math.cos(p.sweep_angle), math.sin(p.sweep_angle)
        leg = (self.cross * cr[0], self.cross * cr[1])
        # End of a leg: the cross-flow component points out of the area, so sweep back across.
        if self._outward(s.x, s.y, leg):
            self.cross = -self.cross
            leg = (-leg[0], -leg[1])
        prog = (self.along * up[0], self.along * up[1])
        d = (ca * leg[0] + sa * prog[0], ca * leg[1] + sa * prog[1])
        return Command(NAME, True, wrap_angle(math.atan2(d[1], d[0])), p.speed)
