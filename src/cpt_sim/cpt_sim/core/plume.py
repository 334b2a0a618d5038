"""Filament plume after Farrell et al. 2002 (pompy ``PlumeModel``), as struct-of-arrays.

Filaments live in one preallocated array ``F[5, capacity]`` (rows x, y, release step, and the
advection velocity u, v); the first ``n`` columns are live. Per step (in :func:`cpt_sim.core.kernels.run_steps`):

- release: a Poisson process of rate ``release_rate`` at the source (exponential gaps, so the
  count per step is Poisson(rate·dt) exactly);
- advection by the bilinearly interpolated flow, p ← p + (u, v) dt every step, where each
  filament's (u, v) is re-interpolated every ``advection_period`` (default: at every flow update,
  i.e. whenever the grid changes; the grid is constant in between) and at release. Over 0.1 s a
  filament moves ~0.2 m of a 5 m cell, so this only skips re-evaluating an almost unchanged
  bilinear weight; it cuts the step cost ~2× (test_plume compares it with every-step interpolation);
- centre-line relative dispersion: a Brownian increment σ·√Δt·N(0, 1) per axis. It is applied
  every ``dispersion_period`` with Δt = the time since the previous increment (or since release),
  which has the same law as one increment per step, so the spread depends on neither dt nor
  the period;
- growth R² = R₀² + γ·age ("Model 2"), computed from the release step, never accumulated;
- removal (order-preserving) when a filament leaves the area.

Concentration (default ``concentration_form="normalised"``, pompy's choice): each filament is a
3-D Gaussian of std R holding Q,

    C(p) = Σᵢ Q / ((2π)^{3/2} Rᵢ³) · exp(−|p − pᵢ|² / (2Rᵢ²)),

so Q is conserved as filaments grow. ``"original"`` uses the authors' PlumeOdor exponent
exp(−r²/R²) with the same prefactor. The only shortcut is to skip terms whose exponent exceeds
746, where exp() is exactly 0.0 in float64: the sum is the brute-force sum (test_plume).
"""

from __future__ import annotations

import math

import numpy as np

from cpt_sim.core import kernels as kn
from cpt_sim.core.params import AreaParams, PlumeParams


class Plume:
    """The filament arrays; grows its capacity on demand (the kernel asks, this doubles)."""

    def __init__(self, area: AreaParams, plume: PlumeParams, flow_mean: tuple[float, float], dt: float):
        self.params = plume
        self.area = area
        # Room for about twice the steady count at the mean flow (rate × residence), ≥ 1024.
        speed = math.hypot(*flow_mean)
        reach = math.hypot(area.width, area.height)
        est = plume.release_rate * (reach / speed if speed > 0.1 else 600.0)
        self.F = np.zeros((5, max(1024, int(2 * est))))
        self.r2 = np.zeros(self.F.shape[1])
        self.every = max(1, int(round(plume.dispersion_period / dt)))
        self.adv_every = (max(1, int(round(plume.advection_period / dt))) if plume.advection_period is not None
                          else None)
        # Most releases one step may bring (Poisson(rate·dt) tail, ~1e-12).
        lam = plume.release_rate * dt
        self.margin = int(lam + 12.0 * math.sqrt(lam) + 16)

    @property
    def capacity(self) -> int:
        return self.F.shape[1]

    def grow(self, n: int) -> None:
        F = np.zeros((5, 2 * self.capacity))
        F[:, :n] = self.F[:, :n]
        self.F = F
        self.r2 = np.zeros(F.shape[1])

    def fill_params(self, P: np.ndarray, IP: np.ndarray) -> None:
        p = self.params
        P[kn.P_X0], P[kn.P_X1] = self.area.x
        P[kn.P_Y0], P[kn.P_Y1] = self.area.y
        P[kn.P_SRC_X], P[kn.P_SRC_Y] = p.source
        P[kn.P_RATE] = p.release_rate
        P[kn.P_SIGMA] = p.sigma
        P[kn.P_R0SQ] = p.r0_sq
        P[kn.P_GAMMA] = p.gamma
        P[kn.P_Q] = p.q
        P[kn.P_EXPO] = p.exponent_scale
        IP[kn.IP_DISP_EVERY] = self.every
        IP[kn.IP_MARGIN] = self.margin
        if self.adv_every is not None:
            IP[kn.IP_ADV_EVERY] = self.adv_every
        else:
            IP[kn.IP_ADV_EVERY] = IP[kn.IP_FLOW_EVERY]  # needs the flow's slots filled first


def concentration_brute(xs, ys, fx, fy, r2, q: float, exponent_scale: float = 0.5) -> np.ndarray:
    """Reference C at points: the plain sum over every filament (numpy, O(points × filaments))."""
    xs = np.asarray(xs, dtype=float).ravel()
    ys = np.asarray(ys, dtype=float).ravel()
    d2 = (xs[:, None] - fx[None, :]) ** 2 + (ys[:, None] - fy[None, :]) ** 2
    pref = q / ((2.0 * np.pi) ** 1.5 * r2**1.5)
    return (pref[None, :] * np.exp(-exponent_scale * d2 / r2[None, :])).sum(axis=1)
