"""cpt_source_verification_node in its own process: verdicts and masks for rendered frames, bad frames survived."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cpt_ros.waits import DiagnosticsLog, wait_until
from cpt_sim.core.camera import CameraParams, SceneObject, camera_info, render

CAM = CameraParams(altitude=2.0, tilt=0.2)
POSE = (0.0, 0.0, 0.3)
SOURCE = SceneObject(0.6 * math.cos(0.3), 0.6 * math.sin(0.3), 0.22, (255, 0, 170))


@pytest.fixture(scope="module")
def frames():
    with_source = render(CAM, POSE, SOURCE, None, 8.3e8, np.random.default_rng(1), turbidity=0.2)
    without = render(CAM, POSE, None, None, 8.3e8, np.random.default_rng(3), turbidity=0.2)
    return with_source, without


class Harness:
    """A test-side node: publishes frames reliably, collects verdicts and masks."""

    def __init__(self, ctx):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from sensor_msgs.msg import Image

        from cpt_interfaces.msg import SourceVerification
        from cpt_ros.matched import ReadyLog
        from cpt_ros.qos import RELIABLE

        self.node = Node("verification_test", context=ctx)
        self.pub = self.node.create_publisher(Image, "/camera/image_raw", RELIABLE)
        self.verdicts, self.masks = [], []
        self.subs = [
            self.node.create_subscription(SourceVerification, "/cpt/verification", self.verdicts.append, RELIABLE),
            self.node.create_subscription(Image, "/cpt/verification/mask", self.masks.append, RELIABLE)]
        self.ready = ReadyLog.subscribe(self.node)
        self.exe = SingleThreadedExecutor(context=ctx)
        self.exe.add_node(self.node)

    def step(self) -> None:
        self.exe.spin_once(timeout_sec=0.05)

    def connect(self, proc) -> None:
        """Both ways matched: this node's readers see the node's writers, and the node reports that its
        reader has matched this writer (what this writer seeing it does not say)."""
        wait_until(lambda: all(s.get_publisher_count() > 0 for s in self.subs),
                   "the verification node's writers matched", self.step, procs=[proc])
        self.ready.wait("cpt_source_verification", self.step, procs=[proc])

    def send(self, msg, proc, expect: int) -> None:
        n = len(self.verdicts)
        self.pub.publish(msg)
        if expect:
            wait_until(lambda: len(self.verdicts) >= n + expect and len(self.masks) >= n + expect,
                       f"{expect} verdict(s) and mask(s)", self.step, procs=[proc])


@pytest.fixture
def node_proc(spawn):
    from cpt_bringup import procs
    from cpt_ros.matched import expect_argv

    return spawn([procs.executable("cpt_source_verification_node"), "--ros-args", "-p", "reliable:=true",
                  *expect_argv({"camera/image_raw": (1, 0), "cpt/verification": (0, 1),
                                "cpt/verification/mask": (0, 1)})])


def test_node_verifies_a_frame_with_the_source_and_rejects_one_without(ros_context, node_proc, frames):
    from cpt_ros.images import camera_msgs

    with_source, without = frames
    h = Harness(ros_context)
    h.connect(node_proc)
    img, _ = camera_msgs(with_source, camera_info(CAM), 1_500_000_000, "camera")
    h.send(img, node_proc, expect=1)
    v, m = h.verdicts[-1], h.masks[-1]
    assert v.verified and 0.3 < v.confidence <= 1.0 and v.blob_area_px > 150
    assert (v.header.stamp.sec, v.header.stamp.nanosec, v.header.frame_id) == (1, 500_000_000, "camera")
    assert list(v.pattern_rgb) == [255, 0, 170]
    vs, us = np.nonzero(with_source.source_mask)
    assert abs(v.blob_u - us.mean()) < 5 and abs(v.blob_v - vs.mean()) < 5
    assert (m.height, m.width, m.encoding, m.step) == (480, 640, "mono8", 640) and m.header == v.header
    mask = np.frombuffer(bytes(m.data), np.uint8).reshape(480, 640) > 0
    assert np.count_nonzero(mask & with_source.source_mask) > 0.7 * np.count_nonzero(with_source.source_mask)

    img, _ = camera_msgs(without, camera_info(CAM), 2_000_000_000)
    h.send(img, node_proc, expect=1)
    v = h.verdicts[-1]
    assert not v.verified and v.confidence < 0.3
    assert not np.frombuffer(bytes(h.masks[-1].data), np.uint8).any()


def test_node_survives_bad_frames_and_still_processes_the_next_good_one(ros_context, node_proc, frames):
    from sensor_msgs.msg import Image

    from cpt_ros.images import header, image_msg

    with_source, _ = frames
    h = Harness(ros_context)
    h.connect(node_proc)
    rgb = with_source.image
    bad = [
        Image(height=480, width=640, encoding="32FC1", step=640 * 4, data=bytes(480 * 640 * 4)),  # encoding
        Image(height=0, width=0, encoding="rgb8", step=0, data=b""),  # zero size
        Image(height=480, width=640, encoding="rgb8", step=1000, data=rgb.tobytes()),  # step < 3·width
        Image(height=480, width=640, encoding="rgb8", step=3 * 640, data=rgb.tobytes()[:1000]),  # short data
    ]
    for msg in bad:
        h.send(msg, node_proc, expect=0)
    good = image_msg(rgb, header(3_000_000_000, "camera"))
    h.send(good, node_proc, expect=1)
    assert node_proc.poll() is None
    assert len(h.verdicts) == 1 and h.verdicts[0].verified and h.verdicts[0].header.stamp.sec == 3
    # the rejections are counted in /diagnostics (published once a second)
    from diagnostic_msgs.msg import DiagnosticArray

    from cpt_ros.qos import RELIABLE

    diags = DiagnosticsLog()
    h.node.create_subscription(DiagnosticArray, "/diagnostics", diags, RELIABLE)
    counts = diags.wait("cpt_source_verification", {"rejected frames": 4, "frames": 5}, h.step, procs=[node_proc])
    assert counts.get("rejected frames") == "4" and counts.get("frames") == "5", counts
    node_proc.terminate()
    _, err = node_proc.communicate(timeout=10)
    assert "dropped a frame" in err and "unsupported image encoding" in err
