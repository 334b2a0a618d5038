"""Colour handling before segmentation: underwater colour correction and colour-space conversion.

Correction (optional, on by default): water removes red first and adds a blue-green veil, so a pattern
colour given as it looks in air no longer matches. Under the model I_c = J_c·T_c + B_c (Jaffe 1990)
at roughly one range, the seabed's own statistics give each channel's gain T_c and offset B_c: its
median is taken as the background (sand) colour and its low percentile as a dark fraction ``k`` of it.
Inverting the model per channel (in linear light) maps the background back to ``background_rgb``, so
pattern colours can be written as seen in air. The map is one 256-entry table per channel (cv2.LUT).
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

__all__ = ["SPACES", "CORRECTIONS", "preprocess", "flatten", "flat_gain", "gain_image", "apply_gain", "lut_from_sample", "correction_lut", "background_sample", "mix_rgb", "correct", "contrast_pattern", "to_space", "pattern_in_space"]

SPACES = ("rgb", "hsv", "lab")
CORRECTIONS = ("none", "restore", "contrast")

_I = np.arange(256, dtype=np.float64) / 255.0
_LIN = np.where(_I <= 0.04045, _I / 12.92, ((_I + 0.055) / 1.055) ** 2.4)  # sRGB code → linear


def _encode(lin: np.ndarray) -> np.ndarray:
    x = np.clip(lin, 0.0, 1.0)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
    return np.clip(np.round(s * 255.0), 0, 255).astype(np.uint8)


def background_sample(image: np.ndarray, stride: int = 4, dye_margin: float | None = 0.025) -> np.ndarray:
    """Every ``stride``-th pixel (N×3 uint8) of ``image``, without those greener than the seabed.

    A dye plume (green-yellow) over most of the frame drags a per-channel median towards the dye and
    the correction then paints the bare sand magenta. The seabed is the mode of the green
    chromaticity g = G/(R+G+B) (dye spreads over a range of g, sand does not), so pixels with
    g > mode + ``dye_margin`` are left out (None: keep all). Darker pixels stay, so the low
    percentile keeps its meaning.
    """
    sub = image[::stride, ::stride].reshape(-1, 3)
    if dye_margin is None:
        return sub
    total = sub[:, 0].astype(np.uint16) + sub[:, 1] + sub[:, 2] + 3  # column adds: 8× faster than sum(axis=1)
    g = (sub[:, 1] + np.float32(1.0)) / total.astype(np.float32)
    hist = np.bincount(np.minimum((g * np.float32(200.0)).astype(np.int32), 199), minlength=200)
    mode = (np.argmax(np.convolve(hist, np.ones(5), mode="same")) + 0.5) / 200.0
    keep = g <= np.float32(mode + dye_margin)
    return sub[keep] if np.count_nonzero(keep) >= 0.1 * sub.shape[0] else sub


def correction_lut(image: np.ndarray, background_rgb, dark_fraction: float = 0.25, low_pct: float = 2.0,
                   stride: int = 6, contrast: float | None = None, dye_margin: float | None = 0.025) -> np.ndarray:
    """Per-channel 256-entry table (1×256×3 uint8) that undoes attenuation and veil, estimated from ``image``.

    contrast: None → the restored colour; a gain g → 128 + g·(restored − background) in sRGB codes,
    i.e. the colour difference from the seabed around mid-grey (see ``contrast_pattern``).
    Statistics come from every ``stride``-th pixel (a 36× subsample, 8500 px, is plenty for a median), less the
    dye-coloured ones (``background_sample``).
    """
    return lut_from_sample(background_sample(image, stride, dye_margin), background_rgb, dark_fraction, low_pct,
                           contrast)


def lut_from_sample(sub: np.ndarray, background_rgb, dark_fraction: float = 0.25, low_pct: float = 2.0,
                    contrast: float | None = None) -> np.ndarray:
    """``correction_lut`` from an N×3 uint8 seabed sample (``background_sample``)."""
    n = sub.shape[0]
    lut = np.empty((1, 256, 3), np.uint8)
    bg = _LIN[np.asarray(background_rgb, dtype=np.int64)]
    for c in range(3):
        cdf = np.cumsum(np.bincount(sub[:, c], minlength=256))
        med = int(np.searchsorted(cdf, 0.5 * n))
        lo = int(np.searchsorted(cdf, low_pct / 100.0 * n))
        span = max(_LIN[med] - _LIN[lo], 1.0 / 255.0) / (1.0 - dark_fraction)  # background signal J·T
        veil = _LIN[med] - span
        restored = _encode(bg[c] * (_LIN - veil) / span)
        if contrast is not None:
            d = 128.0 + contrast * (restored.astype(np.float64) - float(background_rgb[c]))
            restored = np.clip(np.round(d), 0, 255).astype(np.uint8)
        lut[0, :, c] = restored
    return lut


def mix_rgb(a_rgb, b_rgb, alpha: float) -> tuple[int, int, int]:
    """sRGB colour of a layer of ``b`` with opacity ``alpha`` over ``a`` (mixed in linear light)."""
    a = _LIN[np.asarray(a_rgb, dtype=np.int64)]
    b = _LIN[np.asarray(b_rgb, dtype=np.int64)]
    return tuple(int(v) for v in _encode((1.0 - alpha) * a + alpha * b))


def contrast_pattern(pattern_rgb, background_rgb, contrast: float) -> tuple[int, int, int]:
    """The pattern as it appears in the contrast image: 128 + g·(pattern − background), clipped to 8 bits."""
    p = 128.0 + contrast * (np.asarray(pattern_rgb, float) - np.asarray(background_rgb, float))
    return tuple(int(v) for v in np.clip(np.round(p), 0, 255))


def correct(image: np.ndarray, background_rgb, dark_fraction: float = 0.25, contrast: float | None = None) -> np.ndarray:
    """Colour-corrected copy of an RGB uint8 image (see module docstring and ``correction_lut``)."""
    return cv2.LUT(image, correction_lut(image, background_rgb, dark_fraction, contrast=contrast))


def flat_gain(image: np.ndarray, grid: tuple[int, int] = (8, 6)) -> np.ndarray:
    """The ``grid`` (columns × rows) of illumination gains of ``flatten``, uint8 in 1/64 steps (at most 4×)."""
    h, w = image.shape[:2]
    # cell means from every 4th pixel: the cells are ≥ 80×80 px, the sample is plenty and 10× cheaper
    sample = np.ascontiguousarray(image[1::4, 1::4]) if min(h, w) >= 16 * max(grid) else image
    cells = cv2.resize(sample, grid, interpolation=cv2.INTER_AREA).astype(np.float32).mean(axis=2)
    return np.clip(np.round(64.0 * cells.mean() / np.maximum(cells, 1.0)), 0, 255).astype(np.uint8)


def gain_image(gain: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """The gain grid interpolated to ``size`` (w, h): one channel, uint8 (1/64 steps)."""
    return cv2.resize(gain, size, interpolation=cv2.INTER_LINEAR)


def apply_gain(image: np.ndarray, gain1: np.ndarray) -> np.ndarray:
    """image · gain1 / 64 per pixel (gain1: one channel, the image's H×W), saturating uint8."""
    return cv2.multiply(image, cv2.merge((gain1, gain1, gain1)), scale=1.0 / 64.0)


def flatten(image: np.ndarray, grid: tuple[int, int] = (8, 6)) -> np.ndarray:
    """Divide out smooth illumination (vignetting, lamp hot spot): image · mean(L)/L, one gain for all channels.

    L is the brightness (mean of R, G, B) averaged over a ``grid`` (columns, rows) of cells and
    interpolated back. One gain per pixel for all three channels leaves hue and saturation as they
    are, so a large coloured object cannot paint a colour halo around itself. The gain is applied in
    8-bit fixed point (1/64 steps, at most 4×): two small resizes and one multiply.
    """
    h, w = image.shape[:2]
    gain = flat_gain(image, grid)
    gain3 = np.ascontiguousarray(np.repeat(gain[:, :, None], 3, axis=2))
    return cv2.multiply(image, cv2.resize(gain3, (w, h), interpolation=cv2.INTER_LINEAR), scale=1.0 / 64.0)


def preprocess(image: np.ndarray, mode: str, background_rgb, dark_fraction: float = 0.25,
               contrast: float = 1.5, flat_field: bool = True) -> np.ndarray:
    """Apply a correction mode (none | restore | contrast) to an RGB uint8 image.

    restore and contrast first flatten the illumination (``flatten``) when ``flat_field``.
    """
    if mode == "none":
        return image
    if flat_field:
        image = flatten(image)
    if mode == "restore":
        return correct(image, background_rgb, dark_fraction)
    if mode == "contrast":
        return correct(image, background_rgb, dark_fraction, contrast=contrast)
    raise ValueError(f"unknown correction {mode!r} (one of {', '.join(CORRECTIONS)})")


def to_space(image: np.ndarray, space: str) -> np.ndarray:
    """RGB uint8 → the matching space, 3 channels uint8: rgb (as is), hsv (OpenCV *_FULL: H 0–255 for 0–360°), lab."""
    if space == "rgb":
        return image
    if space == "hsv":
        return cv2.cvtColor(image, cv2.COLOR_RGB2HSV_FULL)
    if space == "lab":
        return cv2.cvtColor(image, cv2.COLOR_RGB2Lab)
    raise ValueError(f"unknown colour space {space!r} (one of {', '.join(SPACES)})")


@functools.lru_cache(maxsize=64)
def pattern_in_space(pattern_rgb: tuple[int, int, int], space: str) -> tuple[int, int, int]:
    """The pattern colour's three channel values in ``space`` (via the same OpenCV conversion as the image)."""
    px = np.ascontiguousarray(np.array(pattern_rgb, np.uint8).reshape(1, 1, 3))
    return tuple(int(v) for v in to_space(px, space)[0, 0])
