"""The detection model of infotaxis and the particle filter, and what else the two Bayesian peers share.

A model gives h(r | r₀), the probability that one fluorometer sample at r detects when the source
is at r₀, in the frame of the measured mean flow f̂ (``flow_tau``). Two models (``model``):

* ``calibrated`` (default): the simulator's own per-sample hit map, measured by
  ``scripts/peer_encounter_fit.py`` at fixed points in the plumes of the tuning seeds' missions
  (batch seed 7): at a distance a down-flow of the source, a Gaussian across the flow of peak
  ``hit_peak(a)`` and standard deviation ``hit_width(a)`` (linear between the knots ``hit_along``,
  constant beyond); up-flow of the source a Gaussian edge of width ``hit_upflow``. It reproduces
  what the vehicle meets: a ribbon 0.2–1 m wide within 2 m of the source that detects in ~0.7 of
  the samples on its axis, nothing 2.5 m across or up-flow of it, and 0.13 on the axis 40 m down-flow.
* ``vergassola``: Vergassola, Villermaux & Shraiman, "'Infotaxis' as a strategy for searching
  without gradients", Nature 445 (2007), Methods: patches emitted at rate R, living τ s, diffusing
  with D in a mean flow V, met by a searcher of size a at the mean rate (2-D)
  R(r | r₀) = R / ln(λ/a) · exp(V·d / (2D)) · K₀(ρ / λ), λ = sqrt(D·τ / (1 + V²τ / (4D))),
  ρ = |r − r₀| (at least a), d = (r − r₀)·f̂; a sample of Δt s detects with 1 − exp(−Δt·R). Its
  maximum-likelihood fit to the same map (R = 0.561 /s, D = 3.63 m²/s, a = 1 m, τ → ∞) matches
  the far field but is a diffusive cone: 0.41 at the source and 0.22 2.5 m across it, where the
  plume detects in 0.70 and 0.00 of the samples.

Both add a false-alarm floor p_f (h = p_f + (1 − p_f)·q): one unexplained hit must not zero the
posterior. Consecutive 1.2 Hz samples are not independent (at a fixed point in the plume
P(hit | previous hit) ≈ 0.7 against a marginal of 0.13–0.4, an integrated autocorrelation of 5–8
samples), so each peer tempers each sample's evidence: its posterior is multiplied by h^w (or
(1 − h)^w), ``evidence_weight`` w ≤ 1 of the peer's params, as cpt's plume map does
(``behaviors.plume_map.evidence_weight``).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from cpt_behaviors.core.declare_source import DeclareSourceParams
from cpt_behaviors.core.types import DetectionParams
from cpt_ros.fields import FieldError, check, spec

from . import kernels as kn

__all__ = ["EncounterParams", "ModelSearchParams", "detection_probability", "model_constants", "spread"]

MODELS = ("calibrated", "vergassola")


@dataclass(frozen=True)
class EncounterParams:
    """The detection model (see the module docstring) and how much one sample's evidence counts.

    Attributes
    ----------
    model : "calibrated" (the simulator's measured hit map) or "vergassola" (the parametric
        encounter rate). Default "calibrated".
    hit_along : m, the knots a (down-flow of the source) of the calibrated profiles, increasing from 0.
    hit_peak : P(hit) on the plume's axis at each knot (calibrated, seeds 7).
    hit_width : m, the cross-flow standard deviation of P(hit) at each knot (calibrated, seeds 7).
    hit_upflow : m, width of the calibrated model's Gaussian edge up-flow of the source.
    source_spread : m, the source's position spread within one hypothesis, convolved into the
        calibrated model (a grid's cell adds its own, cell / √12). Default 0: a point.
    rate : R, 1/s, Vergassola's emission rate of detectable patches. Fit (with a = 1 m): 0.561.
    diffusivity : D, m²/s, Vergassola's effective diffusivity. Fit: 3.627.
    lifetime : τ, s, a patch's lifetime. Fit: unbounded; 1e6.
    searcher_size : a, m, the searcher's size. 1.0 (not identifiable by the fit).
    p_false : false-alarm probability per sample (the floor of h). Default 0.001.
    """

    model: str = spec("calibrated", choices=MODELS)
    hit_along: tuple = spec((0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 7.5, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0, 75.0),
                            lo=0.0, hi=1e4, min_length=2, max_length=64, unit="m")
    hit_peak: tuple = spec((0.7793, 0.6899, 0.5214, 0.4372, 0.3802, 0.3145, 0.2603, 0.229, 0.2082, 0.1804, 0.1626,
                            0.1429, 0.1321, 0.1193, 0.1142), lo=0.0, hi=1.0, min_length=2, max_length=64)
    hit_width: tuple = spec((0.1607, 0.3298, 0.5207, 0.7073, 0.9101, 1.3539, 2.1629, 2.9738, 3.7749, 5.4143, 7.1394,
                             10.2241, 12.9082, 18.064, 21.4003), lo=0.0, strict=True, hi=1e4, min_length=2,
                            max_length=64, unit="m")
    hit_upflow: float = spec(0.071, lo=0.0, strict=True, hi=1e3, unit="m")
    source_spread: float = spec(0.0, lo=0.0, hi=1e3, unit="m")
    rate: float = spec(0.561, lo=0.0, strict=True, hi=1e6, unit="1/s")
    diffusivity: float = spec(3.627, lo=0.0, strict=True, hi=1e4, unit="m^2/s")
    lifetime: float = spec(1.0e6, lo=0.0, strict=True, hi=1e12, unit="s")
    searcher_size: float = spec(1.0, lo=0.0, strict=True, hi=100.0, unit="m")
    p_false: float = spec(0.001, lo=0.0, hi=0.5)

    def __post_init__(self):
        check(self)
        k = len(self.hit_along)
        for name in ("hit_peak", "hit_width"):
            if len(getattr(self, name)) != k:
                raise FieldError(name, f"{len(getattr(self, name))} values for {k} knots (hit_along); allowed {k}",
                                 type(self))
        if self.hit_along[0] != 0.0 or any(b <= a for a, b in itertools.pairwise(self.hit_along)):
            raise FieldError("hit_along", f"{self.hit_along!r} must start at 0 and increase", type(self))


def model_constants(p: EncounterParams, flow_u: float, flow_v: float, dt: float, spread: float = 0.0) -> np.ndarray:
    """The kernels' model array (``kernels`` module docstring) for the mean flow (flow_u, flow_v) m/s,
    samples of ``dt`` s and hypotheses spread ``spread`` m (beside ``source_spread``)."""
    speed = math.hypot(flow_u, flow_v)
    moving = speed > 0.0  # False for NaN too: no flow measured yet
    if p.model == "calibrated":
        s2 = p.source_spread ** 2 + spread ** 2
        ux, uy = (flow_u / speed, flow_v / speed) if moving else (0.0, 0.0)
        return np.array([kn.CALIBRATED, ux, uy, p.p_false, p.hit_upflow ** 2 + s2, s2, len(p.hit_along),
                         *p.hit_along, *p.hit_peak, *p.hit_width], dtype=np.float64)
    D, a = p.diffusivity, p.searcher_size
    v2 = speed * speed if moving else 0.0
    lam = max(math.sqrt(D * p.lifetime / (1.0 + v2 * p.lifetime / (4.0 * D))), 1.01 * a)  # ln(λ/a) > 0
    fu, fv = (float(flow_u), float(flow_v)) if moving else (0.0, 0.0)
    return np.array([kn.VERGASSOLA, fu, fv, p.p_false, math.log(p.rate / math.log(lam / a)), 1.0 / (2.0 * D), lam,
                     a, float(dt)], dtype=np.float64)


def detection_probability(p: EncounterParams, x: float, y: float, sx: np.ndarray, sy: np.ndarray, flow_u: float,
                          flow_v: float, dt: float, spread: float = 0.0) -> np.ndarray:
    """h(r | r₀) for a searcher at r = (x, y) and sources r₀ = (sx, sy) (1-D arrays), for one sample
    of ``dt`` s in the mean flow (flow_u, flow_v) m/s."""
    sx = np.ascontiguousarray(sx, dtype=np.float64)
    sy = np.ascontiguousarray(sy, dtype=np.float64)
    out = np.empty(sx.shape[0])
    kn.hit_probability(float(x), float(y), sx, sy, model_constants(p, flow_u, flow_v, dt, spread), out)
    return out


def spread(w: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float]:
    """(mean x, mean y, rms radius, largest axis) of the weighted points (w normalised), m.

    The rms radius sqrt(Σ w·|r − r̄|²) is the convergence measure of GSL's particle filter and of
    GrGSL (its square, the posterior variance); the largest axis is the standard deviation along
    the cloud's longest axis (sqrt of the weighted covariance's largest eigenvalue).
    """
    mx, my, sxx, syy, sxy = kn.weighted_moments(w, x, y)
    half = 0.5 * (sxx + syy)
    major = half + math.sqrt(max(0.0, 0.25 * (sxx - syy) ** 2 + sxy * sxy))
    return mx, my, math.sqrt(max(0.0, sxx + syy)), math.sqrt(max(0.0, major))


def check_model_params(p) -> None:
    """``__post_init__`` of a model-based strategy's params (infotaxis, the particle filter): its
    nested params are of their classes, every field is in its bounds, the area is not empty."""
    for name, cls in (("detection", DetectionParams), ("encounter", EncounterParams), ("home", DeclareSourceParams)):
        if not isinstance(getattr(p, name), cls):
            raise FieldError(name, f"{type(getattr(p, name)).__name__} is not a {cls.__name__}", type(p))
    check(p)
    for lo, hi in (("x_min", "x_max"), ("y_min", "y_max")):
        if not getattr(p, lo) < getattr(p, hi):
            raise FieldError(hi, f"{getattr(p, hi)!r} is not above {lo} ({getattr(p, lo)!r}); allowed {hi} > {lo}",
                             type(p))


@dataclass(frozen=True)
class ModelSearchParams:
    """What every strategy on this detection model has (infotaxis, the particle filter).

    Attributes
    ----------
    detection : the binary detector's threshold (λ is not used: no contact episodes).
    encounter : the detection model and the evidence weight.
    x_min, x_max, y_min, y_max : operating area, m: the prior's support and where the vehicle may go.
    sample_period : s between two fluorometer samples (1 / sensors.fluorometer.rate; from the scenario).
    flow_tau : s, low-pass of the measured flow for the model's mean flow. Default 30.0: the mean
        over about one large-meander period (~31 s), which is what the model describes.
    speed : m/s. Default 2.0 (the paper's tracing speed).
    home : the go-home behavior after the declaration (the Declare-Source layer's keys).
    """

    detection: DetectionParams = field(default_factory=DetectionParams)
    encounter: EncounterParams = field(default_factory=EncounterParams)
    x_min: float = spec(0.0, lo=-1e5, hi=1e5, unit="m")
    x_max: float = spec(100.0, lo=-1e5, hi=1e5, unit="m")
    y_min: float = spec(-50.0, lo=-1e5, hi=1e5, unit="m")
    y_max: float = spec(50.0, lo=-1e5, hi=1e5, unit="m")
    sample_period: float = spec(1.0 / 1.2, lo=0.0, strict=True, hi=1e4, unit="s")
    flow_tau: float = spec(30.0, lo=0.0, hi=1e4, unit="s")
    speed: float = spec(2.0, lo=0.0, strict=True, hi=20.0, unit="m/s")
    home: DeclareSourceParams = field(default_factory=DeclareSourceParams)

    def __post_init__(self):
        check_model_params(self)
