"""Crisp baseline: HSV box threshold with ``cv2.inRange`` (the usual colour-marker detector).

A hue window of ±``hue_tol`` degrees around the pattern hue (two ranges across 0°/360°), with floors
on saturation and value; the same morphology, components and area rule as the fuzzy verdict, with
degree 1 on the mask. ``correct`` applies the same underwater colour correction as the fuzzy method,
so a comparison with it isolates crisp vs fuzzy reasoning.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cpt_vision.core.colour import contrast_pattern, preprocess
from cpt_vision.core.image import check_rgb
from cpt_vision.core.verify import Verdict, VerifyParams, blob_verdict

__all__ = ["CrispParams", "crisp_mask", "crisp_verify"]


@dataclass(frozen=True)
class CrispParams:
    """hue_tol: degrees; s_min, v_min: 8-bit floors.

    Defaults: the best accuracy + IoU of a grid search on the tuning set (evaluate seed 1000, n 120),
    correct ∈ {restore, none} × hue_tol ∈ {15, 25, 35, 50} × s_min ∈ {60, 100, 140} × v_min ∈
    {80, 150, 200} — the same tuning set and budget as the fuzzy terms.
    """

    pattern_rgb: tuple[int, int, int] = (255, 0, 170)
    hue_tol: float = 35.0
    s_min: int = 100
    v_min: int = 150
    correct: str = "restore"
    contrast_gain: float = 1.5
    background_rgb: tuple[int, int, int] = (190, 174, 132)
    dark_fraction: float = 0.25  # calibrated on the tuning seed of the evaluation (see evaluate)
    flat_field: bool = True


def crisp_mask(image_rgb: np.ndarray, params: CrispParams = CrispParams()) -> np.ndarray:
    """uint8 0/255 mask of pixels inside the HSV box (OpenCV hue 0–179 = 0–358°)."""
    check_rgb(image_rgb)
    img = preprocess(image_rgb, params.correct, params.background_rgb, params.dark_fraction, params.contrast_gain,
                     params.flat_field)
    hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV)
    pattern = params.pattern_rgb
    if params.correct == "contrast":
        pattern = contrast_pattern(pattern, params.background_rgb, params.contrast_gain)
    px = np.array(pattern, np.uint8).reshape(1, 1, 3)
    h0 = float(cv2.cvtColor(px, cv2.COLOR_RGB2HSV)[0, 0, 0])
    tol = params.hue_tol / 2.0  # OpenCV's 8-bit hue is degrees / 2
    lo, hi = h0 - tol, h0 + tol
    ranges = [(max(lo, 0.0), min(hi, 179.0))]
    if lo < 0:
        ranges.append((180.0 + lo, 179.0))
    if hi > 179:
        ranges.append((0.0, hi - 180.0))
    mask = None
    for a, b in ranges:
        m = cv2.inRange(hsv, (int(np.ceil(a)), params.s_min, params.v_min), (int(np.floor(b)), 255, 255))
        mask = m if mask is None else cv2.bitwise_or(mask, m)
    return mask


def crisp_verify(image_rgb: np.ndarray, params: CrispParams = CrispParams(),
                 verify_params: VerifyParams | None = None) -> Verdict:
    """Verdict of the crisp baseline (no hysteresis: it has no graded degree)."""
    verify_params = VerifyParams() if verify_params is None else verify_params
    mask = crisp_mask(image_rgb, params)
    return blob_verdict(mask, None, lambda region, where: np.ones(max(int(np.count_nonzero(where)), 1)), verify_params)
