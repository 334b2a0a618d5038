"""Numba kernels of the Bayesian peers: the detection models, Bayes' update, the expected entropy change.

All compiled code of cpt_peers lives in this one module on purpose (as ``cpt_sim.core.kernels``):
numba's on-disk cache is keyed on each function's source file, so a kernel calling a helper in
another file could silently run a stale cached copy after that file changed. No fastmath: the
runner and the nodes must compute bit-identical posteriors.

A detection model is a kind and its constants in one float64 array ``m`` (``encounter.model_constants``):

* ``m[0] = VERGASSOLA``: [kind, V_x, V_y, p_f, ln(R / ln(λ/a)), 1/(2D), λ, a, Δt] — Vergassola's
  mean encounter rate, a Poisson sample of Δt s;
* ``m[0] = CALIBRATED``: [kind, f̂_x, f̂_y, p_f, u² + s², s², K, a_1..a_K, peak_1..peak_K, σ_1..σ_K] —
  the measured hit map: down-flow of the source a Gaussian across the flow of peak ``peak(a)`` and
  width ``σ(a)`` (linear between the K knots a_k, constant beyond), up-flow a Gaussian edge of
  width u; s the source's position spread within one hypothesis (a grid cell), convolved in.

K₀ (the modified Bessel function of the second kind, order 0) by the polynomial approximations of
Abramowitz & Stegun, *Handbook of Mathematical Functions* (1964), 9.8.1 (I₀, |x| ≤ 3.75), 9.8.5
(K₀, 0 < x ≤ 2) and 9.8.6 (K₀, x ≥ 2); |error| < 1e-7 relative to K₀ (A&S), tested against scipy.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

VERGASSOLA = 0.0
CALIBRATED = 1.0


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
def _vergassola(dx, dy, m):
    rho = math.sqrt(dx * dx + dy * dy)
    a = m[7]
    if rho < a:
        rho = a
    lr = m[4] + (dx * m[1] + dy * m[2]) * m[5] + log_k0(rho / m[6])
    if lr > 50.0:
        lr = 50.0
    return -math.expm1(-m[8] * math.exp(lr))


@njit(cache=True)
def _calibrated(dx, dy, m):
    ux = m[1]
    uy = m[2]
    if ux == 0.0 and uy == 0.0:  # no flow measured yet: no frame, the profile by distance alone
        along = math.sqrt(dx * dx + dy * dy)
        cross = 0.0
    else:
        along = dx * ux + dy * uy
        cross = dy * ux - dx * uy
    k = int(m[6])
    knot, peak, sig = 7, 7 + k, 7 + 2 * k
    edge = 1.0
    if along <= m[knot]:
        pk, sg = m[peak], m[sig]
        if along < m[knot]:
            da = along - m[knot]
            edge = math.exp(-da * da / (2.0 * m[4]))
    elif along >= m[knot + k - 1]:
        pk, sg = m[peak + k - 1], m[sig + k - 1]
    else:
        i = 1
        while m[knot + i] < along:
            i += 1
        f = (along - m[knot + i - 1]) / (m[knot + i] - m[knot + i - 1])
        pk = m[peak + i - 1] + f * (m[peak + i] - m[peak + i - 1])
        sg = m[sig + i - 1] + f * (m[sig + i] - m[sig + i - 1])
    s2 = sg * sg
    se2 = s2 + m[5]
    return edge * pk * math.sqrt(s2 / se2) * math.exp(-cross * cross / (2.0 * se2))


@njit(cache=True)
def _hit(x, y, sx, sy, m):
    """P(detection in one sample | searcher at (x, y), source at (sx, sy)) under the model ``m``."""
    if m[0] == CALIBRATED:
        q = _calibrated(x - sx, y - sy, m)
    else:
        q = _vergassola(x - sx, y - sy, m)
    return m[3] + (1.0 - m[3]) * q


@njit(cache=True)
def hit_probability(x, y, sx, sy, m, out):
    """h(r | r₀ᵢ) for one searcher position (x, y) and sources (sx[i], sy[i]) into ``out``."""
    for i in range(sx.shape[0]):
        out[i] = _hit(x, y, sx[i], sy[i], m)


@njit(cache=True)
def binary_likelihood(cand_x, cand_y, sx, sy, m, out):
    """``out[j, 1, i]`` = h(candidate j | source i), ``out[j, 0, i]`` = 1 − h: a binary detector's two
    outcomes at each candidate position, the observation model of ``entropy_change``."""
    for j in range(cand_x.shape[0]):
        for i in range(sx.shape[0]):
            h = _hit(cand_x[j], cand_y[j], sx[i], sy[i], m)
            out[j, 1, i] = h
            out[j, 0, i] = 1.0 - h


@njit(cache=True)
def _posterior_term(p, lk, i, here, weight, p_find):
    """One cell's unnormalised posterior: its prior after "not found here", times its tempered evidence."""
    if i == here:
        p *= 1.0 - p_find
    if weight != 1.0:
        lk = lk ** weight
    return p * lk


