"""Particle-filter source estimation: steer to the estimate, declare when the particles have converged.

After Li, Meng, Wang & Zeng, "Odor source localization using a mobile robot in outdoor airflow
environments with a particle filter algorithm" (Autonomous Robots 30, 281–292, 2011) and the
``particle_filter`` of MAPIRlab GasSourceLocalization (GSL, ``ParticleFilter.cpp``): particles are
source hypotheses, weighted by every sample; the vehicle heads for their mean; the source is
declared when they have converged. Written for cpt from those descriptions. The likelihood is not
Li et al.'s puff model of the wind history but the detection model both Bayesian peers use
(``cpt_peers.core.encounter``: the simulator's calibrated hit map; ``evidence_weight`` tempers it),
so the two differ in how they search and declare, not in what they believe. As GSL's:

* Wind history: the measured flow averaged over ``wind_dt`` s (mean speed, mean direction), the
  last ``wind_history`` averages kept.
* Generation along the wind history: starting at the vehicle, each older average steps one
  ``wind_dt`` back up-flow (r_{k+1} = r_k − w_k·Δt); a particle picks one of those points at random
  and is drawn from a Gaussian around it whose standard deviation grows with the stretch of
  history walked (GSL: the wind's standard deviation over the newest k averages, normalised by
  the whole history, x Δt; at least 0.1 m, GSL's spread at the vehicle). The filter starts at the
  first detection (GSL waits for gas) with ``n_particles`` so generated, equally weighted.
* Update, once per fluorometer sample at the vehicle's position r: w_i ← w_i · h(r | r₀ᵢ)^w after
  a detection, w_i · (1 − h(r | r₀ᵢ))^w after a miss; normalise.
* Resampling when the effective sample size 1 / Σ w_i² falls below ``resample_ess`` · N (GSL:
  N / 4). ``regenerate`` (GSL's): a particle heavier than 1/N spawns min(``max_spawn``, ⌊w·N⌋)
  children N(0, ``spawn_std``²) around it, a lighter one survives with probability ``keep_light``
  (at most 2N particles), and new particles generated along the current wind history fill the set
  up to N; all equally weighted. ``jitter`` (cpt's earlier rule): systematic resampling, then each
  particle moves by N(0, ``jitter``²).
* Estimate: the weighted mean. Convergence (``convergence``): ``gsl``, the rms distance of the
  particles from it, sqrt(Σ w_i·|r_i − r̄|²) (GSL's and GrGSL's test), or ``largest_axis``, the
  standard deviation along the cloud's longest axis.
* Steering: active from the first detection; head for the estimate at ``speed``. After
  ``lost_s`` without a detection it yields to Find-Plume (the layer below sweeps; the filter keeps
  updating), and takes over again at the next detection.
* Declaration (cpt's; GSL's search ends on reaching the source): once at least ``min_detections``
  samples were detections and the convergence measure has been at most ``declare_spread`` for
  ``declare_samples`` samples in a row, the estimate is declared and the vehicle goes home.

Deterministic: the filter's own generator is seeded from ``seed``, so the runner and the node
generate and resample identically.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from cpt_behaviors.core.geometry import FlowFilter, heading_to
from cpt_behaviors.core.types import Command, Sensing
from cpt_ros.fields import spec

from . import kernels as kn
from .encounter import ModelSearchParams, model_constants, spread
from .reporting import DeclareAndReturn, HomeReports

__all__ = ["ParticleFilter", "ParticleFilterParams", "systematic_resample"]

NAME = "particle_filter"
#: GSL's spread of the generated particles at the vehicle itself, m (and cpt's floor for the others)
MIN_SPREAD = 0.1


@dataclass(frozen=True)
class ParticleFilterParams(ModelSearchParams):
    """Particle-filter source estimation (the area, the model, the flow filter, the speed and home:
    ``ModelSearchParams``).

    Attributes
    ----------
    n_particles : N. Default 2000 (GSL's default 500 is for rooms of a few metres).
    seed : the filter's generator seed (generation and resampling). Default 0.
    resample_ess : resample when the effective sample size falls below this fraction of N. GSL: 0.25.
    resampling : "regenerate" (GSL's) or "jitter" (systematic resampling plus jitter).
    spawn_std : m, std of a heavy particle's children (regenerate). GSL: 1.0.
    max_spawn : children of one heavy particle at most (regenerate). GSL: 5.
    keep_light : probability that a particle lighter than 1/N survives (regenerate). GSL: 1/3.
    jitter : m, std of the noise after systematic resampling (jitter).
    wind_dt : s, the wind history's averaging period (GSL ``deltaT``). 1.0.
    wind_history : averages kept (GSL ``numberOfWindObs``). 30.
    lost_s : s without a detection after which Find-Plume takes over.
    evidence_weight : w, the exponent of each sample's likelihood (1 = independent samples). Tuned
        (seed 7): 1.0 — tempered weights (0.5) rarely degenerate, so the cloud seldom resamples and
        converges too late (22–66 % success, mostly over time).
    convergence : "gsl" (rms distance from the mean) or "largest_axis" (std along the longest axis).
        Tuned: largest_axis (48 / 50 against GSL's 46 / 50 at the same settings).
    declare_spread : m, declare when the convergence measure is at most this (GSL ``Rconv``: 0.5). Tuned: 2.5.
    min_detections : detections needed before a declaration. Tuned: 20.
    declare_samples : consecutive samples the convergence must hold. Tuned: 1.
    """

    n_particles: int = spec(2000, lo=10, hi=1000000)
    seed: int = spec(0, lo=0, hi=4294967295)
    resample_ess: float = spec(0.25, lo=0.0, strict=True, hi=1.0)
    resampling: str = spec("regenerate", choices=("regenerate", "jitter"))
    spawn_std: float = spec(1.0, lo=0.0, hi=100.0, unit="m")
    max_spawn: int = spec(5, lo=1, hi=1000)
    keep_light: float = spec(1.0 / 3.0, lo=0.0, hi=1.0)
    jitter: float = spec(0.5, lo=0.0, hi=100.0, unit="m")
    wind_dt: float = spec(1.0, lo=0.0, strict=True, hi=1e4, unit="s")
    wind_history: int = spec(30, lo=1, hi=100000)
    lost_s: float = spec(60.0, lo=0.0, strict=True, hi=1e6, unit="s")
    evidence_weight: float = spec(1.0, lo=0.0, strict=True, hi=1.0)
    convergence: str = spec("largest_axis", choices=("gsl", "largest_axis"))
    declare_spread: float = spec(2.5, lo=0.0, strict=True, hi=1000.0, unit="m")
    min_detections: int = spec(20, lo=1, hi=1000000)
    declare_samples: int = spec(1, lo=1, hi=1000000)


def systematic_resample(weights: np.ndarray, u0: float) -> np.ndarray:
    """Indices drawn by systematic resampling with the offset u0 ∈ [0, 1) (one uniform per resampling)."""
    n = weights.size
    c = np.cumsum(weights)
    c[-1] = 1.0
    return np.minimum(np.searchsorted(c, (u0 + np.arange(n)) / n, side="right"), n - 1)


class WindHistory:
    """GSL's wind history: the measured flow averaged over ``dt`` s (mean speed along the mean
    direction), the newest ``size`` averages."""

    def __init__(self, dt: float, size: int) -> None:
        self.dt = dt
        self.items: deque[tuple[float, float]] = deque(maxlen=size)
        self._t0: float | None = None
        self._n = 0
        self._speed = self._cos = self._sin = 0.0

    def update(self, t: float, u: float, v: float) -> None:
        if not (math.isfinite(u) and math.isfinite(v)):
            return
        if self._t0 is None:
            self._t0 = t
        sp = math.hypot(u, v)
        self._n += 1
        self._speed += sp
        if sp > 0.0:
            self._cos += u / sp
            self._sin += v / sp
        if t - self._t0 >= self.dt - 1e-9:
            a = math.atan2(self._sin, self._cos)
            s = self._speed / self._n
            self.items.append((s * math.cos(a), s * math.sin(a)))
            self._t0, self._n, self._speed, self._cos, self._sin = t, 0, 0.0, 0.0, 0.0

    def path(self, x: float, y: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The points walked back up-flow from (x, y), one per average, and their spreads (m): GSL's
        ``generateParticles`` (the vehicle first, spread ``MIN_SPREAD``)."""
        w = np.array(self.items, dtype=np.float64).reshape(-1, 2)[::-1]  # newest first
        n = w.shape[0]
        px = np.concatenate([[x], x - np.cumsum(w[:, 0]) * self.dt])
        py = np.concatenate([[y], y - np.cumsum(w[:, 1]) * self.dt])
        if n:
            dev2 = np.cumsum((w - w.mean(axis=0)) ** 2, axis=0) / n  # the newest k averages, over the whole history
            sx = np.concatenate([[MIN_SPREAD], np.sqrt(dev2[:, 0]) * self.dt])
            sy = np.concatenate([[MIN_SPREAD], np.sqrt(dev2[:, 1]) * self.dt])
        else:
            sx = sy = np.array([MIN_SPREAD])
        return px, py, np.maximum(sx, MIN_SPREAD), np.maximum(sy, MIN_SPREAD)


class ParticleFilter(HomeReports):
    """Particle-filter layer: steers to the estimate after a detection; declares; goes home.

    Attributes
    ----------
    x, y, w : the particles (m) and their normalised weights (empty before the first detection).
    phase : "idle" (no detection yet or lost: Find-Plume's turn), "to_estimate", then the go-home
        behavior's phases.
    """

    OUTPUTS = ("declaration", "mission_complete")

    def __init__(self, params: ParticleFilterParams | None = None) -> None:
        self.params = p = params or ParticleFilterParams()
        self.rng = np.random.default_rng(p.seed)
        self.x = self.y = self.w = np.empty(0)
        self._h = np.empty(0)
        self.wind = WindHistory(p.wind_dt, p.wind_history)
        self._flow = FlowFilter(p.flow_tau)
        self._t_obs: float | None = None
        self._pos = (math.nan, math.nan)
        self.t_detect: float | None = None
        self.n_detections = 0
        self.n_resamples = 0
        self._held = 0
        self._estimate = (math.nan, math.nan, math.inf)
        self.home = DeclareAndReturn(NAME, NAME, p.home)
        self.phase = "idle"

    # -- the filter -----------------------------------------------------------------------------------
    def _inside(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        p = self.params
        return (x >= p.x_min) & (x <= p.x_max) & (y >= p.y_min) & (y <= p.y_max)

    def _draw(self, mx: np.ndarray, my: np.ndarray, sx, sy) -> tuple[np.ndarray, np.ndarray]:
        """Gaussians around (mx, my), redrawn while outside the area (GSL: until the point is free),
        clipped after 20 tries."""
        p = self.params
        x = mx + sx * self.rng.standard_normal(mx.shape[0])
        y = my + sy * self.rng.standard_normal(mx.shape[0])
        for _ in range(20):
            out = ~self._inside(x, y)
            if not out.any():
                break
            k = int(out.sum())
            x[out] = (mx[out] if np.ndim(mx) else mx) + (sx[out] if np.ndim(sx) else sx) * self.rng.standard_normal(k)
            y[out] = (my[out] if np.ndim(my) else my) + (sy[out] if np.ndim(sy) else sy) * self.rng.standard_normal(k)
        return np.clip(x, p.x_min, p.x_max), np.clip(y, p.y_min, p.y_max)

    def generate(self, n: int, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
        """``n`` particles along the wind history walked back from (x, y) (GSL's generation)."""
        px, py, sx, sy = self.wind.path(x, y)
        k = self.rng.integers(0, px.shape[0], n)
        return self._draw(px[k], py[k], sx[k], sy[k])

    def _set(self, x: np.ndarray, y: np.ndarray) -> None:
        self.x, self.y = np.ascontiguousarray(x), np.ascontiguousarray(y)
        self.w = np.full(x.shape[0], 1.0 / x.shape[0])
        if self._h.shape[0] != x.shape[0]:
            self._h = np.empty(x.shape[0])

    def start(self, x: float, y: float) -> None:
        """The filter's particles, generated along the wind history at the first detection."""
        self._set(*self.generate(self.params.n_particles, x, y))

    def observe(self, x: float, y: float, detected: bool) -> None:
        """Bayes' rule for one fluorometer sample at (x, y), then resample if degenerate."""
        p = self.params
        self._pos = (x, y)
        if detected:
            self.n_detections += 1
            if self.w.shape[0] == 0:
                self.start(x, y)
        if self.w.shape[0] == 0:
            return
        h = self._h
        kn.hit_probability(float(x), float(y), self.x, self.y,
                           model_constants(p.encounter, self._flow.u, self._flow.v, p.sample_period), h)
        if not detected:
            np.subtract(1.0, h, out=h)
        kn.reweight(self.w, h, p.evidence_weight)
        self.maybe_resample()

    def maybe_resample(self) -> None:
        """Resample when the effective sample size 1 / Σ w² is below ``resample_ess`` x N (GSL: N / 4)."""
        if 1.0 / float(np.dot(self.w, self.w)) < self.params.resample_ess * self.params.n_particles:
            self.resample()

    def resample(self) -> None:
        p = self.params
        if p.resampling == "jitter":
            idx = systematic_resample(self.w, float(self.rng.uniform()))
            self._set(*self._draw(self.x[idx], self.y[idx], p.jitter, p.jitter))
        else:
            self._set(*self._regenerate())
        self.n_resamples += 1

    def _regenerate(self) -> tuple[np.ndarray, np.ndarray]:
        """GSL's resampling: heavy particles spawn, light ones may survive, the wind history refills."""
        p = self.params
        n, N = self.w.shape[0], p.n_particles
        heavy = self.w > 1.0 / n
        spawn = np.where(heavy, np.minimum(p.max_spawn, np.floor(self.w * n)).astype(np.int64), 0)
        keep = ~heavy & (self.rng.random(n) < p.keep_light)
        count = spawn + keep  # particle i's share of the new set, in GSL's order: its children or itself
        idx = np.repeat(np.arange(n), count)[:2 * N]
        child = heavy[idx]
        x, y = self.x[idx].copy(), self.y[idx].copy()
        if child.any():
            x[child], y[child] = self._draw(x[child], y[child], p.spawn_std, p.spawn_std)
        if x.shape[0] < N:
            gx, gy = self.generate(N - x.shape[0], *self._pos)
            x, y = np.concatenate([x, gx]), np.concatenate([y, gy])
        return x, y

    def estimate(self) -> tuple[float, float, float]:
        """(x, y, measure): the weighted mean (m) and the convergence measure (m, ``convergence``)."""
        if self.w.shape[0] == 0:
            return math.nan, math.nan, math.inf
        mx, my, rms, major = spread(self.w, self.x, self.y)
        return mx, my, rms if self.params.convergence == "gsl" else major

    # -- the layer ------------------------------------------------------------------------------------
    def step(self, s: Sensing) -> Command:
        p = self.params
        self._flow.update(s.t, s.flow_u, s.flow_v)
        self.wind.update(s.t, s.flow_u, s.flow_v)
        if self.home.declared:
            cmd = self.home.step(s)
            self.phase = self.home.behavior.phase
            return cmd
        if self._t_obs is None or s.t - self._t_obs >= p.sample_period - 1e-9:
            self._t_obs = s.t
            hit = p.detection.detect(s.concentration)
            if hit:
                self.t_detect = s.t
            self.observe(s.x, s.y, hit)
            self._estimate = mx, my, measure = self.estimate()
            ok = self.n_detections >= p.min_detections and measure <= p.declare_spread
            self._held = self._held + 1 if ok else 0
            if self._held >= p.declare_samples:
                self.home.declare(s.t, mx, my, self.n_detections)
                cmd = self.home.step(s)
                self.phase = self.home.behavior.phase
                return cmd
        if self.t_detect is None or s.t - self.t_detect > p.lost_s:
            self.phase = "idle"
            return Command(NAME, False)
        mx, my, _ = self._estimate
        self.phase = "to_estimate"
        return Command(NAME, True, heading_to(s.x, s.y, mx, my), p.speed)
