"""Numba kernels of the peer strategies: the encounter model and infotaxis' expected entropy change.

All compiled code of cpt_peers lives in this one module on purpose (as ``cpt_sim.core.kernels``):
numba's on-disk cache is keyed on each function's source file, so a kernel calling a helper in
another file could silently run a stale cached copy after that file changed. No fastmath: the
runner and the nodes must compute bit-identical posteriors.

K₀ (the modified Bessel function of the second kind, order 0) by the polynomial approximations of
Abramowitz & Stegun, *Handbook of Mathematical Functions* (1964), 9.8.1 (I₀, |x| ≤ 3.75), 9.8.5
(K₀, 0 < x ≤ 2) and 9.8.6 (K₀, x ≥ 2); |error| < 1e-7 relative to K₀ (A&S), tested against scipy.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def log_k0(x: float) -> float:
    """ln K₀(x) for x > 0 (A&S 9.8.5 / 9.8.6)."""
    if x <= 2.0:
        t = x / 3.75
        t2 = t * t
        i0 = 1.0 + t2 * (3.5156229 + t2 * (3.0899424 + t2 * (1.2067492 + t2 * (0.2659732 + t2 * (
            0.0360768 + t2 * 0.0045813)))))
        h = 0.25 * x * x
        k0 = (-math.log(0.5 * x) * i0 - 0.57721566 + h * (0.42278420 + h * (0.23069756 + h * (
            0.03488590 + h * (0.00262698 + h * (0.00010750 + h * 0.00000740))))))
        return math.log(k0)
    u = 2.0 / x
    poly = 1.25331414 + u * (-0.07832358 + u * (0.02189568 + u * (-0.01062446 + u * (
        0.00587872 + u * (-0.00251540 + u * 0.00053208)))))
    return math.log(poly) - 0.5 * math.log(x) - x


@njit(cache=True)
def _hit(x, y, sx, sy, fu, fv, log_pref, inv_2d, lam, a, dt, pf):
    dx = x - sx
    dy = y - sy
    rho = math.sqrt(dx * dx + dy * dy)
    if rho < a:
        rho = a
    lr = log_pref + (dx * fu + dy * fv) * inv_2d + log_k0(rho / lam)
    if lr > 50.0:
        lr = 50.0
    return pf + (1.0 - pf) * (-math.expm1(-dt * math.exp(lr)))


@njit(cache=True)
def hit_probability(x, y, sx, sy, fu, fv, log_pref, inv_2d, lam, a, dt, pf, out):
    """h(r | r₀ᵢ) for one searcher position (x, y) and sources (sx[i], sy[i]) into ``out``."""
    for i in range(sx.shape[0]):
        out[i] = _hit(x, y, sx[i], sy[i], fu, fv, log_pref, inv_2d, lam, a, dt, pf)


@njit(cache=True)
def entropy_change(post, cx, cy, cand_x, cand_y, found, fu, fv, log_pref, inv_2d, lam, a, dt, pf, floor, out):
    """Vergassola's expected entropy change ΔS for each candidate j into ``out[j]``.

    ``post``: the normalised posterior over the cells (cx, cy); ``found[j]``: the cell holding
    candidate j (−1: none). Cells with P < ``floor`` are left out (their share of every sum is
    below ``floor`` x the cell count). One pass per candidate: with A = Σ q, B = Σ q ln q over the
    unnormalised outcome posteriors q, the entropy of q / A is ln A − B / A.
    """
    n = post.shape[0]
    S = 0.0
    for i in range(n):
        p = post[i]
        if p > 0.0:
            S -= p * math.log(p)
    for j in range(cand_x.shape[0]):
        pj = post[found[j]] if found[j] >= 0 else 0.0
        rest = 1.0 - pj
        if rest <= 0.0:
            out[j] = -S
            continue
        a1 = 0.0
        b1 = 0.0
        a0 = 0.0
        b0 = 0.0
        for i in range(n):
            p = post[i]
            if p < floor or i == found[j]:
                continue
            q = p / rest
            h = _hit(cand_x[j], cand_y[j], cx[i], cy[i], fu, fv, log_pref, inv_2d, lam, a, dt, pf)
            q1 = q * h
            q0 = q - q1
            if q1 > 0.0:
                a1 += q1
                b1 += q1 * math.log(q1)
            if q0 > 0.0:
                a0 += q0
                b0 += q0 * math.log(q0)
        s1 = math.log(a1) - b1 / a1 if a1 > 0.0 else 0.0
        s0 = math.log(a0) - b0 / a0 if a0 > 0.0 else 0.0
        out[j] = pj * (-S) + rest * (a0 * (s0 - S) + a1 * (s1 - S))


def warm_up() -> None:
    """Compile (or load from the cache) every kernel once, before a timed run or a fork."""
    z = np.zeros(2)
    hit_probability(0.0, 0.0, z, z, 1.0, 0.0, 0.0, 0.1, 3.0, 0.1, 0.8, 0.001, np.empty(2))
    entropy_change(np.array([0.5, 0.5]), z, z, z, z, np.array([0, -1]), 1.0, 0.0, 0.0, 0.1, 3.0, 0.1, 0.8, 0.001,
                   0.0, np.empty(2))
