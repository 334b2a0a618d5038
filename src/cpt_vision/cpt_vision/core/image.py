"""Input checks shared by the vision cores: what counts as a usable RGB frame."""

from __future__ import annotations

import numpy as np

__all__ = ["ImageError", "check_rgb"]


class ImageError(ValueError):
    """The frame cannot be processed (wrong dtype, shape, size, layout); the node/CLI report it as a warning."""


def check_rgb(image) -> np.ndarray:
    """Return ``image`` if it is an H×W×3 uint8, C-contiguous RGB array with H, W ≥ 1; else raise ImageError."""
    if not isinstance(image, np.ndarray):
        raise ImageError(f"image must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise ImageError(f"image must be 8-bit (rgb8), got dtype {image.dtype}")
    if image.ndim != 3 or image.shape[2] != 3:
        raise ImageError(f"image must be H×W×3 (rgb8), got shape {image.shape}")
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise ImageError(f"image is empty (shape {image.shape})")
    if not image.flags.c_contiguous:
        raise ImageError("image must be C-contiguous (use numpy.ascontiguousarray)")
    return image
