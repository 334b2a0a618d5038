"""Angle helpers and the low-pass filter of the measured flow used by every behavior.

The current meter is noisy (additive white Gaussian noise, Sec. IV), so behaviors steer relative to a
first-order low-pass of the measured flow, never to a raw sample and never to an assumed +x flow.
"""

from __future__ import annotations

import math

__all__ = ["FlowFilter", "heading_to", "over_ground", "wrap_angle"]


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-π, π), rad."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def heading_to(x: float, y: float, gx: float, gy: float) -> float:
    """ENU heading from (x, y) to (gx, gy), rad."""
    return math.atan2(gy - y, gx - x)


def over_ground(heading: float, speed: float, u: float, v: float, max_speed: float) -> tuple[float, float]:
    """The through-water (heading rad, speed m/s) that makes ``speed`` over ground along ``heading`` in the
    measured current (u, v) m/s — for a vehicle whose speed loop holds speed through water
    (``vehicle.speed_mode: water``): water velocity = wanted ground velocity − current.

    Bounded by ``max_speed``: if the wanted ground speed needs more, the fastest ground speed along the
    same track; if no speed along the track is possible (a cross- or head-current stronger than the
    vehicle), full speed against the part of the current that pushes it off. A non-finite current
    (a dropped sample) leaves the command as it is.
    """
    if not (math.isfinite(u) and math.isfinite(v)) or speed <= 0.0:
        return heading, speed
    dx, dy = math.cos(heading), math.sin(heading)
    wx, wy = speed * dx - u, speed * dy - v
    if math.hypot(wx, wy) > max_speed:
        along = dx * u + dy * v
        disc = along * along - (u * u + v * v) + max_speed * max_speed
        s = along + math.sqrt(disc) if disc >= 0.0 else -1.0
        if s > 0.0:
            wx, wy = s * dx - u, s * dy - v
        else:
            n = math.hypot(wx, wy)
            wx, wy = max_speed * wx / n, max_speed * wy / n
    return math.atan2(wy, wx), min(math.hypot(wx, wy), max_speed)


class FlowFilter:
    """First-order low-pass of the measured water velocity, time constant τ (s).

    Uses the sensing timestamps (``alpha = 1 - exp(-dt/τ)``), so it is independent of the control
    period. The first sample initialises the state. ``tau <= 0`` disables filtering.
    """

    def __init__(self, tau: float) -> None:
        self.tau = float(tau)
        self.reset()

    def reset(self) -> None:
        self.u = math.nan
        self.v = math.nan
        self._t: float | None = None
        self._upflow = 0.0

    @property
    def valid(self) -> bool:
        return self._t is not None

    def update(self, t: float, u: float, v: float) -> tuple[float, float]:
        """Feed one measurement at time t (s); returns the filtered (u, v), m/s."""
        if not (math.isfinite(u) and math.isfinite(v)):
            return self.u, self.v  # a dropped/garbled current-meter sample: keep the estimate
        if self._t is None or self.tau <= 0.0:
            self.u, self.v = float(u), float(v)
        else:
            dt = t - self._t
            if dt <= 0.0:  # same tick fed twice, or time went backwards: no new information
                return self.u, self.v
            alpha = 1.0 - math.exp(-dt / self.tau)
            self.u += alpha * (u - self.u)
            self.v += alpha * (v - self.v)
        self._t = t
        if math.hypot(self.u, self.v) > 1e-9:
            self._upflow = math.atan2(-self.v, -self.u)
        return self.u, self.v

    @property
    def upflow(self) -> float:
        """Up-flow direction ψ_up = atan2(-v, -u) of the filtered flow, rad (last valid if slack)."""
        return self._upflow
