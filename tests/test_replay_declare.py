"""A Declare-Source node fed by `cpt replay` of the sample bag declares the recorded point."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
from geometry_msgs.msg import PointStamped
from rclpy import create_node
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from cpt_bag.reader import BagReader
from cpt_bringup import procs
from cpt_ros.waits import wait_until

pytestmark = pytest.mark.graph
BAG = Path(__file__).resolve().parent.parent / "bags" / "paper_seed1.mcap"
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _recorded_declaration():
    reader = BagReader(BAG)
    msgs = [m for _, m in reader.deserialized(["/cpt/declared_source"])]
    assert len(msgs) == 1
    return msgs[0]


def test_sample_bag_is_small_and_complete():
    assert BAG.stat().st_size <= 2 * 1024 * 1024
    reader = BagReader(BAG)
    assert {"/nav/odom", "/sensors/fluorometer", "/sensors/current", "/cpt/guidance", "/cpt/lcdp",
            "/cpt/siz", "/cpt/declared_source", "/cpt/active_behavior", "/diagnostics"} <= set(reader.topics)


def test_declare_node_fed_by_replay_publishes_the_recorded_point(ros_context, ros_domain, spawn):
    recorded = _recorded_declaration()
    node = spawn([procs.executable("cpt_declare_source_node"), "--ros-args", "-p", "use_sim_time:=true"])
    probe = create_node("replay_probe", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(probe)
    got: list[PointStamped] = []
    probe.create_subscription(PointStamped, "/cpt/declared_source", got.append, LATCHED)
    # the replay starts at once, while the node is still starting: it waits until the node's reader has
    # matched (no --delay), so none of the first LCDPs is lost (they would change the SIZ_T window). A
    # finite rate: at "as fast as possible" a loaded subscriber can fall behind the replayer's keep-last
    # history
    replay = subprocess.run([sys.executable, "-m", "cpt_bringup.cli.main", "replay", str(BAG), "--rate", "100",
                             "--topics", "/cpt/lcdp", "--domain", str(ros_domain), "--wait-timeout", "120"],
                            capture_output=True, text=True, timeout=240, env=procs.ros_env(ros_domain))
    assert node.poll() is None, node.stderr.read()
    assert replay.returncode == 0, replay.stderr
    wait_until(lambda: got, "a declaration from the replayed LCDPs", lambda: ex.spin_once(timeout_sec=0.05),
               procs=[node])
    d = got[-1]
    assert math.hypot(d.point.x - recorded.point.x, d.point.y - recorded.point.y) <= 1e-9
    assert (d.header.stamp.sec, d.header.stamp.nanosec) == (recorded.header.stamp.sec, recorded.header.stamp.nanosec)
