"""cpt_source_verification_node: fuzzy colour Source-Verification (Li et al. Sec. V) of camera frames.

Subscribes to /camera/image_raw (sensor_msgs/Image; sensor-data QoS, or reliable with ``reliable``
for lockstep), runs ``cpt_vision.core.verify.verify`` on each frame and publishes
cpt_interfaces/SourceVerification on /cpt/verification and the source mask (mono8, same size as the
frame) on /cpt/verification/mask, both with the frame's header. A frame that cannot be read (an
unsupported encoding, zero size, a row step shorter than the row or a short buffer) is dropped with
a throttled warning and counted in /diagnostics; the node keeps running.

Parameters: ``source.*`` and ``plume.*`` are the fields of the two ``FuzzyParams`` (pattern colour,
colour space, correction, breakpoints as ``*.breakpoints`` = b0 b1 b2 b3 per channel, NaN = the
space's defaults), the rest those of ``VerifyParams`` (``veil_breakpoints``: its veil_terms); all
are read at start-up.
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Image

from cpt_behaviors.nodes.common import (
    RELIABLE,
    Diagnostics,
    declare_dataclass,
    field_docs,
    freeze_parameters,
    run_node,
)
from cpt_interfaces.msg import SourceVerification
from cpt_vision.core.fuzzy import FuzzyParams, Terms
from cpt_vision.core.image import ImageError
from cpt_vision.core.verify import Verdict, VerifyParams, verify
from cpt_vision.nodes.image_msgs import mask_msg, rgb_from_msg

# (lo, hi) of the numeric fields; fields not named get declare_dataclass's [0, 1e9]
FUZZY_RANGES = {
    "medium_weight": (0.0, 1.0), "threshold": (0.0, 1.0), "contrast_gain": (0.1, 10.0),
    "dark_fraction": (0.0, 0.95),
}
VERIFY_RANGES = {
    "low_threshold": (0.0, 1.0), "min_degree": (0.0, 1.0), "open_px": (0, 31), "close_px": (0, 31),
    "min_area_px": (1, 10_000_000), "speckle_px": (0, 10_000_000), "plume_gap_px": (0, 1000),
    "min_plume_area_px": (0, 10_000_000), "veil_alpha": (0.0, 0.95), "veil_threshold": (0.0, 1.0),
    "veil_margin": (0.0, 10.0), "min_degree_large": (0.0, 1.0), "detect_threshold": (0.0, 1.0),
    "detect_margin_px": (0, 1000),
}
_RGB_FIELDS = ("pattern_rgb", "background_rgb")
_PAIR_FIELDS = ("out_sets",)


def _declare_fuzzy(node: Node, default: FuzzyParams, prefix: str) -> FuzzyParams:
    """FuzzyParams as ``prefix.*``: scalars via declare_dataclass, colours/pairs/breakpoints checked here."""
    special = _RGB_FIELDS + _PAIR_FIELDS + ("terms",)
    base = declare_dataclass(node, default, prefix, FUZZY_RANGES, skip=special)
    docs = field_docs(FuzzyParams)
    values = {}
    for name in _RGB_FIELDS:
        full = prefix + name
        v = node.declare_parameter(full, [int(c) for c in getattr(default, name)], ParameterDescriptor(
            description=f"{docs.get(name, name)} Three integers in [0, 255] (R, G, B).")).value
        if len(v) != 3 or not all(0 <= int(c) <= 255 for c in v):
            raise SystemExit(f"{node.get_name()}: {full} must be three integers 0-255, got {list(v)}")
        values[name] = tuple(int(c) for c in v)
    for name in _PAIR_FIELDS:
        full = prefix + name
        v = node.declare_parameter(full, [float(c) for c in getattr(default, name)], ParameterDescriptor(
            description=f"{docs.get(name, name)} Two numbers, 0 <= o0 < o1 <= 1.")).value
        if len(v) != 2:
            raise SystemExit(f"{node.get_name()}: {full} must be two numbers, got {list(v)}")
        values[name] = (float(v[0]), float(v[1]))
    values["terms"] = _declare_breakpoints(node, prefix + "breakpoints", default.terms, allow_default=True)
    try:
        return replace(base, **values)
    except ValueError as exc:
        raise SystemExit(f"{node.get_name()}: invalid {prefix.rstrip('.')} parameters: {exc}") from None


def _declare_breakpoints(node: Node, name: str, terms, allow_default: bool):
    """Three channels' Terms as one double array b0 b1 b2 b3 × 3; [NaN] = None (the space's defaults)."""
    flat = [math.nan] if terms is None else [float(x) for t in terms for x in (t.b0, t.b1, t.b2, t.b3)]
    v = list(node.declare_parameter(name, flat, ParameterDescriptor(
        description="Fuzzy-set breakpoints b0 b1 b2 b3 (8-bit units, 0 <= b0 < b1 <= b2 < b3) on |difference| "
                    "for channels 1, 2, 3 of the colour space (Fig. 6a): 12 numbers"
                    + ("; [NaN] = the defaults of the space." if allow_default else ".")
    )).value)
    if len(v) == 12:
        try:
            return tuple(Terms(*v[4 * c: 4 * c + 4]) for c in range(3))
        except ValueError as exc:
            raise SystemExit(f"{node.get_name()}: {name}: {exc}") from None
    if allow_default and len(v) == 1 and math.isnan(v[0]):
        return None
    raise SystemExit(f"{node.get_name()}: {name} must have 12 numbers{' (or [NaN])' if allow_default else ''}, "
                     f"got {len(v)}")


def declare_verify_params(node: Node, default: VerifyParams | None = None) -> VerifyParams:
    """Every field of ``VerifyParams`` (and its two ``FuzzyParams``) as a described ROS parameter."""
    default = VerifyParams() if default is None else default
    source = _declare_fuzzy(node, default.source, "source.")
    plume = _declare_fuzzy(node, default.plume, "plume.")
    rest = declare_dataclass(node, default, "", VERIFY_RANGES, skip=("source", "plume", "veil_terms"))
    veil_terms = _declare_breakpoints(node, "veil_breakpoints", default.veil_terms, allow_default=False)
    try:
        return replace(rest, source=source, plume=plume, veil_terms=veil_terms)
    except ValueError as exc:
        raise SystemExit(f"{node.get_name()}: invalid parameters: {exc}") from None


def verification_msg(verdict: Verdict, params: VerifyParams, hdr) -> SourceVerification:
    """cpt_interfaces/SourceVerification of a verdict (blob_u/blob_v NaN without a blob)."""
    u, v = verdict.blob_centroid
    return SourceVerification(
        header=hdr, verified=bool(verdict.verified), confidence=float(verdict.confidence),
        matched_fraction=float(verdict.matched_fraction), pattern_rgb=[int(c) for c in params.source.pattern_rgb],
        blob_area_px=int(verdict.blob_area_px), blob_u=float(u), blob_v=float(v))


class SourceVerificationNode(Node):
    def __init__(self):
        super().__init__("cpt_source_verification")
        self.params = declare_verify_params(self)
        reliable = bool(self.declare_parameter("reliable", False, ParameterDescriptor(
            description="Subscribe to images reliable (lockstep: every frame) instead of sensor-data QoS "
                        "(best effort, REP-2003).")).value)
        self.publish_mask = bool(self.declare_parameter("publish_mask", True, ParameterDescriptor(
            description="Publish the source mask (mono8) on /cpt/verification/mask.")).value)
        freeze_parameters(self)
        self.diag = Diagnostics(self)
        self.verdict_pub = self.create_publisher(SourceVerification, "/cpt/verification", RELIABLE)
        self.mask_pub = self.create_publisher(Image, "/cpt/verification/mask", RELIABLE)
        self.create_subscription(Image, "/camera/image_raw", self.on_image,
                                 RELIABLE if reliable else qos_profile_sensor_data)
        self.diag.values["pattern_rgb"] = ",".join(str(c) for c in self.params.source.pattern_rgb)

    def on_image(self, msg: Image) -> None:
        self.diag.count("frames")
        try:
            verdict = verify(rgb_from_msg(msg), self.params)
        except ImageError as exc:
            self.diag.count("rejected frames")
            self.diag.values["last rejection"] = str(exc)
            self.get_logger().warning(f"dropped a frame: {exc}", throttle_duration_sec=2.0)
            return
        self.diag.count("verified frames" if verdict.verified else "unverified frames")
        self.verdict_pub.publish(verification_msg(verdict, self.params, msg.header))
        if self.publish_mask:
            self.mask_pub.publish(mask_msg(verdict.mask, msg.header))


def main(args=None) -> int:
    return run_node(SourceVerificationNode, args)


if __name__ == "__main__":
    sys.exit(main())
