"""Fuzzy-reasoning colour segmentation (Li et al. Sec. V, Fig. 6; after Li, Wahl et al. 1999).

Per pixel and per channel the difference to the pattern colour is fuzzified into Small / Medium /
Large (Fig. 6a: trapezoids with breakpoints b0 < b1 ≤ b2 < b3 on |difference| in 8-bit units; they
sum to 1). Rules give the weights of Matched and Unmatched (Fig. 6b):

    R1  Matched   ← S₁ ∧ S₂ ∧ S₃
    R2  Matched   ← (M₁ ∧ S₂ ∧ S₃) ∨ (S₁ ∧ M₂ ∧ S₃) ∨ (S₁ ∧ S₂ ∧ M₃), capped at ``medium_weight``
    R3  Unmatched ← L₁ ∨ L₂ ∨ L₃
    R4  Unmatched ← (M₁ ∧ M₂) ∨ (M₁ ∧ M₃) ∨ (M₂ ∧ M₃)

(∧ = min, ∨ = max). Defuzzification gives the matched degree y ∈ [0, 1]: ``centroid`` of the union
of the output sets clipped at their weights (Mamdani), or ``weighted`` (height method: weighted mean
of the two sets' centroids).

Fast form: each membership term is a 256-entry table indexed directly by the channel value (the
difference to the pattern, and the hue wrap-around, are folded into the table), applied with
``cv2.LUT``; the rules are whole-image ``cv2.min``/``cv2.max`` on uint8 weights (memberships at 8-bit
resolution, μ ∈ {0, 1/255, …, 1}); defuzzification is a 256×256 table of y over (w_M, w_U), and the
mask y ≥ t is a per-w_M threshold on w_U (y falls as w_U rises), so the float degree image is only
formed where it is needed.

Colour spaces: ``rgb`` (the paper), ``hsv`` (OpenCV full-range hue, 0–255 for 0–360°, circular
difference) or ``lab``; optional underwater colour correction first (see ``colour``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import cv2
import numpy as np

from cpt_ros.fields import check, spec
from cpt_vision.core.colour import (
    CORRECTIONS,
    SPACES,
    apply_gain,
    background_sample,
    contrast_pattern,
    flat_gain,
    gain_image,
    lut_from_sample,
    pattern_in_space,
    preprocess,
    to_space,
)
from cpt_vision.core.image import check_rgb

__all__ = [
    "Terms",
    "FuzzyParams",
    "Segmentation",
    "DEFAULT_TERMS",
    "trapezoid_terms",
    "membership_luts",
    "defuzz_table",
    "centroid",
    "rule_weights",
    "segment",
    "Stages",
    "stages",
]


@dataclass(frozen=True)
class Terms:
    """Breakpoints of Small / Medium / Large on |difference| (8-bit units).

    Small = 1 for d ≤ b0, falls to 0 at b1; Medium rises b0→b1, = 1 to b2, falls to 0 at b3;
    Large rises b2→b3, = 1 beyond.
    """

    b0: float
    b1: float
    b2: float
    b3: float

    def __post_init__(self):
        if not (0 <= self.b0 < self.b1 <= self.b2 < self.b3):
            raise ValueError(f"need 0 ≤ b0 < b1 ≤ b2 < b3, got {self}")


# Per space, per channel. HSV (after ``restore``): hue tight, saturation and value one-sided for a
# saturated, bright pattern (|255 − S|, |255 − V|); value rejects dark clutter whose restored colour
# over-saturates. Chosen by a grid search on the tuning set (evaluate, seed 1000), not the scored set.
# RGB as in the paper (symmetric, untuned).
DEFAULT_TERMS = {
    "rgb": (Terms(40, 80, 90, 140), Terms(40, 80, 90, 140), Terms(40, 80, 90, 140)),
    "hsv": (Terms(10, 22, 26, 40), Terms(115, 165, 170, 200), Terms(40, 85, 90, 120)),
    "lab": (Terms(90, 140, 150, 210), Terms(16, 32, 38, 60), Terms(16, 32, 38, 60)),
}


@dataclass(frozen=True)
class FuzzyParams:
    """Parameters of the fuzzy segmentation of one pattern colour.

    ``correct``: ``none`` matches the raw image, ``restore`` undoes the water's colour first,
    ``contrast`` restores, then matches the colour *difference* from the seabed,
    128 + g·(c − c_bg) with g = contrast_gain (the veil cancels in a difference, so its hue stays
    put as range and turbidity grow and only its saturation fades).

    Attributes
    ----------
    pattern_rgb : colour to match, sRGB 8-bit as seen in air (correction on) or in the image.
    space : colour space of the matching: rgb (the paper) | hsv | lab.
    terms : per-channel Small/Medium/Large breakpoints (None: DEFAULT_TERMS[space]).
    medium_weight : cap of rule R2 (one channel Medium) on the Matched weight, in [0, 1].
    defuzz : defuzzification: centroid (Mamdani) | weighted (height method).
    out_sets : (o0, o1) of the output sets: Unmatched is 1 below o0 and 0 above o1, Matched mirrors it.
    threshold : matched degree y at or above which a pixel is in the mask.
    correct : underwater colour correction before matching: none | restore | contrast.
    contrast_gain : gain g of the contrast correction.
    background_rgb : seabed colour in air, sRGB 8-bit (what the correction maps the seabed to).
    dark_fraction : the seabed's low percentile as a fraction of its median (colour.correction_lut).
    flat_field : divide out smooth illumination (vignetting, lamp spot) before the correction.
    """

    pattern_rgb: tuple[int, int, int] = spec((255, 0, 170), lo=0, hi=255, integer=True)
    space: str = spec("hsv", choices=SPACES)
    terms: tuple[Terms, Terms, Terms] | None = None
    medium_weight: float = spec(0.3, lo=0.0, hi=1.0)
    defuzz: str = spec("centroid", choices=("centroid", "weighted"))
    out_sets: tuple[float, float] = spec((0.3, 0.7), lo=0.0, hi=1.0)
    threshold: float = spec(0.5, lo=0.0, hi=1.0)
    correct: str = spec("restore", choices=CORRECTIONS)
    contrast_gain: float = spec(1.5, lo=0.1, hi=10.0)
    background_rgb: tuple[int, int, int] = spec((190, 174, 132), lo=0, hi=255, integer=True)
    dark_fraction: float = spec(0.25, lo=0.0, hi=0.95)  # calibrated on the tuning seed of the evaluation (see evaluate)
    flat_field: bool = True

    def __post_init__(self):
        check(self)
        if not self.out_sets[0] < self.out_sets[1]:
            raise ValueError("out_sets must satisfy 0 ≤ o0 < o1 ≤ 1")

    @property
    def matched_rgb(self) -> tuple[int, int, int]:
        """The pattern as it appears in the image that is matched (after the correction mode)."""
        if self.correct == "contrast":
            return contrast_pattern(self.pattern_rgb, self.background_rgb, self.contrast_gain)
        return tuple(self.pattern_rgb)

    @property
    def channel_terms(self) -> tuple[Terms, Terms, Terms]:
        return self.terms if self.terms is not None else DEFAULT_TERMS[self.space]


def trapezoid_terms(d, t: Terms):
    """Memberships (Small, Medium, Large) of |difference| ``d`` (scalar or array, 8-bit units), float64."""
    d = np.asarray(d, dtype=np.float64)
    small = np.clip((t.b1 - d) / (t.b1 - t.b0), 0.0, 1.0)
    large = np.clip((d - t.b2) / (t.b3 - t.b2), 0.0, 1.0)
    return small, 1.0 - small - large, large


def _channel_distance(space: str, channel: int, pattern_value: int) -> np.ndarray:
    """|difference| to the pattern for every 8-bit channel value 0…255 (hue wraps around 256)."""
    x = np.arange(256, dtype=np.float64)
    d = np.abs(x - pattern_value)
    if space == "hsv" and channel == 0:
        d = np.minimum(d, 256.0 - d)
    return d


@functools.lru_cache(maxsize=32)
def membership_luts(params: FuzzyParams) -> np.ndarray:
    """Tables [channel, term (S, M, L), value] → round(255·μ), uint8, shape (3, 3, 256)."""
    pattern = pattern_in_space(params.matched_rgb, params.space)
    out = np.empty((3, 3, 256), np.uint8)
    for c, t in enumerate(params.channel_terms):
        mus = trapezoid_terms(_channel_distance(params.space, c, pattern[c]), t)
        for k, mu in enumerate(mus):
            out[c, k] = np.round(255.0 * mu).astype(np.uint8)
    out.setflags(write=False)
    return out


def centroid(w_m, w_u, out_sets=(0.3, 0.7)):
    """Exact centroid of max(min(w_U, Unmatched(y)), min(w_M, Matched(y))) on y ∈ [0, 1]; 0 where both are 0.

    Piecewise linear: integrated exactly between all its possible kinks (Simpson on each piece).
    """
    o0, o1 = out_sets
    w_m = np.asarray(w_m, dtype=np.float64)
    w_u = np.asarray(w_u, dtype=np.float64)
    w_m, w_u = np.broadcast_arrays(w_m, w_u)
    span = o1 - o0

    def mu(y):
        unmatched = np.clip((o1 - y) / span, 0.0, 1.0)
        matched = 1.0 - unmatched
        return np.maximum(np.minimum(w_u, unmatched), np.minimum(w_m, matched))

    cand = [np.zeros_like(w_m), np.ones_like(w_m), np.full_like(w_m, o0), np.full_like(w_m, o1),
            np.full_like(w_m, 0.5 * (o0 + o1)), o1 - w_u * span, o0 + w_m * span, o1 - w_m * span, o0 + w_u * span]
    k = np.sort(np.clip(np.stack(cand, axis=-1), 0.0, 1.0), axis=-1)
    ya, yb = k[..., :-1], k[..., 1:]
    ym = 0.5 * (ya + yb)
    h = yb - ya
    fa = mu_stack(mu, ya)
    fb = mu_stack(mu, yb)
    fm = mu_stack(mu, ym)
    area = (h * (fa + 4 * fm + fb) / 6.0).sum(axis=-1)
    moment = (h * (ya * fa + 4 * ym * fm + yb * fb) / 6.0).sum(axis=-1)
    return np.where(area > 0, moment / np.where(area > 0, area, 1.0), 0.0)


def mu_stack(mu, y):
    """Evaluate ``mu`` (which broadcasts over the weights) at each column of ``y`` (…, K)."""
    return np.stack([mu(y[..., i]) for i in range(y.shape[-1])], axis=-1)


@functools.lru_cache(maxsize=16)
def defuzz_table(defuzz: str, out_sets: tuple[float, float]) -> np.ndarray:
    """y[w_M, w_U] for 8-bit weights (256×256 float32)."""
    w = np.arange(256, dtype=np.float64) / 255.0
    wm, wu = np.meshgrid(w, w, indexing="ij")
    if defuzz == "centroid":
        y = centroid(wm, wu, out_sets)
    else:
        c_m = float(centroid(1.0, 0.0, out_sets))
        c_u = float(centroid(0.0, 1.0, out_sets))
        s = wm + wu
        y = np.where(s > 0, (wm * c_m + wu * c_u) / np.where(s > 0, s, 1.0), 0.0)
    y = y.astype(np.float32)
    y.setflags(write=False)
    return y


@functools.lru_cache(maxsize=32)
def _mask_luts(defuzz: str, out_sets: tuple[float, float], threshold: float):
    """Mask y ≥ threshold ∧ w_M > 0 ⟺ w_U ≤ g[w_M] ∧ ok[w_M]: tables g (uint8), ok (0/255 uint8), 1×256 each."""
    table = defuzz_table(defuzz, out_sets)
    good = table >= np.float32(threshold)
    good[0] = False  # no Matched weight, no match (the centroid of Unmatched alone is > 0)
    # y is non-increasing in w_U, so the good set of each row is a prefix 0…g
    count = good.sum(axis=1)
    if not np.array_equal(good, np.arange(256)[None, :] < count[:, None]):
        raise ValueError("defuzzified degree is not monotone in the Unmatched weight")
    g = np.clip(count - 1, 0, 255).astype(np.uint8).reshape(1, 256)
    ok = np.where(count > 0, 255, 0).astype(np.uint8).reshape(1, 256)
    return g, ok


@dataclass
class Segmentation:
    """Result of ``segment``: 8-bit rule weights and the mask (uint8 0/255), all H×W.

    ``degree()`` gives the matched degree y ∈ [0, 1] (float32), optionally only at some pixels.
    """

    w_matched: np.ndarray
    w_unmatched: np.ndarray
    mask: np.ndarray
    params: FuzzyParams = field(repr=False)

    def degree(self, where: np.ndarray | None = None) -> np.ndarray:
        """Matched degree: the whole H×W image, or the 1-D values at the pixels where ``where`` is true."""
        table = defuzz_table(self.params.defuzz, tuple(self.params.out_sets))
        if where is None:
            return table[self.w_matched, self.w_unmatched]
        return table[self.w_matched[where], self.w_unmatched[where]]

    def degree_in(self, region: tuple[slice, slice], where: np.ndarray) -> np.ndarray:
        """y at the pixels ``where`` (bool, the region's shape) of the sub-image ``region``."""
        table = defuzz_table(self.params.defuzz, tuple(self.params.out_sets))
        return table[self.w_matched[region][where], self.w_unmatched[region][where]]

    def mask_at(self, threshold: float) -> np.ndarray:
        """Mask (uint8 0/255) of y ≥ ``threshold`` from the same weights, without forming y."""
        return _threshold_mask(self.w_matched, self.w_unmatched, self.params, threshold)


def _threshold_mask(w_m: np.ndarray, w_u: np.ndarray, params: FuzzyParams, threshold: float) -> np.ndarray:
    g, ok = _mask_luts(params.defuzz, tuple(params.out_sets), float(threshold))
    return cv2.bitwise_and(cv2.compare(w_u, cv2.LUT(w_m, g), cv2.CMP_LE), cv2.LUT(w_m, ok))


def rule_weights(channels, luts: np.ndarray, medium_weight: float):
    """Rules R1–R4 on three uint8 channel images → (w_Matched, w_Unmatched), uint8 (255 = 1).

    luts: ``membership_luts`` (3 channels × S, M, L × 256). One single-channel cv2.LUT per term and
    channel: OpenCV's 3-channel LUT with distinct per-channel tables is about 3× slower here.
    """
    s, m, lg = [], [], []
    for c in range(3):
        s.append(cv2.LUT(channels[c], luts[c, 0]))
        m.append(cv2.LUT(channels[c], luts[c, 1]))
        lg.append(cv2.LUT(channels[c], luts[c, 2]))
    s12, s13, s23 = cv2.min(s[0], s[1]), cv2.min(s[0], s[2]), cv2.min(s[1], s[2])
    r1 = cv2.min(s12, s[2])
    r2 = cv2.max(cv2.max(cv2.min(m[0], s23), cv2.min(m[1], s13)), cv2.min(m[2], s12))
    r2 = cv2.min(r2, int(round(255 * medium_weight)))
    w_m = cv2.max(r1, r2)
    r3 = cv2.max(cv2.max(lg[0], lg[1]), lg[2])
    r4 = cv2.max(cv2.max(cv2.min(m[0], m[1]), cv2.min(m[0], m[2])), cv2.min(m[1], m[2]))
    w_u = cv2.max(r3, r4)
    return w_m, w_u


def prepare(image: np.ndarray, params: FuzzyParams) -> np.ndarray:
    """Checked, optionally colour-corrected, converted image (H×W×3 uint8 in ``params.space``)."""
    check_rgb(image)
    img = preprocess(image, params.correct, params.background_rgb, params.dark_fraction, params.contrast_gain,
                     params.flat_field)
    return to_space(img, params.space)


def segment(image: np.ndarray, params: FuzzyParams = FuzzyParams(), prepared: np.ndarray | None = None) -> Segmentation:
    """Fuzzy segmentation of ``params.pattern_rgb`` in an RGB uint8 image (raises ImageError on bad input).

    prepared: the output of ``prepare`` for the same image and the same space/correction settings,
    to share the conversion between patterns (e.g. source and plume).
    """
    conv = prepare(image, params) if prepared is None else prepared
    w_m, w_u = rule_weights(cv2.split(conv), membership_luts(params), params.medium_weight)
    mask = _threshold_mask(w_m, w_u, params, params.threshold)
    return Segmentation(w_matched=w_m, w_unmatched=w_u, mask=mask, params=params)


@dataclass
class Stages:
    """The colour correction of one frame, ready to apply to any part of it or to a half-size copy.

    The flat-field gain grid and the correction table are estimated once from the whole frame
    (exactly as ``prepare`` does); ``region`` then gives ``prepare``'s output on a sub-image only, so
    the full-resolution work can be confined to boxes found on the half-size image (``half``).
    """

    image: np.ndarray
    space: str
    gain: np.ndarray | None  # flat-field gain grid (uint8, 1/64 steps) or None
    gain_full: np.ndarray | None  # the gain at every pixel, one channel
    lut: np.ndarray | None  # 1×256×3 correction table or None

    def restored(self, region: tuple[slice, slice] | None = None) -> np.ndarray:
        """The colour-corrected RGB sub-image (uint8, before the colour-space conversion)."""
        img = self.image if region is None else np.ascontiguousarray(self.image[region])
        if self.gain_full is not None:
            g = self.gain_full if region is None else np.ascontiguousarray(self.gain_full[region])
            img = apply_gain(img, g)
        return img if self.lut is None else cv2.LUT(img, self.lut)

    def region(self, region: tuple[slice, slice] | None = None) -> np.ndarray:
        """``prepare`` of the whole frame restricted to ``region`` (None: all of it)."""
        return to_space(self.restored(region), self.space)

    def half(self) -> np.ndarray:
        """The frame at half size (2×2 area average), corrected with the same gain and table, in ``space``."""
        h, w = self.image.shape[:2]
        size = (max(w // 2, 1), max(h // 2, 1))
        img = cv2.resize(self.image, size, interpolation=cv2.INTER_AREA)
        if self.gain is not None:
            img = apply_gain(img, gain_image(self.gain, size))
        if self.lut is not None:
            img = cv2.LUT(img, self.lut)
        return to_space(img, self.space)


def stages(image: np.ndarray, params: FuzzyParams, stride: int = 6) -> Stages:
    """Estimate the correction of ``image`` (checked) for ``params``; see ``Stages``.

    The seabed statistics are those of ``colour.correction_lut`` on the flattened frame (every
    ``stride``-th pixel, dye-coloured ones left out), computed on the sample only.
    """
    check_rgb(image)
    if params.correct == "none":
        return Stages(image, params.space, None, None, None)
    h, w = image.shape[:2]
    gain = gain_full = None
    sub = np.ascontiguousarray(image[::stride, ::stride])
    if params.flat_field:
        gain = flat_gain(image)
        gain_full = gain_image(gain, (w, h))
        sub = apply_gain(sub, np.ascontiguousarray(gain_full[::stride, ::stride]))
    contrast = params.contrast_gain if params.correct == "contrast" else None
    lut = lut_from_sample(background_sample(sub, 1), params.background_rgb, params.dark_fraction, contrast=contrast)
    return Stages(image, params.space, gain, gain_full, lut)
