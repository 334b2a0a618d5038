"""Input checks shared by the vision cores: what counts as a usable RGB frame."""

from __future__ import annotations

import numpy as np

__all__ = ["ImageError", "check_rgb", "rgb_from_buffer", "ENCODINGS"]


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


# sensor_msgs/Image encodings we accept → (channels, OpenCV conversion to RGB or None)
ENCODINGS = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}


def rgb_from_buffer(data, height: int, width: int, encoding: str, step: int | None = None) -> np.ndarray:
    """H×W×3 uint8 RGB from the fields of a sensor_msgs/Image (data, height, width, encoding, step, bytes).

    Raises ImageError for an unsupported encoding, a zero size or a buffer shorter than the rows.
    """
    import cv2

    enc = encoding.lower()
    if enc not in ENCODINGS:
        raise ImageError(f"unsupported image encoding {encoding!r} (one of {', '.join(ENCODINGS)})")
    if height <= 0 or width <= 0:
        raise ImageError(f"image is empty ({width}×{height})")
    ch = ENCODINGS[enc]
    step = width * ch if not step else int(step)
    if step < width * ch:
        raise ImageError(f"row step {step} B is shorter than {width} px × {ch} B")
    try:  # bytes, array.array('B') (rclpy's uint8[]), memoryview: no copy
        buf = np.frombuffer(data, np.uint8)
    except (TypeError, ValueError):
        buf = np.frombuffer(bytes(data), np.uint8)
    if buf.size < step * height:
        raise ImageError(f"image data has {buf.size} B, {step * height} B needed for {width}×{height} {encoding}")
    rows = buf[: step * height].reshape(height, step)[:, : width * ch].reshape(height, width, ch)
    if enc == "rgb8":
        return np.ascontiguousarray(rows)
    code = {"bgr8": cv2.COLOR_BGR2RGB, "rgba8": cv2.COLOR_RGBA2RGB, "bgra8": cv2.COLOR_BGRA2RGB,
            "mono8": cv2.COLOR_GRAY2RGB}[enc]
    return cv2.cvtColor(np.ascontiguousarray(rows if ch > 1 else rows[..., 0]), code)
