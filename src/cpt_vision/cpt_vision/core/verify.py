"""Source-Verification verdict on one image (Li et al. Sec. V, Fig. 7).

Segment the source colour fuzzily, clean the mask (morphological open then close), grow it by
hysteresis on the matched degree (pixels with y ≥ ``low_threshold`` joined to a component that holds
a pixel with y ≥ the segmentation threshold: the graded degree recovers the faint rim of the source
a crisp threshold cuts off), label connected components, and judge the largest one:

    verified ⟺ area ≥ min_area_px  ∧  mean matched degree of the blob ≥ min_degree
               ∧  mean degree ≥ min_degree_large if the blob is Large (a fuzzy ramp on its area)
               [∧ a plume blob touches the source blob, if ``require_plume``]

``require_plume`` uses Fig. 7b's cue: the plume colour is segmented too, and since the advected plume
ends at its source, a dye component must come within ``plume_gap_px`` of the source blob.
confidence = mean degree × min(1, area / (2·min_area_px)) ∈ [0, 1] (0 without a blob).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

from cpt_ros.fields import check, spec
from cpt_vision.core.colour import mix_rgb
from cpt_vision.core.fuzzy import (
    FuzzyParams,
    Terms,
    _threshold_mask,
    defuzz_table,
    membership_luts,
    rule_weights,
    segment,
    stages,
)
from cpt_vision.core.image import check_rgb

__all__ = ["VerifyParams", "Verdict", "verify", "blob_verdict", "clean_mask", "DEFAULT_PLUME"]

DEFAULT_PLUME = FuzzyParams(pattern_rgb=(150, 230, 40))


@dataclass(frozen=True)
class VerifyParams:
    """Parameters of the verdict. Areas in pixels, kernel sizes in pixels (odd; 0 = skip).

    Attributes
    ----------
    source : fuzzy segmentation of the source pattern colour.
    plume : fuzzy segmentation of the dye (plume) colour (Fig. 7b).
    require_plume : verified also needs a plume blob touching the source blob.
    low_threshold : hysteresis floor on the matched degree y; >= source.threshold disables growing.
    open_px, close_px : morphological open / close kernel sizes, px (0 or 1 = skip).
    min_area_px : smallest blob area that counts as the source, px.
    min_degree : smallest mean matched degree of the blob for a verdict of true.
    min_degree_large : smallest mean matched degree of a large blob (see required_degree).
    large_from_px, large_to_px : blob area over which the needed degree ramps up to min_degree_large, px.
    speckle_px : components smaller than this are dropped from the output mask, px.
    plume_gap_px : largest gap between the plume and the source blob, px (require_plume).
    min_plume_area_px : smallest plume component that counts, px (require_plume).
    veil_alpha : dye opacity of the veiled-source colour the mask grows into (0 = no growing).
    veil_terms : breakpoints of the veiled-source colour match (per channel).
    veil_threshold : matched degree a veiled pixel needs to join the mask.
    veil_margin : veiled pixels are searched in the blob's box widened by this × its size per side.
    largest_only : the output mask is the judged blob only (and what grows from it), not every component.
    two_stage : find candidate boxes on the half-size frame, segment at full resolution only in them.
    detect_threshold : matched degree y a half-size pixel needs to be a candidate (two_stage).
    detect_min_px : smallest candidate component on the half-size frame, half-size px (two_stage).
    detect_margin_px : candidate boxes are widened by this on each side, full-size px (two_stage).
    """

    source: FuzzyParams = FuzzyParams()
    plume: FuzzyParams = DEFAULT_PLUME
    require_plume: bool = False
    low_threshold: float = spec(0.4, lo=0.0, hi=1.0)  # hysteresis floor on y; ≥ source.threshold disables growing
    open_px: int = spec(3, lo=0, hi=31, unit="px")
    close_px: int = spec(5, lo=0, hi=31, unit="px")
    min_area_px: int = spec(150, lo=1, hi=10_000_000, unit="px")
    min_degree: float = spec(0.5, lo=0.0, hi=1.0)
    min_degree_large: float = spec(0.6, lo=0.0, hi=1.0)
    large_from_px: int = spec(2000, lo=0, hi=10_000_000, unit="px")
    large_to_px: int = spec(8000, lo=0, hi=10_000_000, unit="px")
    speckle_px: int = spec(30, lo=0, hi=10_000_000, unit="px")  # components smaller than this are dropped from the output mask
    plume_gap_px: int = spec(15, lo=0, hi=1000, unit="px")
    min_plume_area_px: int = spec(300, lo=0, hi=10_000_000, unit="px")
    veil_alpha: float = spec(0.25, lo=0.0, hi=0.95)
    veil_terms: tuple[Terms, Terms, Terms] = (Terms(10, 22, 26, 36), Terms(40, 80, 90, 130), Terms(40, 85, 90, 120))
    veil_threshold: float = spec(0.5, lo=0.0, hi=1.0)
    veil_margin: float = spec(0.5, lo=0.0, hi=10.0)
    largest_only: bool = True
    two_stage: bool = True
    detect_threshold: float = spec(0.3, lo=0.0, hi=1.0)
    detect_min_px: int = spec(4, lo=0, hi=1_000_000, unit="px")
    detect_margin_px: int = spec(8, lo=0, hi=1000, unit="px")

    def __post_init__(self):
        check(self)


@dataclass
class Verdict:
    """Verdict on one frame.

    confidence ∈ [0, 1]; matched_fraction: share of pixels with y ≥ threshold before cleaning;
    blob_area_px, blob_centroid (u, v; pixels, NaN without a blob) of the largest component;
    mask: H×W uint8 0/255 of the kept source components; plume_mask likewise (None if not segmented);
    plume_touches: a plume component reaches the source blob (None if not checked).
    """

    verified: bool
    confidence: float
    matched_fraction: float
    blob_area_px: int
    blob_centroid: tuple[float, float]
    mean_degree: float
    mask: np.ndarray = field(repr=False)
    plume_mask: np.ndarray | None = field(default=None, repr=False)
    plume_touches: bool | None = None

    def as_dict(self) -> dict:
        """JSON-ready fields (no masks)."""
        u, v = self.blob_centroid
        return {
            "verified": bool(self.verified),
            "confidence": round(float(self.confidence), 4),
            "matched_fraction": round(float(self.matched_fraction), 6),
            "blob_area_px": int(self.blob_area_px),
            "blob_u": None if math.isnan(u) else round(u, 2),
            "blob_v": None if math.isnan(v) else round(v, 2),
            "mean_degree": round(float(self.mean_degree), 4),
            "plume_touches": self.plume_touches,
        }


def _kernel(size: int):
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))


def clean_mask(mask: np.ndarray, open_px: int, close_px: int) -> np.ndarray:
    """Morphological open (removes speckle) then close (fills pin holes) of a uint8 0/255 mask."""
    if open_px > 1:
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, _kernel(open_px))
    if close_px > 1:
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, _kernel(close_px))
    return mask


def blob_verdict(strong: np.ndarray, weak: np.ndarray | None, degree_at: Callable[..., np.ndarray],
                 params: VerifyParams, largest_only: bool = False) -> Verdict:
    """Verdict from a strong mask (uint8 0/255), an optional weaker mask for hysteresis, and y at chosen pixels.

    ``degree_at(region, where)`` returns y at the pixels ``where`` (bool) of the ``region`` (slices).
    Shared by the fuzzy verifier and the crisp baseline (whose degree is 1 on its mask).
    largest_only: the output mask holds the judged (largest) component only, not every kept one.
    """
    n_px = strong.shape[0] * strong.shape[1]
    matched_fraction = cv2.countNonZero(strong) / n_px
    grow = weak if weak is not None else strong
    grow = clean_mask(grow, params.open_px, params.close_px)
    empty = Verdict(False, 0.0, matched_fraction, 0, (math.nan, math.nan), 0.0, np.zeros(strong.shape, np.uint8))
    # label only inside the bounding box of what is left after cleaning (usually a small part of the frame)
    bx, by, bw, bh = cv2.boundingRect(grow)
    if bw == 0 or bh == 0:
        return empty
    roi = (slice(by, by + bh), slice(bx, bx + bw))
    n, labels, stats, cents = cv2.connectedComponentsWithStats(grow[roi], connectivity=8)
    areas = stats[:, cv2.CC_STAT_AREA].copy()
    areas[0] = 0
    if weak is not None and n > 1:
        pts = cv2.findNonZero(strong[roi])  # only the strong pixels, as (x, y)
        seeded = np.zeros(n, bool)
        if pts is not None:
            pts = pts.reshape(-1, 2)
            seeded[np.unique(labels[pts[:, 1], pts[:, 0]])] = True
        areas[~seeded] = 0
    keep = areas >= params.speckle_px
    keep[0] = False
    if not keep.any():
        return empty
    k = int(np.argmax(areas))
    kept = np.array([k]) if largest_only else np.flatnonzero(keep)
    if kept.size <= 8:  # usual case: a compare per kept component beats a gather
        local = cv2.compare(labels, int(kept[0]), cv2.CMP_EQ)
        for j in kept[1:]:
            local = cv2.bitwise_or(local, cv2.compare(labels, int(j), cv2.CMP_EQ))
    else:
        local = np.where(keep, 255, 0).astype(np.uint8)[labels]
    out = empty.mask
    out[roi] = local
    x0, y0, w, h = (int(stats[k, i]) for i in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
    blob_local = labels[y0:y0 + h, x0:x0 + w] == k
    region = (slice(by + y0, by + y0 + h), slice(bx + x0, bx + x0 + w))
    cents = cents + np.array([bx, by], dtype=np.float64)
    mean_degree = float(np.mean(degree_at(region, blob_local)))
    area = int(areas[k])
    verified = area >= params.min_area_px and mean_degree >= required_degree(area, params)
    confidence = mean_degree * min(1.0, area / (2.0 * params.min_area_px))
    return Verdict(verified, float(np.clip(confidence, 0.0, 1.0)), matched_fraction, area,
                   (float(cents[k, 0]), float(cents[k, 1])), mean_degree, out)


def required_degree(area: float, params: VerifyParams) -> float:
    """Mean matched degree a blob of ``area`` px needs: min_degree, rising to min_degree_large for large blobs.

    Large(area) is a ramp from large_from_px to large_to_px (a fuzzy set on the blob area); a large
    blob is near and well lit, so a true source that big matches strongly, while a large, weakly
    matching blob is seabed or dye the colour correction has tinted.
    """
    lo, hi = params.large_from_px, params.large_to_px
    large = float(np.clip((area - lo) / max(hi - lo, 1e-9), 0.0, 1.0))
    return params.min_degree + large * max(params.min_degree_large - params.min_degree, 0.0)


def _plume_touches(plume_mask: np.ndarray, source_mask: np.ndarray, params: VerifyParams) -> bool:
    n, labels, stats, _ = cv2.connectedComponentsWithStats(plume_mask, connectivity=8)
    if n <= 1:
        return False
    near = cv2.dilate(source_mask, _kernel(2 * params.plume_gap_px + 1))
    hits = np.bincount(labels[near > 0], minlength=n)
    hits[0] = 0
    return bool(np.any((hits > 0) & (stats[:, cv2.CC_STAT_AREA] >= params.min_plume_area_px)))


def _candidate_boxes(st, params: VerifyParams, max_boxes: int = 12) -> list[tuple[slice, slice]]:
    """Boxes (full-size slices) around the components of y ≥ detect_threshold on the half-size frame."""
    src = params.source
    half = st.half()
    w_m, w_u = rule_weights(cv2.split(half), membership_luts(src), src.medium_weight)
    cand = _threshold_mask(w_m, w_u, src, params.detect_threshold)
    if cv2.countNonZero(cand) == 0:
        return []
    bx, by, bw, bh = cv2.boundingRect(cand)
    n, _, stats, _ = cv2.connectedComponentsWithStats(cand[by:by + bh, bx:bx + bw], connectivity=8)
    good = np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] >= params.detect_min_px) + 1
    if good.size == 0:
        return []
    H, W = st.image.shape[:2]
    m = params.detect_margin_px
    x0 = 2 * (stats[good, cv2.CC_STAT_LEFT] + bx) - m
    y0 = 2 * (stats[good, cv2.CC_STAT_TOP] + by) - m
    x1 = 2 * (stats[good, cv2.CC_STAT_LEFT] + stats[good, cv2.CC_STAT_WIDTH] + bx) + m
    y1 = 2 * (stats[good, cv2.CC_STAT_TOP] + stats[good, cv2.CC_STAT_HEIGHT] + by) + m
    if good.size > max_boxes:  # many scattered candidates: one box around them all
        x0, y0, x1, y1 = x0.min(keepdims=True), y0.min(keepdims=True), x1.max(keepdims=True), y1.max(keepdims=True)
    return [(slice(max(int(a), 0), min(int(c), H)), slice(max(int(b), 0), min(int(d), W)))
            for a, b, c, d in zip(y0, x0, y1, x1, strict=True)]


class _Weights:
    """Rule weights at full resolution, formed only inside some boxes (0 = no match elsewhere)."""

    def __init__(self, st, params: FuzzyParams, boxes):
        H, W = st.image.shape[:2]
        self.params = params
        if boxes is None:
            self.w_m, self.w_u = rule_weights(cv2.split(st.region()), membership_luts(params), params.medium_weight)
            return
        self.w_m = np.zeros((H, W), np.uint8)
        self.w_u = np.zeros((H, W), np.uint8)
        luts = membership_luts(params)
        for box in boxes:
            w_m, w_u = rule_weights(cv2.split(st.region(box)), luts, params.medium_weight)
            self.w_m[box] = w_m
            self.w_u[box] = w_u

    def mask_at(self, threshold: float) -> np.ndarray:
        return _threshold_mask(self.w_m, self.w_u, self.params, threshold)

    def degree_in(self, region, where) -> np.ndarray:
        table = defuzz_table(self.params.defuzz, tuple(self.params.out_sets))
        return table[self.w_m[region][where], self.w_u[region][where]]


def _verdict_in(wts: _Weights, boxes, params: VerifyParams) -> Verdict:
    """``blob_verdict`` on the weights, confined to the box around all ``boxes`` (None: the whole frame)."""
    src = params.source
    H, W = wts.w_m.shape
    if boxes is None:
        y0, x0, y1, x1 = 0, 0, H, W
    else:
        y0, x0 = min(b[0].start for b in boxes), min(b[1].start for b in boxes)
        y1, x1 = max(b[0].stop for b in boxes), max(b[1].stop for b in boxes)
    u = (slice(y0, y1), slice(x0, x1))
    w_m, w_u = wts.w_m[u], wts.w_u[u]
    strong = _threshold_mask(w_m, w_u, src, src.threshold)
    weak = _threshold_mask(w_m, w_u, src, params.low_threshold) if params.low_threshold < src.threshold else None
    table = defuzz_table(src.defuzz, tuple(src.out_sets))

    def degree_at(region, where):
        return table[w_m[region][where], w_u[region][where]]

    v = blob_verdict(strong, weak, degree_at, params, largest_only=params.largest_only)
    mask = np.zeros((H, W), np.uint8)
    mask[u] = v.mask
    v.mask = mask
    v.matched_fraction *= strong.size / float(H * W)
    v.blob_centroid = (v.blob_centroid[0] + x0, v.blob_centroid[1] + y0)
    return v


def verify(image_rgb: np.ndarray, params: VerifyParams = VerifyParams()) -> Verdict:
    """Verdict on whether the source object is in an RGB uint8 frame (raises ImageError on bad input).

    two_stage: the candidates are found on the half-size frame and the weights formed at full
    resolution only in boxes around them (matched_fraction then counts the pixels in the boxes).
    """
    check_rgb(image_rgb)
    src = params.source
    st = stages(image_rgb, src)
    H, W = image_rgb.shape[:2]
    boxes = _candidate_boxes(st, params) if params.two_stage and min(H, W) >= 64 else None
    if boxes is not None and not boxes:
        verdict = Verdict(False, 0.0, 0.0, 0, (math.nan, math.nan), 0.0, np.zeros((H, W), np.uint8))
    else:
        wts = _Weights(st, src, boxes)
        verdict = _verdict_in(wts, boxes, params)
    if params.veil_alpha > 0.0 and verdict.blob_area_px > 0:
        verdict.mask = grow_veiled(st, verdict.mask, params)
    if params.require_plume:
        keys = ("space", "correct", "contrast_gain", "background_rgb", "dark_fraction", "flat_field")
        same = all(getattr(params.plume, k) == getattr(src, k) for k in keys)
        pseg = segment(image_rgb, params.plume, prepared=st.region() if same else None)
        plume_mask = clean_mask(pseg.mask, params.open_px, params.close_px)
        touches = verdict.blob_area_px > 0 and _plume_touches(plume_mask, verdict.mask, params)
        verdict.plume_mask = plume_mask
        verdict.plume_touches = touches
        verdict.verified = verdict.verified and touches
    return verdict


def veiled_params(params: VerifyParams) -> FuzzyParams:
    """The source seen through a dye layer of opacity ``veil_alpha``: its colour, the veil terms."""
    rgb = mix_rgb(params.source.pattern_rgb, params.plume.pattern_rgb, params.veil_alpha)
    return FuzzyParams(pattern_rgb=rgb, space=params.source.space, terms=params.veil_terms,
                       medium_weight=params.source.medium_weight, defuzz=params.source.defuzz,
                       out_sets=params.source.out_sets, threshold=params.veil_threshold, correct=params.source.correct,
                       contrast_gain=params.source.contrast_gain, background_rgb=params.source.background_rgb,
                       dark_fraction=params.source.dark_fraction, flat_field=params.source.flat_field)


def grow_veiled(st, mask: np.ndarray, params: VerifyParams) -> np.ndarray:
    """Extend the source mask into the parts of the object the dye plume veils.

    The plume starts at the source and partly covers it; under a dye layer of opacity α the object's
    colour moves along the line from the pattern to the dye colour (hue from magenta towards red).
    Pixels matching that veiled colour, inside a box around the found blob (``veil_margin`` × its
    size on each side) and connected to it, join the mask.
    """
    x, y, w, h = cv2.boundingRect(mask)
    H, W = mask.shape
    mx, my = int(params.veil_margin * w) + 2, int(params.veil_margin * h) + 2
    roi = (slice(max(y - my, 0), min(y + h + my, H)), slice(max(x - mx, 0), min(x + w + mx, W)))
    vp = veiled_params(params)
    sub = st.region(roi)
    w_m, w_u = rule_weights(cv2.split(sub), membership_luts(vp), vp.medium_weight)
    veil = _threshold_mask(w_m, w_u, vp, vp.threshold)
    local = mask[roi]
    grown = clean_mask(cv2.bitwise_or(veil, local), params.open_px, params.close_px)
    grown = cv2.bitwise_or(grown, local)
    n, labels = cv2.connectedComponents(grown, connectivity=8)
    seeded = np.zeros(n, bool)
    seeded[np.unique(labels[local > 0])] = True
    seeded[0] = False
    out = mask.copy()
    out[roi] = np.where(seeded, 255, 0).astype(np.uint8)[labels]
    return out
