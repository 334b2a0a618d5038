"""OTTO's 2-D source-tracking POMDP: the reference's own ground for cpt's infotaxis decision core.

Written for cpt from OTTO's documentation (Loisy & Eloy, C0PEP0D/otto: ``docs/pomdp_description.rst``,
``pomdp_model.rst``, ``pomdp_initialization.rst``, ``pomdp_bayes.rst``, ``policies_evaluation.rst``),
no code copied. An N x N grid; the source sits in one cell; the agent moves to a neighbouring cell
along the grid axes (4 moves; staying is not allowed; a move off the grid is not offered). After
the move it either enters the source cell (found: the episode ends) or receives h hits, Poisson
with mean

    μ(d) = I · K₀(d / L) / ln(2L),   d = |x_source − x_agent| in cells,

observed as the classes 0, 1, ..., K − 2, ≥ K − 1 (OTTO's ``N_HITS``; K = 4 for L = 1, I = 2). The
agent knows the model; its belief is updated by Bayes' rule with "not found here" (its cell
zeroed) and the class's likelihood. Initialisation: the agent at the centre, a first non-zero hit
h₀ drawn with P(h₀) ∝ Σ_r P(h₀ | μ(r)) · 2πr (an infinite domain with a uniform source), the prior
the uniform belief (the centre excluded) after h₀, the source drawn from it.

Two ways to play an episode, both with the same decision core (``infotaxis_core.InfotaxisCore``):

* ``play_drawn``: the source is drawn and the episode ends on entering its cell (at most ``t_max``
  steps), hits drawn from the true source — the protocol of the issue's description;
* ``play_belief``: OTTO's own evaluation protocol (``evaluate.py``, "policies_evaluation"): no source
  is drawn, the hits come from the belief's predictive distribution and each step adds its chance
  of finding the source, until P(not found yet) < ``stop_p`` (or ``t_max``, or the agent is stuck
  going back and forth: more than 8 repeats). Same distribution of arrival times, much smaller
  variance, and P(never found) down to 1e-7.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import k0
from scipy.stats import poisson

from .infotaxis_core import InfotaxisCore

__all__ = ["OttoParams", "SourceTracking", "belief_stats", "drawn_stats"]

#: OTTO's 2-D moves in its action order: axis 0 down, up; axis 1 down, up
MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))


@dataclass(frozen=True)
class OttoParams:
    """The POMDP's parameters (OTTO's names in brackets); defaults: the issue's case, L = 1, I = 2.

    Attributes
    ----------
    n_grid : N, the grid's linear size in cells, odd (``N_GRID``; OTTO's automatic value for L = 1).
    lambda_over_dx : L, the dispersion length in cells (``LAMBDA_OVER_DX``).
    r_dt : I, the source intensity (``R_DT``).
    n_hits : K, hit classes 0 .. K − 1, the last one "≥ K − 1" (``N_HITS``; OTTO's automatic value).
    t_max : steps at most (``STOP_t``; OTTO's automatic value in 2-D: 500 L).
    stop_p : OTTO's evaluation stops once P(not found yet) < stop_p (``STOP_p``).
    """

    n_grid: int = 19
    lambda_over_dx: float = 1.0
    r_dt: float = 2.0
    n_hits: int = 4
    t_max: int = 500
    stop_p: float = 1e-6


class SourceTracking:
    """The environment's tables: the observation model of every agent cell, the initial hits."""

    def __init__(self, params: OttoParams | None = None) -> None:
        self.params = p = params or OttoParams()
        n, L = p.n_grid, p.lambda_over_dx
        if n < 3 or n % 2 == 0:
            raise ValueError(f"n_grid: {n} is not an odd size >= 3")
        self.n = n
        self.centre = (n // 2) * n + n // 2
        off = np.arange(-(n - 1), n)
        d = np.hypot(*np.meshgrid(off, off, indexing="ij"))
        # at d = 0 OTTO's model takes μ(1) (the agent is never observed there: it would have found the
        # source); the core's "not found here" rules that cell out, so the table need not
        table = self.classes(self.mean_hits(np.maximum(d, 1.0)))
        ia, ja = np.divmod(np.arange(n * n), n)
        # lik[agent, k, source] = P(class k | agent, source): the table at the source's offset
        di = ia[None, :] - ia[:, None] + n - 1
        dj = ja[None, :] - ja[:, None] + n - 1
        self.lik = np.ascontiguousarray(np.transpose(table[:, di, dj], (1, 0, 2)))
        r = np.arange(1, int(1000 * L))
        shell = self.classes(self.mean_hits(r.astype(float))) * (2.0 * math.pi * r)
        w = shell.sum(axis=1)
        w[0] = 0.0  # the search starts after a non-zero hit
        self.p_initial_hit = w / w.sum()

    def mean_hits(self, d: np.ndarray) -> np.ndarray:
        """μ(d) = I K₀(d/L) / ln(2L) (OTTO's 2-D model; agent size a = Δx / 2, so λ/a = 2L)."""
        p = self.params
        return p.r_dt * k0(d / p.lambda_over_dx) / math.log(2.0 * p.lambda_over_dx)

    def classes(self, mu: np.ndarray) -> np.ndarray:
        """P(class k | μ) for k = 0 .. K − 1 (the last: ≥ K − 1 hits), shape (K, *mu.shape)."""
        K = self.params.n_hits
        out = np.stack([poisson.pmf(k, mu) for k in range(K - 1)])
        return np.concatenate([out, np.maximum(0.0, 1.0 - out.sum(axis=0))[None]])

    def prior(self, hit: int) -> np.ndarray:
        """The belief after the initial hit at the centre: uniform (the centre excluded) x its likelihood."""
        u = np.ones(self.n * self.n)
        u[self.centre] = 0.0
        b = u * self.lik[self.centre, hit]
        return b / b.sum()

    def candidates(self, cell: int) -> np.ndarray:
        """The cells the 4 moves reach from ``cell`` (those off the grid left out), in OTTO's order."""
        i, j = divmod(cell, self.n)
        return np.array([(i + di) * self.n + j + dj for di, dj in MOVES
                         if 0 <= i + di < self.n and 0 <= j + dj < self.n], dtype=np.int64)

    def _start(self, rng, evidence_weight: float) -> tuple[InfotaxisCore, np.ndarray]:
        hit = _draw(self.p_initial_hit, rng)
        prior = self.prior(hit)
        return InfotaxisCore(prior, evidence_weight=evidence_weight), prior

    def _move(self, core: InfotaxisCore, agent: int) -> int:
        cands = self.candidates(agent)
        return int(cands[core.choose(self.lik[cands], cands)])

    def play_drawn(self, rng: np.random.Generator, evidence_weight: float = 1.0, not_found_here: bool = True) -> int:
        """One episode with a drawn source: the step at which the agent enters its cell (0: never)."""
        core, prior = self._start(rng, evidence_weight)
        source = _draw(prior, rng)
        agent, stuck = self.centre, _Stuck(self.centre)
        for t in range(1, self.params.t_max + 1):
            agent = self._move(core, agent)
            if agent == source:
                return t
            hit = _draw(self.lik[agent, :, source], rng)
            core.observe(self.lik[agent, hit], agent if not_found_here else -1)
            if stuck(agent):
                return 0
        return 0

    def play_belief(self, rng: np.random.Generator, evidence_weight: float = 1.0,
                    not_found_here: bool = True) -> tuple[float, np.ndarray, float]:
        """One episode of OTTO's evaluation: (E[T], P(found by step t) for t = 0 .. t_max, P(not found))."""
        p = self.params
        core, _ = self._start(rng, evidence_weight)
        cdf = np.zeros(p.t_max + 1)
        agent, stuck = self.centre, _Stuck(self.centre)
        t_mean, p_nf, t = 0.0, 1.0, 0
        for t in range(1, p.t_max + 1):
            agent = self._move(core, agent)
            p_end = float(core.p[agent])
            t_mean += p_nf
            cdf[t] = 1.0 - p_nf * (1.0 - p_end)
            p_nf *= 1.0 - p_end
            if p_nf < p.stop_p or p_end > 1.0 - 1e-10:
                break
            q = core.p.copy()
            q[agent] = 0.0
            hit = _draw(self.lik[agent] @ (q / q.sum()), rng)
            core.observe(self.lik[agent, hit], agent if not_found_here else -1)
            if stuck(agent):
                break
        cdf[t + 1:] = cdf[t]
        return t_mean, cdf, p_nf


class _Stuck:
    """OTTO's "agent stuck" test: back where it was two moves ago more than 8 times in a row."""

    def __init__(self, start: int) -> None:
        self.prev, self.prev2, self.repeats = start, -1, 0

    def __call__(self, agent: int) -> bool:
        self.repeats = self.repeats + 1 if agent == self.prev2 else 0
        self.prev2, self.prev = self.prev, agent
        return self.repeats > 8


def _draw(p: np.ndarray, rng: np.random.Generator) -> int:
    c = np.cumsum(p)
    return int(min(np.searchsorted(c, rng.random() * c[-1], side="right"), p.shape[0] - 1))


def _percentiles(cdf: np.ndarray, ps=(0.5, 0.99)) -> list[float]:
    """OTTO's percentiles: the step where the CDF crosses P, linear between the steps around it."""
    out = []
    for P in ps:
        b = int(np.searchsorted(cdf, P, side="left"))
        out.append(math.nan if b >= cdf.shape[0] else (b - 1) + (P - cdf[b - 1]) / (cdf[b] - cdf[b - 1]))
    return out


def belief_stats(env: SourceTracking, episodes: int, seed: int, **kw) -> dict:
    """OTTO's statistics over ``episodes`` of ``play_belief``: the mean of T with its 95 % half-width
    (1.96 x the standard error of the episodes' E[T], as OTTO prints it), median, 99th percentile
    and P(never found)."""
    rng = np.random.default_rng(seed)
    means, cdf = np.empty(episodes), np.zeros(env.params.t_max + 1)
    for e in range(episodes):
        means[e], c, _ = env.play_belief(rng, **kw)
        cdf += c
    cdf /= episodes
    pdf = np.diff(cdf, prepend=0.0)
    t = np.arange(cdf.shape[0])
    med, p99 = _percentiles(cdf)
    return {"mean": float(np.sum(t * pdf) / np.sum(pdf)), "half_width": 1.96 * float(np.std(means)) / math.sqrt(episodes),
            "median": med, "p99": p99, "p_not_found": float(1.0 - cdf[-1]), "episodes": episodes}


def drawn_stats(env: SourceTracking, episodes: int, seed: int, **kw) -> dict:
    """The same statistics over ``episodes`` of ``play_drawn`` (the mean over the episodes that found
    the source; its 95 % half-width 1.96 x the standard error of T)."""
    rng = np.random.default_rng(seed)
    T = np.array([env.play_drawn(rng, **kw) for _ in range(episodes)])
    found = T[T > 0]
    cdf = np.array([np.mean((T > 0) & (T <= s)) for s in range(env.params.t_max + 1)])
    med, p99 = _percentiles(cdf)
    return {"mean": float(found.mean()), "half_width": 1.96 * float(found.std()) / math.sqrt(found.size),
            "median": med, "p99": p99, "p_not_found": float(np.mean(T == 0)), "episodes": episodes}
