"""Live injection into a lockstep graph: future stamps, floods, negative speeds, bad quaternions.

While `cpt launch` runs a lockstep mission, a hostile publisher on the same domain injects every
failure mode of issue 19 into the graph's own topics. Each injected message is one the nodes must
reject (so a lockstep mission must not change at all): the result must equal the in-process
runner's (`cpt mission --json`, same seed), every node must survive, and the rejections must be
counted by reason in /diagnostics. With a flood on top, a loaded machine may starve a node past the
arbiter's lockstep guard: then the launcher must exit 1 and say so (``degraded_ticks``).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy import create_node
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from cpt_bringup import procs
from cpt_interfaces.msg import Concentration, GuidanceCommand
from cpt_ros.qos import COMMANDS
from cpt_ros.waits import DiagnosticsLog, wait_until
from cpt_ros.wire import ns_to_stamp, quaternion_from_yaw

pytestmark = pytest.mark.graph
CPT = [sys.executable, "-m", "cpt_bringup.cli.main"]
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)  # matches the lockstep (reliable) readers
SEED = 2
FLOOD = 2  # per round: ~200 messages/s (500/s passed at load 12 and masked 3 ticks at load 15 on 2 cores)
S = 1_000_000_000
#: node -> the rejections of every round it must count
REJECTED = {
    "cpt_arbiter": ["rejected cpt/cmd/find_plume: negative speed", "rejected cpt/cmd/maintain_plume: speed above the maximum",
                    "rejected cpt/cmd/maintain_plume: stamp ahead of the simulator's clock",
                    "rejected nav/odom: orientation not a unit quaternion"],
    "cpt_find_plume": ["rejected nav/odom: stamp ahead of the clock", "rejected sensors/current: stamp ahead of the clock"],
    "cpt_sim": ["rejected cpt/guidance: stamped ahead of the simulator's clock"],
}


def _stamp(msg, ns: int) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = ns_to_stamp(ns)


class Injector:
    """Publishes garbage stamped relative to the simulator's current tick (from /clock)."""

    def __init__(self, ctx):
        self.node = create_node("cpt_fuzz_injector", context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.tick = None
        # depth 1: the newest tick, never a backlog of old ones read one per spin (a lockstep simulator
        # runs ~45x real time, so a 100-deep queue put the injector's stamps up to 10 s of sim time behind)
        self.node.create_subscription(Clock, "/clock", self._on_clock,
                                      QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.diag = DiagnosticsLog()
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diag, QOS)
        pub = self.node.create_publisher
        self.odom = pub(Odometry, "/nav/odom", QOS)
        self.cur = pub(TwistStamped, "/sensors/current", QOS)
        self.conc = pub(Concentration, "/sensors/fluorometer", QOS)
        # the lockstep chain's profile (a writer without the liveliness lease does not match its readers)
        self.cmd = {n: pub(GuidanceCommand, f"/cpt/cmd/{n}", COMMANDS) for n in ("find_plume", "maintain_plume")}
        self.guidance = pub(GuidanceCommand, "/cpt/guidance", COMMANDS)
        self.sent = 0

    def _on_clock(self, msg) -> None:
        self.tick = msg.clock.sec * S + msg.clock.nanosec

    def odometry(self, ns: int, q=None) -> None:
        o = Odometry()
        _stamp(o, ns)
        o.header.frame_id, o.child_frame_id = "map", "base_link"
        o.pose.pose.position.x, o.pose.pose.position.y = 5.0, 5.0
        o.pose.pose.orientation.x, o.pose.pose.orientation.y, o.pose.pose.orientation.z, o.pose.pose.orientation.w = (
            q or quaternion_from_yaw(1.0))
        self.odom.publish(o)

    def command(self, layer: str, ns: int, heading: float, speed: float) -> None:
        m = GuidanceCommand(behavior=layer, active=True, heading=heading, speed=speed)
        _stamp(m, ns)
        self.cmd[layer].publish(m)

    def round(self, k: int, flood: int) -> None:
        """One round of every failure mode, around the current tick."""
        t = self.tick
        self.odometry(t + 1000 * S)  # far future: used to end the mission (issue 19)
        self.odometry(t + 5 * S)  # beyond the skew bound
        self.odometry(t, q=(0.0, 0.0, 1e200, 1e200))  # finite but not a rotation: yaw NaN before
        c = TwistStamped()
        _stamp(c, t + 30 * S)
        c.twist.linear.x = 9.0
        self.cur.publish(c)
        self.command("find_plume", t, 1.0, -5.0)  # a finite negative speed reached cpt/guidance before
        self.command("find_plume", t, math.nan, 2.0)
        self.command("maintain_plume", t, 0.0, 1e6)  # above the declared range
        self.command("maintain_plume", t + 1000 * S, 0.5, 2.0)  # valid values, future stamp
        g = GuidanceCommand(behavior="find_plume", active=True, heading=2.0, speed=0.0)
        _stamp(g, t + 1000 * S)  # would let the simulator advance without waiting, at speed 0
        self.guidance.publish(g)
        for j in range(flood):  # the NaN flood (each message with values no other had)
            m = Concentration(concentration=math.nan if j % 2 else -math.inf, variance=float(k * 20 + j))
            _stamp(m, t)
            self.conc.publish(m)
        self.sent += 9 + flood

    def step(self) -> None:
        self.ex.spin_once(timeout_sec=0.002)

    def spin(self, seconds: float) -> None:
        """Spin for ``seconds``: the injection's pace, never a wait for something."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.step()


@pytest.mark.parametrize("flood", [0, FLOOD])
def test_a_lockstep_mission_under_injection_equals_the_runner(flood, ros_context, ros_domain, tmp_path):
    """``flood``: NaN fluorometer messages per round (~100 rounds/s) on top of the other injections."""
    env = procs.ros_env(ros_domain)
    mission = subprocess.run(CPT + ["mission", "--seed", str(SEED), "--json"], capture_output=True, text=True,
                             timeout=240, env=env)
    assert mission.returncode == 0, mission.stderr
    run = tmp_path / "run"
    launch = subprocess.Popen(CPT + ["launch", "--seed", str(SEED), "--json", "--domain", str(ros_domain),
                                     "--run-dir", str(run), "--timeout", "400", "--no-viz"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    inj = Injector(ros_context)
    try:
        # the mission has started: inject while it runs
        wait_until(lambda: inj.tick is not None, "/clock from the simulator", inj.step, deadline_s=120, procs=[launch])
        k = 0
        while launch.poll() is None and k < 400:
            inj.round(k, flood)
            inj.spin(0.01)
            k += 1
        # each node's next diagnostics, carrying every rejection asserted below, while the graph still runs
        # (a mission that ended first sends none: the assertions below then say what is missing)
        sent = {n: inj.diag.messages(n) for n in REJECTED}
        wait_until(lambda: launch.poll() is not None or all(
            inj.diag.messages(n) > sent[n] and inj.diag.reached(n, dict.fromkeys(keys, 1))
            for n, keys in REJECTED.items()), "the diagnostics counting the injections", inj.step,
            detail=lambda: {n: inj.diag.of(n) for n in REJECTED})
        out, err = launch.communicate(timeout=400)
    finally:
        if launch.poll() is None:
            procs.stop(launch)
    assert inj.sent > 1000, f"injected only {inj.sent} messages (the mission ended first)"
    a, b = json.loads(mission.stdout), json.loads(out)
    if flood and launch.returncode == 1:
        # a flood can starve a node of CPU past lockstep_guard on a loaded machine (docs/vehicle.md, "9. Bad input");
        # then the mission is not the runner's, and the launcher must say so, never exit 0 with it
        assert b.get("degraded_ticks", 0) > 0 and "silent inputs masked" in err, err[-3000:]
        assert "dead_nodes" not in b, b["dead_nodes"]
    else:
        assert launch.returncode == 0, err[-3000:]
        for key in ("outcome", "t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "seed"):
            assert a[key] == b[key], (key, a[key], b[key])
        assert a["declared"] is not None and math.dist(a["declared"], b["declared"]) <= 1e-9
    for n, keys in REJECTED.items():
        d = inj.diag.of(n)
        for key in keys:
            assert int(d.get(key, 0)) > 0, (n, key, d)
    fp = inj.diag.of("cpt_find_plume")
    if flood:
        assert int(fp.get("rejected sensors/fluorometer: non-finite concentration", 0)) > 0, fp
    # Not asserted: that find_plume counted no "stamp went backwards". Every stamp above is relative to the
    # injector's newest /clock, which a starved injector holds seconds of sim time after the simulator has
    # moved on (t + 5 s then arrives behind the node's tick: 4 such counts in a run at load 12); the real
    # stream is checked by the mission's equality with the runner above, and a lockstep tick is adopted
    # only when all three inputs share a stamp with usable values, which no injected set has.
