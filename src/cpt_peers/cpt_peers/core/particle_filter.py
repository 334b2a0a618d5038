"""Particle-filter source estimation: steer to the estimate, declare when the particles agree.

After Li, Meng, Wang & Zeng, "Odor source localization using a mobile robot in outdoor airflow
environments with a particle filter algorithm" (Autonomous Robots 30, 281–292, 2011) and the
particle_filter strategy of MAPIRlab GasSourceLocalization: the source position is estimated by a
particle filter over source hypotheses, updated with every detection and non-detection; the
vehicle heads for the estimate; the source is declared when the particles have converged. Written
for cpt from those descriptions; the likelihood is not Li et al.'s wind-history model but the
encounter-rate model that infotaxis uses (``cpt_peers.core.encounter``, fitted to the paper's
plume), so the two Bayesian peers differ in how they move and declare, not in what they believe.

* Particles: ``n_particles`` hypotheses, uniform over the area at the start; weights w_i.
* Update, once per fluorometer sample at the vehicle's position r: w_i ← w_i · h(r | r₀ᵢ) after a
  detection, w_i · (1 − h(r | r₀ᵢ)) after a miss; normalise.
* Resampling (systematic) when the effective sample size 1 / Σ w_i² falls below
  ``resample_ess`` · N, then each particle moves by N(0, ``jitter``²) per axis (regularised PF:
  without it the cloud collapses onto a few copies and cannot follow the evidence), kept in the area.
* Estimate: the weighted mean; spread: sqrt of the largest eigenvalue of the weighted covariance
  (the cloud's standard deviation along its longest axis, m).
* Steering: active from the first detection; head for the estimate at ``speed``. After
  ``lost_s`` without a detection it yields to Find-Plume (the layer below sweeps; the filter keeps
  updating), and takes over again at the next detection.
* Declaration: when the spread is ≤ ``declare_spread`` and at least ``min_detections`` samples
  were detections, the estimate is declared and the vehicle goes home (``core.reporting``).

Deterministic: the filter's own generator is seeded from ``seed``, so the runner and the node
resample identically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpt_behaviors.core.geometry import FlowFilter, heading_to
from cpt_behaviors.core.types import Command, Sensing
from cpt_ros.fields import spec

from .encounter import ModelSearchParams, detection_probability
from .reporting import DeclareAndReturn, HomeReports

__all__ = ["ParticleFilter", "ParticleFilterParams", "systematic_resample"]

NAME = "particle_filter"


@dataclass(frozen=True)
class ParticleFilterParams(ModelSearchParams):
    """Particle-filter source estimation (the area, the model, the flow filter, the speed and home:
    ``ModelSearchParams``).

    Attributes
    ----------
    n_particles : N. Default 2000: ~1.3 particles per m² near a 30 x 30 m posterior, 0.2 over the
        whole area at the start.
    seed : the filter's generator seed (resampling and jitter). Default 0.
    resample_ess : resample when the effective sample size falls below this fraction of N. Default 0.5.
    jitter : m, std of the regularisation noise after resampling. Default 0.5: a fifth of the
        plume's width scale, so the cloud can still shrink below the declaration spread.
    lost_s : s without a detection after which Find-Plume takes over. Default 60.0 (as
        Reacquire-Plume's cloverleaf).
    declare_spread : m, declare when the cloud's largest standard deviation is at most this. Default 1.5.
    min_detections : detections needed before a declaration. Default 5: one or two hits leave a
        line of hypotheses up-flow that resampling can shrink by chance.
    """

    n_particles: int = spec(2000, lo=10, hi=1000000)
    seed: int = spec(0, lo=0, hi=4294967295)
    resample_ess: float = spec(0.5, lo=0.0, strict=True, hi=1.0)
    jitter: float = spec(0.5, lo=0.0, hi=100.0, unit="m")
    lost_s: float = spec(60.0, lo=0.0, strict=True, hi=1e6, unit="s")
    declare_spread: float = spec(1.5, lo=0.0, strict=True, hi=1000.0, unit="m")
    min_detections: int = spec(5, lo=1, hi=1000000)


def systematic_resample(weights: np.ndarray, u0: float) -> np.ndarray:
    """Indices drawn by systematic resampling with the offset u0 ∈ [0, 1) (one uniform per resampling)."""
    n = weights.size
    c = np.cumsum(weights)
    c[-1] = 1.0
    return np.minimum(np.searchsorted(c, (u0 + np.arange(n)) / n, side="right"), n - 1)


class ParticleFilter(HomeReports):
    """Particle-filter layer: steers to the estimate after a detection; declares; goes home.

    Attributes
    ----------
    x, y, w : the particles (m) and their normalised weights.
    phase : "idle" (no detection yet or lost: Find-Plume's turn), "to_estimate", then the go-home
        behavior's phases.
    """

    OUTPUTS = ("declaration", "mission_complete")

    def __init__(self, params: ParticleFilterParams | None = None) -> None:
        self.params = p = params or ParticleFilterParams()
        self.rng = np.random.default_rng(p.seed)
        n = p.n_particles
        self.x = self.rng.uniform(p.x_min, p.x_max, n)
        self.y = self.rng.uniform(p.y_min, p.y_max, n)
        self.w = np.full(n, 1.0 / n)
        self._flow = FlowFilter(p.flow_tau)
        self._t_obs: float | None = None
        self.t_detect: float | None = None
        self.n_detections = 0
        self.n_resamples = 0
        self._estimate = self.estimate()
        self.home = DeclareAndReturn(NAME, NAME, p.home)
        self.phase = "idle"

    # -- the filter -----------------------------------------------------------------------------------
    def observe(self, x: float, y: float, detected: bool) -> None:
        """Bayes' rule for one fluorometer sample at (x, y), then resample if degenerate."""
        p = self.params
        h = detection_probability(p.encounter, x, y, self.x, self.y, self._flow.u, self._flow.v, p.sample_period)
        w = self.w * (h if detected else 1.0 - h)
        tot = w.sum()
        if tot > 0.0 and math.isfinite(tot):
            self.w = w / tot
        if detected:
            self.n_detections += 1
        if 1.0 / np.sum(self.w * self.w) < p.resample_ess * self.w.size:
            self.resample()

    def resample(self) -> None:
        p = self.params
        idx = systematic_resample(self.w, float(self.rng.uniform()))
        n = idx.size
        self.x = np.clip(self.x[idx] + p.jitter * self.rng.standard_normal(n), p.x_min, p.x_max)
        self.y = np.clip(self.y[idx] + p.jitter * self.rng.standard_normal(n), p.y_min, p.y_max)
        self.w = np.full(n, 1.0 / n)
        self.n_resamples += 1

    def estimate(self) -> tuple[float, float, float]:
        """(x, y, spread): the weighted mean (m) and the cloud's largest standard deviation (m)."""
        mx, my = float(np.sum(self.w * self.x)), float(np.sum(self.w * self.y))
        ddx, ddy = self.x - mx, self.y - my
        sxx, syy, sxy = float(np.sum(self.w * ddx * ddx)), float(np.sum(self.w * ddy * ddy)), float(
            np.sum(self.w * ddx * ddy))
        half = 0.5 * (sxx + syy)
        lam = half + math.sqrt(max(0.0, 0.25 * (sxx - syy) ** 2 + sxy * sxy))
        return mx, my, math.sqrt(max(0.0, lam))

    # -- the layer ------------------------------------------------------------------------------------
    def step(self, s: Sensing) -> Command:
        p = self.params
        self._flow.update(s.t, s.flow_u, s.flow_v)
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
            self._estimate = mx, my, spread = self.estimate()
            if self.n_detections >= p.min_detections and spread <= p.declare_spread:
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
