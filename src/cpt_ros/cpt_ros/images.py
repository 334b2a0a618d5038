"""numpy images -> sensor_msgs: what the simulator's camera publishes and the verification node returns.

Pure conversions (no node, no spinning), shared so an image crosses the wire the same way
everywhere. A bad array raises ValueError (cpt_vision's ImageError is one). Decoding a received
image into RGB is the vision package's (``cpt_vision.core.image.rgb_from_buffer``).
"""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from cpt_ros.codec import header

__all__ = ["camera_info_msg", "camera_msgs", "header", "image_msg", "mask_msg"]


def image_msg(rgb: np.ndarray, hdr: Header) -> Image:
    """sensor_msgs/Image rgb8 from an H×W×3 uint8 RGB array (C-contiguous copy if needed)."""
    rgb = np.asarray(rgb)
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb8 needs an H×W×3 uint8 array, got {rgb.dtype} {rgb.shape}")
    h, w, _ = rgb.shape
    return Image(header=hdr, height=h, width=w, encoding="rgb8", is_bigendian=0, step=3 * w,
                 data=np.ascontiguousarray(rgb).tobytes())


def mask_msg(mask: np.ndarray, hdr: Header) -> Image:
    """sensor_msgs/Image mono8 from an H×W uint8 mask (0/255)."""
    mask = np.asarray(mask)
    if mask.dtype != np.uint8 or mask.ndim != 2:
        raise ValueError(f"mono8 needs an H×W uint8 array, got {mask.dtype} {mask.shape}")
    h, w = mask.shape
    return Image(header=hdr, height=h, width=w, encoding="mono8", is_bigendian=0, step=w,
                 data=np.ascontiguousarray(mask).tobytes())


def camera_info_msg(info: dict, hdr: Header) -> CameraInfo:
    """sensor_msgs/CameraInfo from ``cpt_sim.core.camera.camera_info(params)`` (keys width, height,
    distortion_model, D, K, R, P)."""
    return CameraInfo(header=hdr, width=int(info["width"]), height=int(info["height"]),
                      distortion_model=str(info["distortion_model"]), d=[float(v) for v in info["D"]],
                      k=[float(v) for v in info["K"]], r=[float(v) for v in info["R"]],
                      p=[float(v) for v in info["P"]])


def camera_msgs(frame, info: dict, stamp_ns: int, frame_id: str = "camera") -> tuple[Image, CameraInfo]:
    """(Image rgb8, CameraInfo) with one shared header, from a ``Rendered`` (its ``image``) or an RGB array.

    ``info``: the camera_info dict of the params that rendered ``frame``; its size must match.
    """
    rgb = getattr(frame, "image", frame)
    img = image_msg(rgb, header(stamp_ns, frame_id))
    if (img.width, img.height) != (int(info["width"]), int(info["height"])):
        raise ValueError(f"image is {img.width}×{img.height} but camera_info says {info['width']}×{info['height']}")
    return img, camera_info_msg(info, img.header)
