"""cpt_source_verification_node: fuzzy colour Source-Verification (Li et al. Sec. V) of camera frames.

Subscribes to camera/image_raw (sensor_msgs/Image; sensor-data QoS, or reliable with ``reliable``
for lockstep), runs ``cpt_vision.core.verify.verify`` on each frame and publishes
cpt_interfaces/SourceVerification on cpt/verification and the source mask (mono8, same size as the
frame) on cpt/verification/mask, both with the frame's header. A frame that cannot be read (an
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
from sensor_msgs.msg import Image

from cpt_interfaces.msg import SourceVerification
from cpt_ros import codec, topics
from cpt_ros.diagnostics import Diagnostics
from cpt_ros.images import mask_msg
from cpt_ros.node import run_node
from cpt_ros.params import declare_dataclass, field_docs, freeze_parameters
from cpt_ros.qos import RELIABLE, SENSOR_DATA
from cpt_vision.core.fuzzy import FuzzyParams, Terms
from cpt_vision.core.image import ImageError, rgb_from_buffer
from cpt_vision.core.verify import Verdict, VerifyParams, verify

_RGB_FIELDS = ("pattern_rgb", "background_rgb")
_PAIR_FIELDS = ("out_sets",)


def _declare_fuzzy(node: Node, default: FuzzyParams, prefix: str) -> FuzzyParams:
    """FuzzyParams as ``prefix.*``: scalars via declare_dataclass, colours/pairs/breakpoints checked here."""
    special = _RGB_FIELDS + _PAIR_FIELDS + ("terms",)
    base = declare_dataclass(node, default, prefix, skip=special)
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
    rest = declare_dataclass(node, default, "", skip=("source", "plume", "veil_terms"))
    veil_terms = _declare_breakpoints(node, "veil_breakpoints", default.veil_terms, allow_default=False)
    try:
        return replace(rest, source=source, plume=plume, veil_terms=veil_terms)
    except ValueError as exc:
        raise SystemExit(f"{node.get_name()}: invalid parameters: {exc}") from None


def verification_msg(verdict: Verdict, params: VerifyParams, hdr) -> SourceVerification:
    """cpt_interfaces/SourceVerification of a verdict (blob_u/blob_v NaN without a blob)."""
    return codec.verification_to_msg(verdict, params.source.pattern_rgb, verdict.blob_centroid, hdr)


def rgb_from_msg(msg: Image):
    """H×W×3 uint8 RGB from a sensor_msgs/Image (rgb8, bgr8, rgba8, bgra8, mono8); ImageError otherwise."""
    return rgb_from_buffer(msg.data, msg.height, msg.width, msg.encoding, msg.step)


class SourceVerificationNode(Node):
    def __init__(self):
        super().__init__("cpt_source_verification")
        self.params = declare_verify_params(self)
        reliable = bool(self.declare_parameter("reliable", False, ParameterDescriptor(
            description="Subscribe to images reliable (lockstep: every frame) instead of sensor-data QoS "
                        "(best effort, REP-2003).")).value)
        self.publish_mask = bool(self.declare_parameter("publish_mask", True, ParameterDescriptor(
            description="Publish the source mask (mono8) on cpt/verification/mask.")).value)
        freeze_parameters(self)
        self.diag = Diagnostics(self)
        self.verdict_pub = self.create_publisher(SourceVerification, topics.VERIFICATION, RELIABLE)
        self.mask_pub = self.create_publisher(Image, topics.VERIFICATION_MASK, RELIABLE)
        self.create_subscription(Image, topics.CAMERA_IMAGE, self.on_image,
                                 RELIABLE if reliable else SENSOR_DATA)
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
