"""Nodes on their own: bad input is rejected and counted, and the graph runs on a real vehicle's topics."""

from __future__ import annotations

import json
import math
import signal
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

from cpt_bringup import procs
from cpt_interfaces.msg import Concentration, GuidanceCommand
from cpt_mission.layers import LAYERS, by_name
from cpt_ros.waits import DiagnosticsLog, Lines, wait_until
from cpt_ros.wire import quaternion_from_yaw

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

    def step(self):
        self.ex.spin_once(timeout_sec=0.01)

    def spin(self, seconds):
        """Spin for ``seconds``: the pace of the sensor streams, never a wait for something."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.step()


@pytest.mark.parametrize("layer", [la.name for la in LAYERS])
def test_bad_sensor_messages_are_rejected_counted_and_survived(layer, ros_context, spawn):
    """Every layer node (the registry's): NaN/inf, a NaN pose and stamps going backwards are rejected and
    counted by reason (finite readings below zero are valid, counted); the node keeps answering every
    tick, never a traceback."""
    la = by_name(layer)  # the node's name tells the generic node (a plugin layer's) which layer it runs
    p = spawn([procs.executable(la.executable), "--ros-args", "-r", f"__node:={la.node_name}", "-p",
               "reliable_sensors:=true"])
    veh = Vehicle(ros_context, "/sensors/")
    veh.odom = veh.node.create_publisher(Odometry, "/nav/odom", RELIABLE)
    cmds, diags = [], DiagnosticsLog()
    subs = [veh.node.create_subscription(GuidanceCommand, f"/cpt/cmd/{layer}", cmds.append, RELIABLE),
            veh.node.create_subscription(DiagnosticArray, "/diagnostics", diags, RELIABLE)]
    wait_until(lambda: all(pub.get_subscription_count() > 0 for pub in (veh.odom, veh.cur, veh.conc))
               and all(sub.get_publisher_count() > 0 for sub in subs), f"cpt_{layer}'s endpoints matched",
               veh.step, procs=[p])
    node = f"cpt_{layer}"
    good = dict(x=50.0, y=0.0, yaw=0.0, u=2.0, v=0.0, c=0.0)

    def stream():  # good data at 10 Hz
        veh.publish(**good)
        veh.spin(0.1)

    # the streams are in once the node has stepped on them (a tick with every input fresh)
    wait_until(lambda: diags.count(node, "ticks") > 0, f"a tick of {node} on good data", stream, procs=[p])
    veh.publish(**{**good, "c": math.nan})
    veh.publish(**{**good, "c": math.inf})
    for k in range(40):  # background noise below zero (a valid reading) and garbage, each value different
        veh.publish(**{**good, "c": -0.01 * (k + 1) if k % 2 else (math.nan if k % 4 else -math.inf)})
    veh.publish(**{**good, "odom_xy": (math.nan, 0.0)})
    old = veh.now()
    old.sec -= 10
    veh.publish(**good, stamp=old)  # stamps go backwards on all three topics
    n_bad = len(cmds)
    for _ in range(15):  # good data again: the node keeps commanding
        stream()
    wait_until(lambda: len(cmds) >= n_bad + 10, "the node answering after the bad data", veh.step, procs=[p])
    wanted = {"rejected sensors/fluorometer: non-finite concentration": 2,
              "fluorometer readings below zero (used as they are)": 10, "rejected nav/odom: non-finite pose": 1}

    def counted():  # the diagnostics that count the bad data: it has all been handled by then
        c = diags.of(node)
        return c if diags.reached(node, wanted) and any("stamp went backwards" in k for k in c) else None

    counts = wait_until(counted, f"{node}'s diagnostics counting the bad data", veh.step, procs=[p],
                        detail=lambda: diags.of(node))
    assert p.poll() is None, "node died on bad input"
    assert int(counts.get("rejected sensors/fluorometer: non-finite concentration", 0)) >= 2
    assert int(counts.get("fluorometer readings below zero (used as they are)", 0)) >= 10  # valid, counted
    assert not any("negative" in k for k in counts), counts
    assert len(counts) < 30 and not any(any(ch.isdigit() for ch in k) for k in counts), counts  # reasons, not values
    assert int(counts.get("rejected nav/odom: non-finite pose", 0)) >= 1
    backwards = [k for k in counts if "stamp went backwards" in k]
    assert backwards, counts
    assert len(cmds) >= n_bad + 10, "the node stopped answering after the bad data"
    if layer == "find_plume":
        assert any(c.active for c in cmds[n_bad:]), "no active Find-Plume command after good data resumed"
    procs.stop(p)
    err = p.stderr.read()
    assert "rejected sensors/fluorometer message: non-finite concentration" in err
    assert err.count("non-finite concentration") == 1, "warnings are throttled"
    assert "Traceback" not in err


def test_no_sim_graph_runs_on_remapped_vehicle_topics_and_declares(ros_context, ros_domain, tmp_path):
    """`cpt launch --no-sim` on /auv/* topics: commands come back and six LCDPs near P declare P; home, the
    arbiter holds and (--keep-alive) the graph stays up until SIGINT. The launcher starts with SIGINT
    ignored, as a background job of a non-interactive shell does (CI, a script's `&`): it stops anyway."""
    launcher = subprocess.Popen(
        [sys.executable, "-m", "cpt_bringup.cli.main", "launch", "--no-sim", "--json", "--domain", str(ros_domain),
         "--run-dir", str(tmp_path / "run"), "--timeout", "90",
         "--remap", "/nav/odom:=/auv/odom", "--remap", "/sensors/current:=/auv/current",
         "--remap", "/sensors/fluorometer:=/auv/fluorometer",
         "--set", "behaviors.lambda_s=0.5", "--set", "mission.home_radius=5", "--keep-alive"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=procs.ros_env(ros_domain),
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    err = Lines(launcher.stderr)
    try:
        veh = Vehicle(ros_context, "/auv/")
        guidance, declared = [], []
        guidance_sub = veh.node.create_subscription(GuidanceCommand, "/cpt/guidance", guidance.append, RELIABLE)
        veh.node.create_subscription(PointStamped, "/cpt/declared_source", declared.append, LATCHED)
        wait_until(lambda: veh.odom.get_subscription_count() >= 5 and veh.conc.get_subscription_count() >= 4
                   and guidance_sub.get_publisher_count() >= 1, "the graph's readers of the vehicle matched",
                   veh.step, procs=[launcher], detail=lambda: err.text[-2000:])
        # plume contacts at six points around P = (20, 0): 0.3 s in the plume, then 0.8 s out (> lambda)
        pts = [(19.0, -0.5), (20.5, 0.5), (21.0, -0.2), (19.5, 0.8), (20.2, -0.8), (20.8, 0.1)]
        for x, y in pts + pts[:2]:
            for k in range(11):
                veh.publish(x, y, math.pi, 2.0, 0.0, 1e6 if k < 3 else 0.0)
                veh.spin(0.1)
            if declared:
                break

        def stay(x, y, yaw):  # the vehicle's streams at 10 Hz, at one pose
            veh.publish(x, y, yaw, 2.0, 0.0, 0.0)
            veh.spin(0.1)

        wait_until(lambda: declared, "a declaration from the LCDPs", lambda: stay(21.0, 0.0, math.pi), procs=[launcher])
        d = declared[-1].point
        mx, my = sum(p[0] for p in pts) / 6, sum(p[1] for p in pts) / 6
        assert math.hypot(d.x - mx, d.y - my) < 1.0
        assert any(g.active and g.behavior in ("maintain_plume", "reacquire_plume", "find_plume") for g in guidance)
        # the Declare-Source layer now drives home; arrive there and the mission completes
        def home():
            stay(80.0, -30.0, 0.0)

        wait_until(lambda: any(g.behavior == "declare_source" for g in guidance), "Declare-Source driving home",
                   home, procs=[launcher])
        # --keep-alive: complete, yet the graph stays up and holds the vehicle; the launcher's own line says
        # it has seen the completion and stays (procs: it must not leave meanwhile)
        wait_until(lambda: err.has("--keep-alive: the graph stays up") and guidance[-1].behavior == "hold",
                   "the launcher keeping the graph up after completion, the arbiter holding", home,
                   procs=[launcher], detail=lambda: (guidance[-1].behavior, err.text[-2000:]))
        assert guidance[-1].behavior == "hold" and guidance[-1].speed == 0.0
        launcher.send_signal(signal.SIGINT)
        launcher.wait(timeout=60)
        out = launcher.stdout.read()
    finally:
        if launcher.poll() is None:
            procs.stop(launcher)
    err = err.all()
    assert launcher.returncode == 0, err
    result = json.loads(out)
    assert result["declared"] == pytest.approx([d.x, d.y])
    assert result["lcdp_count"] >= 6 and result["t_mission_s"] is not None
    assert result["mission_complete"] is True and result["mission_state"] == "complete"
    assert "seed" not in result and result["outcome"] is None and result["aborted"] is None


def test_a_runtime_parameter_change_is_refused_with_a_reason(ros_context, spawn):
    """Parameters are read at start-up (frozen cores): set_parameters answers with the reason."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    spawn([procs.executable("cpt_find_plume_node"), "--ros-args", "-r", "__node:=fp_params"])
    node = create_node("param_probe", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    client = AsyncParameterClient(node, "fp_params")
    assert client.wait_for_services(timeout_sec=30.0)
    # a first service call waits for the reply path's discovery: seconds under load (two suites at once)
    fut = client.set_parameters([Parameter("speed", value=1.0)])
    ex.spin_until_future_complete(fut, timeout_sec=60.0)
    assert fut.done(), "no answer to set_parameters within 60 s"
    (res,) = fut.result().results
    assert not res.successful and "read at start-up" in res.reason
    fut = client.get_parameters(["speed"])
    ex.spin_until_future_complete(fut, timeout_sec=60.0)
    assert fut.done(), "no answer to get_parameters within 60 s"
    assert fut.result().values[0].double_value == 2.5  # unchanged: the paper's Find-Plume speed
    node.destroy_node()


def test_arbiter_locks_mask_lower_inputs_through_the_node(ros_context, spawn):
    """A lock on cpt/lock/pause (priority of declare_source) masks find_plume: safe stop; released, the
    find_plume command wins again (twist_mux semantics, timer mode on wall time)."""
    arbiter = spawn([procs.executable("cpt_arbiter_node"), "--ros-args", "-p", "inputs:=[find_plume,declare_source]",
           "-p", "timeouts:=[5.0,5.0]", "-p", "locks:=[pause]", "-p", "lock_priorities:=[1]"])
    from std_msgs.msg import Bool

    node = create_node("lock_probe", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    cmd = node.create_publisher(GuidanceCommand, "/cpt/cmd/find_plume", RELIABLE)
    lock = node.create_publisher(Bool, "/cpt/lock/pause", RELIABLE)
    odom = node.create_publisher(Odometry, "/nav/odom", RELIABLE)  # the arbiter commands nothing before navigation
    got: list[GuidanceCommand] = []
    node.create_subscription(GuidanceCommand, "/cpt/guidance", got.append, RELIABLE)

    def navigation():  # the vehicle's odometry, at every spin
        o = Odometry()
        o.header.stamp = node.get_clock().now().to_msg()
        o.pose.pose.orientation.w = 1.0
        odom.publish(o)
        ex.spin_once(timeout_sec=0.01)

    wait_until(lambda: cmd.get_subscription_count() > 0 and lock.get_subscription_count() > 0 and got,
               "the arbiter up and commanding", navigation, procs=[arbiter])

    def find_plume():  # Find-Plume's bid, every 50 ms
        m = GuidanceCommand(behavior="find_plume", active=True, heading=1.0, speed=2.5)
        m.header.stamp = node.get_clock().now().to_msg()
        cmd.publish(m)
        end = time.monotonic() + 0.05
        while time.monotonic() < end:
            navigation()

    def guidance(behavior):
        return wait_until(lambda: got[-1].behavior == behavior and got[-1], f"{behavior} on cpt/guidance", find_plume,
                          procs=[arbiter], detail=lambda: got[-1])

    guidance("find_plume")
    lock.publish(Bool(data=True))
    assert guidance("stop").speed == 0.0
    lock.publish(Bool(data=False))
    guidance("find_plume")
    node.destroy_node()