@njit(cache=True)
def bayes_update(post, lik, here, weight, p_find):
    """Bayes' rule in place: ``post ∝ post · lik**weight``, after "not found here" (the cell ``here``,
    −1 for none, keeps 1 − p_find of its probability: OTTO's and Vergassola's searcher would have
    found a source there). ``weight`` < 1 tempers the evidence of correlated samples. Returns the
    normaliser; 0 (an observation the model calls impossible) leaves ``post`` unchanged."""
    n = post.shape[0]
    tot = 0.0
    for i in range(n):
        tot += _posterior_term(post[i], lik[i], i, here, weight, p_find)
    if not (tot > 0.0 and tot < math.inf):
        return 0.0
    inv = 1.0 / tot
    for i in range(n):
        post[i] = _posterior_term(post[i], lik[i], i, here, weight, p_find) * inv
    return tot


@njit(cache=True)
def entropy(post):
    """Shannon entropy −Σ p ln p (nats), 0 ln 0 = 0."""
    s = 0.0
    for i in range(post.shape[0]):
        p = post[i]
        if p > 0.0:
            s -= p * math.log(p)
    return s


@njit(cache=True)
def entropy_change(post, lik, found, weight, p_find, floor, out):
    """Vergassola's expected entropy change ΔS of each candidate move j into ``out[j]``.

    ``post``: the normalised posterior over the cells; ``lik[j, k, i]`` = P(observation class k |
    searcher at candidate j, source in cell i) (classes sum to 1); ``found[j]``: the cell candidate j
    lies in (−1: none). With P_j = p_find · post[found[j]] the chance the search ends there,

        ΔS_j = (1 − P_j) · Σ_k ρ_k S_k − S,

    ρ_k = Σ_i q_i lik[j, k, i] the predicted probability of class k and S_k the entropy of the
    posterior after it (q = the posterior after "not found at j"; the update tempered by ``weight``,
    as ``bayes_update``). Cells with P < ``floor`` are left out. One pass per class: with
    A = Σ r, B = Σ r ln r over the unnormalised outcome posterior r, its entropy is ln A − B / A.
    """
    n = post.shape[0]
    S = entropy(post)
    for j in range(lik.shape[0]):
        f = found[j]
        pj = post[f] * p_find if f >= 0 else 0.0
        rest = 1.0 - pj
        if rest <= 1e-300:
            out[j] = -S
            continue
        expected = 0.0
        for k in range(lik.shape[1]):
            rho = 0.0
            a = 0.0
            b = 0.0
            for i in range(n):
                p = post[i]
                if p < floor:
                    continue
                if i == f:
                    p *= 1.0 - p_find
                q = p / rest
                lk = lik[j, k, i]
                rho += q * lk
                if weight != 1.0:
                    lk = lk ** weight
                r = q * lk
                if r > 0.0:
                    a += r
                    b += r * math.log(r)
            if a > 0.0:
                expected += rho * (math.log(a) - b / a)
        out[j] = rest * expected - S
    return S


@njit(cache=True)
def reweight(w, lik, weight):
    """Particle weights in place: ``w ∝ w · lik**weight``; returns the normaliser (0: unchanged)."""
    return bayes_update(w, lik, -1, weight, 0.0)


def warm_up() -> None:
    """Compile (or load from the cache) every kernel once, before a timed run or a fork."""
    z = np.zeros(2)
    mv = np.array([VERGASSOLA, 1.0, 0.0, 0.001, 0.0, 0.1, 3.0, 0.1, 0.8])
    mc = np.array([CALIBRATED, 1.0, 0.0, 0.001, 0.1, 0.0, 2.0, 0.0, 1.0, 0.5, 0.4, 0.2, 0.5])
    for m in (mv, mc):
        hit_probability(0.0, 0.0, z, z, m, np.empty(2))
        binary_likelihood(z, z, z, z, m, np.empty((2, 2, 2)))
    p = np.array([0.5, 0.5])
    bayes_update(p.copy(), p, 0, 0.5, 1.0)
    reweight(p.copy(), p, 1.0)
    entropy_change(p, np.full((2, 2, 2), 0.5), np.array([0, -1]), 1.0, 1.0, 0.0, np.empty(2))


@njit(cache=True)
def weighted_moments(w, x, y):
    """(Σ w x, Σ w y, Σ w dx², Σ w dy², Σ w dx dy) with d = r − the weighted mean, in two passes over
    the points and no temporary array (``encounter.spread`` runs at every sample of a peer)."""
    mx = my = 0.0
    for i in range(w.shape[0]):
        mx += w[i] * x[i]
        my += w[i] * y[i]
    sxx = syy = sxy = 0.0
    for i in range(w.shape[0]):
        dx, dy = x[i] - mx, y[i] - my
        sxx += w[i] * (dx * dx)
        syy += w[i] * (dy * dy)
        sxy += w[i] * (dx * dy)
    return mx, my, sxx, syy, sxy
