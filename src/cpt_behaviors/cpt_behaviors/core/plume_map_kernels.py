"""Numba kernels of the plume map (``core.plume_map``): the loops of a tick.

All compiled code of the map lives in this one module on purpose: numba's on-disk cache
(``cache=True``) is keyed on the source file of each function, so a kernel calling a helper in
another file could silently run a stale cached copy after that file changed (as ``cpt_sim.core.kernels``).

The arithmetic is the map's formulation term by term, in the same order (see ``core.plume_map``):
the donor-cell transition of the odor-presence map, the backward chains and their contraction into
μ_S(c) for every source cell S (one BLAS matrix product), the tempered Bayes update of the source
log-likelihood. The transcendental functions (expm1, log1p, exp over every cell) are in the same
compiled pass (``score``): most cells' arguments are tiny, and there the exact series replaces libm.
Every buffer is the map's: a tick allocates nothing.

State layout (``PlumeMap``): ``state`` (4, ny, nx) = presence, source log-likelihood, source
posterior, log prior; ``hist`` rows (h, then (n, w−, w0, w+) along x and along y), chronological;
``ctr`` = [start, end] of the window in ``hist``; ``hsum`` = [sum of h over the window];
``prm`` = the params below (``PRM_*``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# slots of ``prm``
PRM_SPREAD = 0
PRM_CELL = 1
PRM_RATE = 2
PRM_PD = 3
PRM_PF = 4
PRM_EW = 5
PRM_WINDOW = 6
N_PRM = 7

@njit(cache=True)
def axis_operator(velocity: float, spread: float, h: float, cell: float) -> tuple[int, float, float, float]:
    """1-D transition for h s: (sub-steps n, w_minus, w_stay, w_plus) of each sub-step (push form:
    a cell sends w_plus to i+1, w_minus to i−1, keeps w_stay)."""
    s = velocity * h / cell
    d = spread * h / (cell * cell)
    n = max(1, int(math.ceil(abs(s) + 2.0 * d - 1e-12)))
    s, d = s / n, d / n
    wp = max(s, 0.0) + d
    wm = max(-s, 0.0) + d
    return n, wm, 1.0 - wp - wm, wp


@njit(cache=True)
def _push_x(a, tmp, n, wm, w0, wp):
    """T_x a (forward, mass moves along x = axis 1; what leaves the grid is lost), in place:
    out_j = w0 a_j + w+ a_{j−1} + w− a_{j+1}, the edge cells without their missing neighbour."""
    ny, nx = a.shape
    for _ in range(n):
        for r in range(ny):
            if nx == 1:
                tmp[r, 0] = w0 * a[r, 0]
                continue
            tmp[r, 0] = w0 * a[r, 0] + wm * a[r, 1]
            for j in range(1, nx - 1):
                tmp[r, j] = w0 * a[r, j] + wp * a[r, j - 1] + wm * a[r, j + 1]
            tmp[r, nx - 1] = w0 * a[r, nx - 1] + wp * a[r, nx - 2]
        a[:, :] = tmp


@njit(cache=True)
def _push_y(a, tmp, n, wm, w0, wp):
    """T_y a (along y = axis 0), in place, as ``_push_x``."""
    ny, nx = a.shape
    for _ in range(n):
        for r in range(ny):
            if r == 0 and r == ny - 1:
                for j in range(nx):
                    tmp[r, j] = w0 * a[r, j]
            elif r == 0:
                for j in range(nx):
                    tmp[r, j] = w0 * a[r, j] + wm * a[r + 1, j]
            elif r == ny - 1:
                for j in range(nx):
                    tmp[r, j] = w0 * a[r, j] + wp * a[r - 1, j]
            else:
                for j in range(nx):
                    tmp[r, j] = w0 * a[r, j] + wp * a[r - 1, j] + wm * a[r + 1, j]
        a[:, :] = tmp


@njit(cache=True)
def _chain(c, hist, col, end, out, scale, f, g):
    """Backward (adjoint, up-flow) chain of cell ``c`` along one axis, newest transition first:
    f_0 = e_c, f_{k+1} = T_k^T f_k with T_k = (n, w−, w0, w+) of ``hist[end − 1 − k, col:col + 4]``,
    i.e. (T^T f)_j = w0 f_j + w+ f_{j+1} + w− f_{j−1}. Row k of ``out`` (L × size) is f_k, or with
    ``scale`` > 0 scale · (f_k h_k) (the matrix product's left operand, transposed): rows, so every
    write is contiguous. f is padded with a zero cell at each end (the edge cells have no
    neighbour there; adding 0 changes no sum), so the loop vectorises. ``f``, ``g``: the caller's
    buffers of at least size + 2 (no allocation per tick)."""
    L, size = out.shape
    f[: size + 2] = 0.0
    g[0] = 0.0
    g[size + 1] = 0.0
    f[c + 1] = 1.0
    for k in range(L):
        i = end - 1 - k
        if scale > 0.0:
            sh = scale * hist[i, 0]
            for j in range(size):
                out[k, j] = sh * f[j + 1]
        else:
            for j in range(size):
                out[k, j] = f[j + 1]
        if k == L - 1:
            break  # nothing older is emitted: the oldest transition is never needed
        n = int(hist[i, col])
        wm, w0, wp = hist[i, col + 1], hist[i, col + 2], hist[i, col + 3]
        for _ in range(n):
            for j in range(1, size + 1):
                g[j] = w0 * f[j] + wp * f[j + 1] + wm * f[j - 1]
            f, g = g, f


@njit(cache=True)
def expected_filaments(hist, start, end, ix, iy, rate, out, fx_buf, a_buf, f, g):
    """μ_S(c, now) for every source cell S into ``out`` (ny, nx), c = (iy, ix): r Σ_i h_i f^y_i ⊗ f^x_i
    over the window's transitions (the backward pass, exact for the separable T = T_y ⊗ T_x).
    Emission k (after transition k) is moved by the transitions newer than k: row k of the chains.
    ``fx_buf`` (≥ L·nx), ``a_buf`` (≥ L·ny), ``f``, ``g`` (≥ max(nx, ny) + 2): the map's buffers,
    so a tick allocates nothing (a ~200 kB pair per tick cost a page-fault storm in a Dask worker,
    whose nanny sets MALLOC_TRIM_THRESHOLD_)."""
    ny, nx = out.shape
    L = end - start
    if L == 0 or rate == 0.0:
        out[:, :] = 0.0
        return
    fx = fx_buf[: L * nx].reshape((L, nx))
    a = a_buf[: L * ny].reshape((L, ny))
    _chain(ix, hist, 1, end, fx, 0.0, f, g)
    _chain(iy, hist, 5, end, a, rate, f, g)
    np.dot(a.T, fx, out)


@njit(cache=True)
def transition_and_observe(state, hist, ctr, hsum, h, n_sub, u, v, ix, iy, detected, prm, em, work):
    """The first half of a tick, in place: ``n_sub`` transitions of h / n_sub s by the flow (u, v),
    each appended to the window and applied to the presence map (``em`` = expm1(−r h w) of the
    source posterior w, so 1 − q = 1 + em); then, if the vehicle is in the grid (iy >= 0), Bayes on
    its cell of the presence map. ``hist`` must have room for ``n_sub`` more rows after ``ctr[1]``."""
    presence = state[0]
    spread, cell, window = prm[PRM_SPREAD], prm[PRM_CELL], prm[PRM_WINDOW]
    hs = h / n_sub
    for _ in range(n_sub):
        nxs, wmx, w0x, wpx = axis_operator(u, spread, hs, cell)
        nys, wmy, w0y, wpy = axis_operator(v, spread, hs, cell)
        e = ctr[1]
        hist[e, 0] = hs
        hist[e, 1] = nxs
        hist[e, 2] = wmx
        hist[e, 3] = w0x
        hist[e, 4] = wpx
        hist[e, 5] = nys
        hist[e, 6] = wmy
        hist[e, 7] = w0y
        hist[e, 8] = wpy
        ctr[1] = e + 1
        hsum[0] += hs
        while ctr[1] - ctr[0] > 1 and hsum[0] - hist[ctr[0], 0] >= window - 1e-9:
            hsum[0] -= hist[ctr[0], 0]
            ctr[0] += 1
        # presence: odor from the parent cells (T m) or released by the source into the cell
        _push_x(presence, work, nxs, wmx, w0x, wpx)
        _push_y(presence, work, nys, wmy, w0y, wpy)
        for r in range(presence.shape[0]):
            for j in range(presence.shape[1]):
                m = min(presence[r, j], 1.0)
                presence[r, j] = 1.0 - (1.0 - m) * (1.0 + em[r, j])
    if iy < 0:
        return
    pd, pf = prm[PRM_PD], prm[PRM_PF]
    m = presence[iy, ix]
    if detected:
        a1, b1 = pd, pf
    else:
        a1, b1 = 1.0 - pd, 1.0 - pf
    den = a1 * m + b1 * (1.0 - m)
    presence[iy, ix] = a1 * m / den if den > 0.0 else m


#: below these arguments the series are exact in double precision (next term < 1e-16 relative)
SERIES_EXPM1 = 1e-5
SERIES_LOG1P = 1e-6


@njit(cache=True, inline="always")
def _expm1_neg(x):
    """expm1(−x) for x ≥ 0: −x + x²/2 − x³/6 below SERIES_EXPM1 (the next term is x⁴/24, < 5e-17 of
    the result), else libm."""
    if x < SERIES_EXPM1:
        return -x + x * x * (0.5 - x * (1.0 / 6.0))
    return math.expm1(-x)


@njit(cache=True, inline="always")
def _log1p(y):
    """log1p(y): y − y²/2 + y³/3 below SERIES_LOG1P in magnitude (next term < 3e-19 relative), else libm."""
    if abs(y) < SERIES_LOG1P:
        return y * (1.0 - y * (0.5 - y * (1.0 / 3.0)))
    return math.log1p(y)


_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 in two parts (Cody & Waite): k·_LN2_HI is exact
_LN2_LO = 1.90821492927058770002e-10
_MAGIC = 6755399441055744.0  # 1.5·2^52: y + _MAGIC rounds y to the integer held in the low mantissa bits
_MAGIC_BITS = 0x4338000000000000
_EXP_MIN = -708.0  # exp below this is < 3e-308: taken as 0


@njit(cache=True)
def exp_nonpositive(x, out, scratch):
    """``out`` = exp(``x``) for x ≤ 0 (1-D, any length; ``scratch`` as long), in three loops LLVM
    vectorises on AVX2 (libm's exp is one call per element, numpy's SIMD exp needs AVX-512):
    x = k ln 2 + r with |r| ≤ ln 2 / 2 (k by the round-to-integer trick, no float->int conversion),
    exp(r) by its Taylor series to r^13 (remainder < 5e-18 relative), 2^k built in the exponent
    bits. Within 2 ulp of libm; below −708 (and −inf) it gives 0."""
    n = x.shape[0]
    bits = scratch.view(np.int64)
    for i in range(n):
        xi = max(x[i], _EXP_MIN)
        t = xi * _LOG2E + _MAGIC
        scratch[i] = t
        k = t - _MAGIC
        r = (xi - k * _LN2_HI) - k * _LN2_LO
        out[i] = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (
            1.0 / 720.0 + r * (1.0 / 5040.0 + r * (1.0 / 40320.0 + r * (1.0 / 362880.0 + r * (
                1.0 / 3628800.0 + r * (1.0 / 39916800.0 + r * (1.0 / 479001600.0 + r * (1.0 / 6227020800.0)))))))))))))
    for i in range(n):
        bits[i] = (bits[i] - _MAGIC_BITS + 1023) << 52  # the float 2^k
    for i in range(n):
        out[i] = out[i] * scratch[i] if x[i] > _EXP_MIN else 0.0


#: ρ_m at most this: a miss's log-probability by the series of log1p (18 terms, < 1e-19 absolute)
SERIES_RHO = 0.1


@njit(cache=True, inline="always")
def _log1p_small(y):
    """log1p(y) for |y| ≤ SERIES_RHO: Σ_(k ≤ 18) (−1)^(k+1) y^k / k by Horner (the remainder is
    below 0.1^19 / 19 < 1e-20); no division and no branch, so the loop vectorises (a division kept
    LLVM from it)."""
    c = 1.0 / 18.0
    for k in range(17, 0, -1):  # unrolled by LLVM: k is a constant range
        c = 1.0 / k - y * c
    return y * c


@njit(cache=True)
def presence_release(w, rh, em):
    """``em`` = expm1(−r h w) per cell of the source posterior ``w`` (``rh`` = r h): 1 − P(the source
    released odor into the cell in h), the presence map's source term."""
    for r in range(w.shape[0]):
        for j in range(w.shape[1]):
            em[r, j] = _expm1_neg(rh * w[r, j])


@njit(cache=True)
def score(state, hist, ctr, ix, iy, n_det, n_miss, prm, mu, fx_buf, a_buf, f, g, s1, s2):
    """The source likelihood's update for ``n_det`` detections and ``n_miss`` misses seen in cell
    (iy, ix), all scored with μ_S(c, now), in one compiled pass: the backward pass into ``mu``, then
    per cell the log-probability of the observations, tempered (× evidence_weight) into the
    log-likelihood, and the normalised posterior. A miss has probability (1 − P_f)(1 + ρ_m e) and a
    detection P_f (1 − ρ_d e), e = expm1(−μ), ρ_m = (P_d − P_f)/(1 − P_f), ρ_d = (P_d − P_f)/P_f:
    their logs are log(1 − P_f) + log1p(ρ_m e) and log P_f + log1p(−ρ_d e). Misses alone (most
    scorings) with ρ_m ≤ SERIES_RHO take vectorised loops (``exp_nonpositive``, the series of
    log1p: the log-likelihood is a sum, so e is needed to 1e-16 absolute, which exp(−μ) − 1 gives);
    a detection takes libm with the exact series for tiny arguments. ``s1``, ``s2``: scratch of
    ny·nx."""
    expected_filaments(hist, ctr[0], ctr[1], ix, iy, prm[PRM_RATE], mu, fx_buf, a_buf, f, g)
    loglik, post, log_prior = state[1], state[2], state[3]
    ny, nx = mu.shape
    n = ny * nx
    ew, pd, pf = prm[PRM_EW], prm[PRM_PD], prm[PRM_PF]
    rho_m = (pd - pf) / (1.0 - pf)
    c_m = math.log1p(-pf)
    ll_flat = loglik.reshape(n)
    lp_flat = post.reshape(n)
    prior_flat = log_prior.reshape(n)
    if n_det == 0 and rho_m <= SERIES_RHO:
        x = s1
        mu_flat = mu.reshape(n)
        for i in range(n):
            x[i] = -mu_flat[i]
        exp_nonpositive(x, s1, s2)  # in place: s1 = exp(−μ)
        wm = ew * n_miss
        for i in range(n):
            ll_flat[i] += wm * (c_m + _log1p_small(rho_m * (s1[i] - 1.0)))
            lp_flat[i] = prior_flat[i] + ll_flat[i]
    else:
        direct = pf <= 0.0  # no false alarms: a detection where μ = 0 is impossible (log 0)
        rho_d = 0.0 if direct else (pd - pf) / pf
        c_d = -np.inf if direct else math.log(pf)
        for r in range(ny):
            for j in range(nx):
                e = _expm1_neg(mu[r, j])
                ll = 0.0
                if n_miss > 0:
                    ll += n_miss * (c_m + _log1p(rho_m * e))
                if n_det > 0:
                    ll += n_det * (math.log(pd * -e) if direct else c_d + _log1p(-rho_d * e))
                loglik[r, j] += ew * ll
                post[r, j] = log_prior[r, j] + loglik[r, j]
    top = -np.inf
    for i in range(n):
        top = max(top, lp_flat[i])
    for i in range(n):
        s1[i] = lp_flat[i] - top
    exp_nonpositive(s1, lp_flat, s2)
    total = 0.0
    for i in range(n):
        total += lp_flat[i]
    for i in range(n):
        lp_flat[i] /= total
