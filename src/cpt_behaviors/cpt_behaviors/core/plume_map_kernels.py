"""Numba kernels of the plume map (``core.plume_map``): the loops of a tick.

All compiled code of the map lives in this one module on purpose: numba's on-disk cache
(``cache=True``) is keyed on the source file of each function, so a kernel calling a helper in
another file could silently run a stale cached copy after that file changed (as ``cpt_sim.core.kernels``).

The arithmetic is the map's formulation term by term, in the same order (see ``core.plume_map``):
the donor-cell transition of the odor-presence map, the backward chains and their contraction into
μ_S(c) for every source cell S (one BLAS matrix product), the tempered Bayes update of the source
log-likelihood. The transcendental functions of a tick (expm1, log, exp over every cell) stay in
numpy, whose vectorised loops are ~10x faster than numba's scalar libm calls here; ``PlumeMap.update``
interleaves the two.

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
def _chain(c, hist, col, end, out, scale):
    """Backward (adjoint, up-flow) chain of cell ``c`` along one axis, newest transition first:
    f_0 = e_c, f_{k+1} = T_k^T f_k with T_k = (n, w−, w0, w+) of ``hist[end − 1 − k, col:col + 4]``,
    i.e. (T^T f)_j = w0 f_j + w+ f_{j+1} + w− f_{j−1}. Row k of ``out`` (L × size) is f_k; with
    ``scale`` > 0, column k of ``out`` (size × L) is scale · (f_k h_k) instead (the matrix product's
    left operand, C-ordered). f is padded with a zero cell at each end (the edge cells have no
    neighbour there; adding 0 changes no sum), so the loop vectorises."""
    size = out.shape[0] if scale > 0.0 else out.shape[1]
    L = out.shape[1] if scale > 0.0 else out.shape[0]
    f = np.zeros(size + 2)
    g = np.zeros(size + 2)
    f[c + 1] = 1.0
    for k in range(L):
        i = end - 1 - k
        if scale > 0.0:
            h = hist[i, 0]
            for j in range(size):
                out[j, k] = scale * (f[j + 1] * h)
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
def expected_filaments(hist, start, end, ix, iy, rate, out):
    """μ_S(c, now) for every source cell S into ``out`` (ny, nx), c = (iy, ix): r Σ_i h_i f^y_i ⊗ f^x_i
    over the window's transitions (the backward pass, exact for the separable T = T_y ⊗ T_x).
    Emission k (after transition k) is moved by the transitions newer than k: row k of the chains."""
    ny, nx = out.shape
    L = end - start
    if L == 0 or rate == 0.0:
        out[:, :] = 0.0
        return
    fx = np.empty((L, nx))
    a = np.empty((ny, L))
    _chain(ix, hist, 1, end, fx, 0.0)
    _chain(iy, hist, 5, end, a, rate)
    np.dot(a, fx, out)


@njit(cache=True)
def transition_and_observe(state, hist, ctr, hsum, h, n_sub, u, v, ix, iy, detected, prm, em, work):
    """The first half of a tick, in place: ``n_sub`` transitions of h / n_sub s by the flow (u, v),
    each appended to the window and applied to the presence map (``em`` = expm1(−r h w) of the
    source posterior w, so 1 − q = 1 + em); then, if the vehicle is in the grid (iy >= 0), Bayes on
    its cell of the presence map and μ_S(c) into ``work``. ``hist`` must have room for ``n_sub``
    more rows after ``ctr[1]``."""
    presence = state[0]
    spread, cell, rate, window = prm[PRM_SPREAD], prm[PRM_CELL], prm[PRM_RATE], prm[PRM_WINDOW]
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
    expected_filaments(hist, ctr[0], ctr[1], ix, iy, rate, work)


@njit(cache=True)
def detection_probability(em, detected, prm):
    """In place: expm1(−μ) -> the probability of the observation, P_f + (P_d − P_f)(1 − e^−μ) for a
    detection, 1 minus that for a miss."""
    pd, pf = prm[PRM_PD], prm[PRM_PF]
    for r in range(em.shape[0]):
        for j in range(em.shape[1]):
            p1 = pf + (pd - pf) * (-em[r, j])
            em[r, j] = p1 if detected else 1.0 - p1


@njit(cache=True)
def accumulate(state, em, prm):
    """In place: the log-probability of the observation ``em`` is added, tempered, to the source
    log-likelihood; ``em`` becomes log prior + log-likelihood; returns its maximum."""
    loglik, log_prior = state[1], state[3]
    ew = prm[PRM_EW]
    top = -np.inf
    for r in range(em.shape[0]):
        for j in range(em.shape[1]):
            loglik[r, j] += ew * em[r, j]
            lp = log_prior[r, j] + loglik[r, j]
            em[r, j] = lp
            if lp > top:
                top = lp
    return top
