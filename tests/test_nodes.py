"""Nodes on their own: bad input is rejected and counted, and the graph runs on a real vehicle's topics."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy import create_node
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from cpt_behaviors.core.wire import quaternion_from_yaw
from cpt_bringup import procs
from cpt_interfaces.msg import Concentration, GuidanceCommand

pytestmark = pytest.mark.graph
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Vehicle:
    """A plain-rclpy stand-in for a vehicle: publishes odometry, current and fluorometer samples."""

    def __init__(self, ctx, prefix: str):
        self.node = create_node("fake_vehicle", context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.odom = self.node.create_publisher(Odometry, f"{prefix}odom", RELIABLE)
        self.cur = self.node.create_publisher(TwistStamped, f"{prefix}current", RELIABLE)
        self.conc = self.node.create_publisher(Concentration, f"{prefix}fluorometer", RELIABLE)

    def now(self):
        return self.node.get_clock().now().to_msg()

    def publish(self, x, y, yaw, u, v, c, stamp=None, odom_xy=None):
        stamp = stamp or self.now()
        o = Odometry()
        o.header.stamp, o.header.frame_id, o.child_frame_id = stamp, "map", "base_link"
        o.pose.pose.position.x, o.pose.pose.position.y = odom_xy or (x, y)
        q = o.pose.pose.orientation
        q.x, q.y, q.z, q.w = quaternion_from_yaw(yaw)
        self.odom.publish(o)
        t = TwistStamped()
        t.header.stamp, t.header.frame_id = stamp, "map"
        t.twist.linear.x, t.twist.linear.y = u, v
        self.cur.publish(t)
        m = Concentration(concentration=c)
        m.header.stamp, m.header.frame_id = stamp, "base_link"
        self.conc.publish(m)

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)


def _diag_counts(msgs, node_name):
    out = {}
    for arr in msgs:
        for st in arr.status:
            if node_name in st.name:
                out.update({kv.key: kv.value for kv in st.values})
    return out


def test_bad_sensor_messages_are_rejected_counted_and_survived(ros_context, spawn):
    p = spawn([procs.executable("cpt_find_plume_node"), "--ros-args", "-p", "reliable_sensors:=true"])
    veh = Vehicle(ros_context, "/sensors/")
    veh.odom = veh.node.create_publisher(Odometry, "/nav/odom", RELIABLE)
    cmds, diags = [], []
    veh.node.create_subscription(GuidanceCommand, "/cpt/cmd/find_plume", cmds.append, RELIABLE)
    veh.node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, RELIABLE)
    t0 = time.monotonic()
    while veh.conc.get_subscription_count() == 0 or veh.odom.get_subscription_count() == 0:
        assert time.monotonic() - t0 < 30
        veh.spin(0.05)
    veh.spin(0.3)
    good = dict(x=50.0, y=0.0, yaw=0.0, u=2.0, v=0.0, c=0.0)
    veh.publish(**good)
    veh.spin(0.3)
    veh.publish(**{**good, "c": math.nan})
    veh.publish(**{**good, "c": math.inf})
    veh.publish(**{**good, "c": -5.0})
    veh.publish(**{**good, "odom_xy": (math.nan, 0.0)})
    old = veh.now()
    old.sec -= 10
    veh.publish(**good, stamp=old)  # stamps go backwards on all three topics
    n_bad = len(cmds)
    for _ in range(15):  # good data again: the node keeps commanding
        veh.publish(**good)
        veh.spin(0.1)
    veh.spin(1.5)  # one diagnostics period
    assert p.poll() is None, "node died on bad input"
    counts = _diag_counts(diags, "cpt_find_plume")
    assert int(counts.get("rejected /sensors/fluorometer: non-finite concentration", 0)) >= 2
    assert int(counts.get("rejected /sensors/fluorometer: negative concentration -5", 0)) >= 1
    assert int(counts.get("rejected /nav/odom: non-finite pose", 0)) >= 1
    backwards = [k for k in counts if "stamp went backwards" in k]
    assert backwards, counts
    assert any(c.active for c in cmds[n_bad:]), "no active Find-Plume command after good data resumed"
    procs.stop(p)
    err = p.stderr.read()
    assert "rejected /sensors/fluorometer message: non-finite concentration" in err
    assert err.count("non-finite concentration") == 1, "warnings are throttled"
    assert "Traceback" not in err


def test_no_sim_graph_runs_on_remapped_vehicle_topics_and_declares(ros_context, ros_domain, tmp_path):
    """`cpt launch --no-sim` on /auv/* topics: commands come back and six LCDPs near P declare P."""
    launcher = subprocess.Popen(
        [sys.executable, "-m", "cpt_bringup.cli.main", "launch", "--no-sim", "--json", "--domain", str(ros_domain),
         "--run-dir", str(tmp_path / "run"), "--timeout", "90",
         "--remap", "/nav/odom:=/auv/odom", "--remap", "/sensors/current:=/auv/current",
         "--remap", "/sensors/fluorometer:=/auv/fluorometer",
         "--set", "behaviors.lambda_s=0.5", "--set", "mission.home_radius=5"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=procs.ros_env(ros_domain))
    try:
        veh = Vehicle(ros_context, "/auv/")
        guidance, declared = [], []
        veh.node.create_subscription(GuidanceCommand, "/cpt/guidance", guidance.append, RELIABLE)
        veh.node.create_subscription(PointStamped, "/cpt/declared_source", declared.append, LATCHED)
        t0 = time.monotonic()
        while veh.odom.get_subscription_count() < 5 or veh.conc.get_subscription_count() < 4:
            assert time.monotonic() - t0 < 60, launcher.stderr.read() if launcher.poll() is not None else "slow"
            veh.spin(0.1)
        # plume contacts at six points around P = (20, 0): 0.3 s in the plume, then 0.8 s out (> lambda)
        pts = [(19.0, -0.5), (20.5, 0.5), (21.0, -0.2), (19.5, 0.8), (20.2, -0.8), (20.8, 0.1)]
        for x, y in pts + pts[:2]:
            for k in range(11):
                veh.publish(x, y, math.pi, 2.0, 0.0, 1e6 if k < 3 else 0.0)
                veh.spin(0.1)
            if declared:
                break
        t1 = time.monotonic()
        while not declared and time.monotonic() - t1 < 10:
            veh.publish(21.0, 0.0, math.pi, 2.0, 0.0, 0.0)
            veh.spin(0.1)
        assert declared, "no declaration from the LCDPs"
        d = declared[-1].point
        mx, my = sum(p[0] for p in pts) / 6, sum(p[1] for p in pts) / 6
        assert math.hypot(d.x - mx, d.y - my) < 1.0
        assert any(g.active and g.behavior in ("maintain_plume", "reacquire_plume", "find_plume") for g in guidance)
        # the Declare-Source layer now drives home; arrive there and the mission completes
        for _ in range(30):
            veh.publish(80.0, -30.0, 0.0, 2.0, 0.0, 0.0)
            veh.spin(0.1)
        assert any(g.behavior == "declare_source" for g in guidance)
        out, err = launcher.communicate(timeout=60)
    finally:
        if launcher.poll() is None:
            procs.stop(launcher)
    assert launcher.returncode == 0, err
    result = json.loads(out)
    assert result["declared"] == pytest.approx([d.x, d.y])
    assert result["lcdp_count"] >= 6 and result["t_mission_s"] is not None
