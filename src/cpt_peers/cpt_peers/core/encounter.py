"""The detection model of infotaxis and the particle filter: Vergassola's mean encounter rate.

Vergassola, Villermaux & Shraiman, "'Infotaxis' as a strategy for searching without gradients",
Nature 445 (2007), Methods: a source at r₀ emits detectable patches at rate R that live τ s, diffuse
with diffusivity D and are advected by a mean flow of speed V; a searcher of size a at r meets them
at the mean rate (2-D)

    R(r | r₀) = R / ln(λ/a) · exp(V·d / (2D)) · K₀(ρ / λ),   λ = sqrt(D·τ / (1 + V²τ / (4D))),

with ρ = |r − r₀| (at least a) and d = (r − r₀)·f̂ the distance down-flow of the source (f̂ the
mean-flow direction). Encounters are Poisson, so one fluorometer sample of length Δt (the
sensor's sample period) detects with

    h(r | r₀) = p_f + (1 − p_f) · (1 − exp(−Δt · R(r | r₀))),

where p_f is a small false-alarm floor (cpt's addition: it keeps a single unexplained hit from
zeroing the posterior where the model says "impossible"). Evaluated in log space (``kernels``:
ln K₀ by Abramowitz & Stegun's approximations) so the far field neither overflows nor underflows.

Calibration (``scripts/peer_encounter_fit.py``, the paper scenario, 12 seeds × 360 samples at
1.2 Hz on a 37 × 33 grid of 2.5 m around the source): the binomial maximum-likelihood fit gives
D = 3.13 m²/s and τ → ∞ (the area, not the patches' life, bounds the plume; τ = 10⁶ s is used);
a is not identifiable on a 2.5 m grid (a = 0.1 / 0.5 / 1 m fit equally well, R = 1.74 / 0.94 /
0.59 /s), and a = 1 m is used: a searcher that sits where it gets hits then does not explain them
by a source under itself (h at the source 0.43, not 0.78). It reproduces the on-axis hit probability
0.41 / 0.31 / 0.24 / 0.19 / 0.14 at 2.5 / 5 / 10 / 20 / 40 m down-flow (model 0.42 / 0.32 / 0.25 /
0.19 / 0.14) but is too wide within ~10 m of the source, where the real plume is a 1–2 m ribbon,
and predicts a little odor up-flow of it (diffusion against the flow), which the filament plume
never shows; and it treats successive samples as independent, where the meander brings hits in
bursts. The flow direction and V are
the searcher's measured flow, low-passed over ``flow_tau``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cpt_behaviors.core.declare_source import DeclareSourceParams
from cpt_behaviors.core.types import DetectionParams
from cpt_ros.fields import FieldError, check, spec

from . import kernels as kn

__all__ = ["EncounterParams", "ModelSearchParams", "detection_probability", "model_constants"]


@dataclass(frozen=True)
class EncounterParams:
    """Vergassola's encounter model, calibrated to cpt's Farrell plume (see the module docstring).

    Attributes
    ----------
    rate : R, 1/s, the source's emission rate of detectable patches. Fit (with a = 1 m): 0.586.
    diffusivity : D, m²/s, the patches' effective diffusivity. Fit: 3.13.
    lifetime : τ, s, a patch's lifetime. Fit: unbounded; 1e6.
    searcher_size : a, m, the searcher's size. 1.0 (not identifiable by the fit; see above).
    p_false : false-alarm probability per sample (the floor of h). Default 0.001.
    """

    rate: float = spec(0.586, lo=0.0, strict=True, hi=1e6, unit="1/s")
    diffusivity: float = spec(3.13, lo=0.0, strict=True, hi=1e4, unit="m^2/s")
    lifetime: float = spec(1.0e6, lo=0.0, strict=True, hi=1e12, unit="s")
    searcher_size: float = spec(1.0, lo=0.0, strict=True, hi=100.0, unit="m")
    p_false: float = spec(0.001, lo=0.0, hi=0.5)

    def __post_init__(self):
        check(self)


def model_constants(p: EncounterParams, flow_u: float, flow_v: float, dt: float) -> tuple:
    """(flow_u, flow_v, ln(R / ln(λ/a)), 1 / (2D), λ, a, Δt, p_f): the kernels' arguments."""
    speed = math.hypot(flow_u, flow_v)
    D, a = p.diffusivity, p.searcher_size
    lam = max(math.sqrt(D * p.lifetime / (1.0 + speed * speed * p.lifetime / (4.0 * D))), 1.01 * a)  # ln(λ/a) > 0
    fu, fv = (float(flow_u), float(flow_v)) if speed > 0.0 else (0.0, 0.0)
    return fu, fv, math.log(p.rate / math.log(lam / a)), 1.0 / (2.0 * D), lam, a, float(dt), p.p_false


def detection_probability(p: EncounterParams, x: float, y: float, sx: np.ndarray, sy: np.ndarray, flow_u: float,
                          flow_v: float, dt: float) -> np.ndarray:
    """h(r | r₀) for a searcher at r = (x, y) and sources r₀ = (sx, sy) (1-D arrays), for one sample
    of ``dt`` s in the mean flow (flow_u, flow_v) m/s."""
    sx = np.ascontiguousarray(sx, dtype=np.float64)
    sy = np.ascontiguousarray(sy, dtype=np.float64)
    out = np.empty(sx.shape[0])
    kn.hit_probability(float(x), float(y), sx, sy, *model_constants(p, flow_u, flow_v, dt), out)
    return out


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
    encounter : the detection model (Vergassola's encounter rate, fitted to the paper's plume).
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
