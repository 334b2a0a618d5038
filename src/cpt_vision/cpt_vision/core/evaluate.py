"""Labelled synthetic evaluation of Source-Verification: fuzzy verdict vs a crisp HSV baseline.

Each frame is rendered with the cpt_sim camera model (range- and colour-dependent attenuation,
veiling light, lamp and vignetting, noise) over textured sand, with a synthetic dye plume of
filaments laid along a meandering line (so the evaluation does not need the plume simulator):

- ``source``: the source object in view (its centre in the inner 70 % of the image), most with the
  plume leaving it;
- ``plume_only``: the plume crosses the view, its source outside it (the hard negative of Fig. 7);
- ``empty``: sand with clutter only.

Clutter (rust, rock, kelp, orange sponge, dark stone) is scattered on most frames. Altitude, tilt,
turbidity, lamp power and ambient light vary per frame. Frames are generated from
``numpy.random.default_rng([seed, i])``, so any frame can be reproduced alone.

Scores: verdict accuracy, precision, recall (positive = "source verified"), and the mean per-frame
IoU of the output mask with the true source pixels on the frames that show the source.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace

import numpy as np

from cpt_vision.core.baseline import CrispParams, crisp_verify
from cpt_vision.core.verify import Verdict, VerifyParams, verify

__all__ = ["EvalSpec", "Sample", "generate", "score", "evaluate", "meander_filaments"]

CLUTTER_RGB = ((150, 80, 50), (110, 105, 100), (90, 100, 45), (200, 110, 60), (70, 70, 75))


@dataclass(frozen=True)
class EvalSpec:
    """What the evaluation set holds. Ranges are (low, high) of uniform draws; angles in rad, lengths in m."""

    n: int = 300
    seed: int = 0
    p_source: float = 0.5
    p_plume_only: float = 0.25
    p_plume_with_source: float = 0.75
    altitude: tuple[float, float] = (1.0, 2.5)
    tilt: tuple[float, float] = (0.0, 0.35)
    turbidity: tuple[float, float] = (0.0, 0.5)
    lamp: tuple[float, float] = (0.4, 1.5)
    ambient: tuple[float, float] = (0.4, 1.5)
    source_size: tuple[float, float] = (0.15, 0.3)
    clutter_max: int = 4
    p_clutter: float = 0.7
    n_filaments: int = 150
    min_visible_px: int = 150  # label "source in view" only if this many source pixels are visible
    source_rgb: tuple[int, int, int] = (255, 0, 170)
    dye_rgb: tuple[int, int, int] = (150, 230, 40)


@dataclass
class Sample:
    """One labelled frame: image (H×W×3 uint8), truth masks, label and the conditions it was drawn with."""

    image: np.ndarray
    source_mask: np.ndarray
    plume_mask: np.ndarray
    has_source: bool
    kind: str
    conditions: dict


def meander_filaments(origin, heading: float, length: float, n: int, rng: np.random.Generator,
                      r0_2: float = 0.004, growth: float = 0.004):
    """Filaments (x, y, r2) along a meandering centre line from ``origin`` (m, rad, m², m²/m).

    The line turns by a smoothed random walk; filaments spread laterally and grow (R² = R₀² + γ s)
    with distance s from the source, as puffs do with age.
    """
    steps = 200
    ds = length / steps
    turn = np.cumsum(rng.normal(0.0, 0.06, steps))
    turn = np.convolve(turn, np.ones(15) / 15, mode="same")
    ang = heading + turn
    cx = origin[0] + np.concatenate([[0.0], np.cumsum(ds * np.cos(ang))])[:-1]
    cy = origin[1] + np.concatenate([[0.0], np.cumsum(ds * np.sin(ang))])[:-1]
    s = length * rng.random(n)
    k = np.minimum((s / ds).astype(int), steps - 1)
    spread = 0.02 + 0.03 * s
    lat = rng.normal(0.0, 1.0, n) * spread
    x = cx[k] - np.sin(ang[k]) * lat + rng.normal(0, 0.02, n)
    y = cy[k] + np.cos(ang[k]) * lat + rng.normal(0, 0.02, n)
    r2 = r0_2 + growth * s
    return x, y, r2


def _frame(spec: EvalSpec, i: int) -> Sample:
    from cpt_sim.core.camera import CameraParams, SceneObject, WaterParams, ground_points, render

    rng = np.random.default_rng([spec.seed, i])
    u = rng.random()
    kind = "source" if u < spec.p_source else ("plume_only" if u < spec.p_source + spec.p_plume_only else "empty")
    cam = CameraParams(altitude=float(rng.uniform(*spec.altitude)), tilt=float(rng.uniform(*spec.tilt)))
    pose = (float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50)), float(rng.uniform(-math.pi, math.pi)))
    X, Y, _, hit = ground_points(cam, pose, 8)
    Hc, Wc = X.shape

    def ground_at(frac_lo: float, frac_hi: float):
        r = int(rng.uniform(frac_lo, frac_hi) * Hc)
        c = int(rng.uniform(frac_lo, frac_hi) * Wc)
        return float(X[r, c]), float(Y[r, c])

    centre = (float(X[Hc // 2, Wc // 2]), float(Y[Hc // 2, Wc // 2]))
    foot = float(np.max(np.hypot(X[hit] - centre[0], Y[hit] - centre[1])))
    source = None
    filaments = None
    if kind == "source":
        sx, sy = ground_at(0.15, 0.85)
        shape = "disc" if rng.random() < 0.6 else "square"
        fade = rng.uniform(0.85, 1.0)
        rgb = tuple(int(round(c * fade)) for c in spec.source_rgb)
        source = SceneObject(sx, sy, float(rng.uniform(*spec.source_size)), rgb, shape, float(rng.uniform(0, math.pi)))
        if rng.random() < spec.p_plume_with_source:
            filaments = meander_filaments((sx, sy), rng.uniform(-math.pi, math.pi), 10.0, spec.n_filaments, rng)
    elif kind == "plume_only":
        # source outside the footprint, its plume heading across the view
        a = rng.uniform(-math.pi, math.pi)
        dist = foot + rng.uniform(1.0, 4.0)
        ox, oy = centre[0] + dist * math.cos(a), centre[1] + dist * math.sin(a)
        heading = math.atan2(centre[1] - oy, centre[0] - ox) + rng.normal(0.0, 0.15)
        filaments = meander_filaments((ox, oy), heading, dist + foot + 4.0, spec.n_filaments, rng)
    clutter = []
    if rng.random() < spec.p_clutter:
        for _ in range(int(rng.integers(1, spec.clutter_max + 1))):
            cx, cy = ground_at(0.0, 1.0)
            if source is not None and math.hypot(cx - source.x, cy - source.y) < source.size + 0.5:
                continue
            rgb = CLUTTER_RGB[int(rng.integers(len(CLUTTER_RGB)))]
            clutter.append(SceneObject(cx, cy, float(rng.uniform(0.08, 0.35)), rgb, "disc"))
    turbidity = float(rng.uniform(*spec.turbidity))
    amb = float(rng.uniform(*spec.ambient))
    base = WaterParams()
    water = replace(base, lamp=float(rng.uniform(*spec.lamp)), ambient=tuple(a * amb for a in base.ambient))
    tint = tuple(float(t) for t in rng.uniform(0.92, 1.08, 3))
    out = render(cam, pose, source, filaments, 8.3e8, rng, water=water, turbidity=turbidity, dye_rgb=spec.dye_rgb,
                 clutter=tuple(clutter), seabed_seed=int(rng.integers(0, 4)), seabed_tint=tint)
    has_source = bool(np.count_nonzero(out.source_mask) >= spec.min_visible_px)
    cond = {"altitude": cam.altitude, "tilt": cam.tilt, "turbidity": turbidity, "lamp": water.lamp, "ambient": amb,
            "clutter": len(clutter), "plume": filaments is not None}
    return Sample(out.image, out.source_mask, out.plume_mask, has_source, kind, cond)


def generate(spec: EvalSpec) -> Iterator[Sample]:
    """The labelled frames of ``spec``, one at a time (deterministic in spec.seed)."""
    for i in range(spec.n):
        yield _frame(spec, i)


def score(verdicts: list[Verdict], samples: list[Sample]) -> dict:
    """accuracy, precision, recall of ``verified`` against ``has_source``; mean IoU on frames with the source."""
    tp = sum(v.verified and s.has_source for v, s in zip(verdicts, samples, strict=True))
    fp = sum(v.verified and not s.has_source for v, s in zip(verdicts, samples, strict=True))
    fn = sum((not v.verified) and s.has_source for v, s in zip(verdicts, samples, strict=True))
    n = len(samples)
    ious = []
    for v, s in zip(verdicts, samples, strict=True):
        if s.has_source:
            pred = v.mask > 0
            union = np.count_nonzero(pred | s.source_mask)
            ious.append(np.count_nonzero(pred & s.source_mask) / union if union else 1.0)
    return {
        "accuracy": (n - fp - fn) / n if n else math.nan,
        "precision": tp / (tp + fp) if tp + fp else 1.0,
        "recall": tp / (tp + fn) if tp + fn else 1.0,
        "iou": float(np.mean(ious)) if ious else math.nan,
    }


def evaluate(spec: EvalSpec | None = None, params: VerifyParams | None = None,
             crisp: CrispParams | None = None, progress: Callable[[int, int], None] | None = None) -> dict:
    """Score the fuzzy verifier and the crisp baselines on the set; flat dict of figures.

    Keys: accuracy, precision, recall, iou (fuzzy); baseline_* (crisp HSV on the same colour-corrected
    image); baseline_raw_* (crisp HSV on the raw image); n, n_source, seed, and per-kind accuracy.
    """
    spec = EvalSpec() if spec is None else spec
    params = VerifyParams() if params is None else params
    crisp = CrispParams() if crisp is None else crisp
    samples, fuzzy, base, raw = [], [], [], []
    crisp_raw = replace(crisp, correct="none")
    for i, s in enumerate(generate(spec)):
        samples.append(s)
        fuzzy.append(verify(s.image, params))
        base.append(crisp_verify(s.image, crisp, params))
        raw.append(crisp_verify(s.image, crisp_raw, params))
        # keep memory flat: only masks needed for IoU stay, images go
        s.image = None
        if progress:
            progress(i + 1, spec.n)
    out = {"n": len(samples), "n_source": sum(s.has_source for s in samples), "seed": spec.seed}
    out.update(score(fuzzy, samples))
    out.update({f"baseline_{k}": v for k, v in score(base, samples).items()})
    out.update({f"baseline_raw_{k}": v for k, v in score(raw, samples).items()})
    for kind in ("source", "plume_only", "empty"):
        idx = [i for i, s in enumerate(samples) if s.kind == kind]
        if idx:
            out[f"accuracy_{kind}"] = score([fuzzy[i] for i in idx], [samples[i] for i in idx])["accuracy"]
            out[f"baseline_accuracy_{kind}"] = score([base[i] for i in idx], [samples[i] for i in idx])["accuracy"]
    return out
