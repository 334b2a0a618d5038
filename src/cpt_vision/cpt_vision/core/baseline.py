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

from cpt_vision.core.colour import correct
from cpt_vision.core.image import check_rgb
from cpt_vision.core.verify import Verdict, VerifyParams, blob_verdict

__all__ = ["CrispParams", "crisp_mask", "crisp_verify"]


@dataclass(frozen=True)
class CrispParams:
    """hue_tol: degrees; s_min, v_min: 8-bit floors. Values chosen by the grid search described in evaluate."""

    pattern_rgb: tuple[int, int, int] = (255, 0, 170)
    hue_tol: float = 25.0
    s_min: int = 60
    v_min: int = 50
    correct: bool = True
    background_rgb: tuple[int, int, int] = (190, 174, 132)
    dark_fraction: float = 0.55


def crisp_mask(image_rgb: np.ndarray, params: CrispParams = CrispParams()) -> np.ndarray:
    """uint8 0/255 mask of pixels inside the HSV box (OpenCV hue 0–179 = 0–358°)."""
    check_rgb(image_rgb)
    img = correct(image_rgb, params.background_rgb, params.dark_fraction) if params.correct else image_rgb
    hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV)
    px = np.array(params.pattern_rgb, np.uint8).reshape(1, 1, 3)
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
    return blob_verdict(mask, None, lambda where: np.ones(int(np.count_nonzero(where)) or 1), verify_params)
