"""Issue 19's failure modes, one node at a time: a future stamp, a negative speed, a bad quaternion."""

from __future__ import annotations

import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy import create_node
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from cpt_bringup import procs
from cpt_interfaces.msg import GuidanceCommand
from cpt_ros.matched import ReadyLog, expect_argv
from cpt_ros.qos import COMMANDS
from cpt_ros.waits import DiagnosticsLog, wait_until
from cpt_ros.wire import ns_to_stamp, quaternion_from_yaw

pytestmark = pytest.mark.graph
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
S = 1_000_000_000


class Probe:
    def __init__(self, ctx):
        self.node = create_node("hardening_probe", context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.guidance: list[GuidanceCommand] = []
        self.diag = DiagnosticsLog()
        self.guidance_sub = self.node.create_subscription(GuidanceCommand, "/cpt/guidance", self.guidance.append, QOS)
        self.diag_sub = self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diag, QOS)
        self.clock = self.node.create_publisher(Clock, "/clock", QOS)
        self.odom = self.node.create_publisher(Odometry, "/nav/odom", QOS)
        self.cmd = self.node.create_publisher(GuidanceCommand, "/cpt/cmd/find_plume", COMMANDS)
        self.ready = ReadyLog.subscribe(self.node)

    def step(self) -> None:
        self.ex.spin_once(timeout_sec=0.01)

    def spin(self, seconds: float) -> None:
        """Spin for ``seconds``: the pace of a sensor stream, never a wait for something."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.step()

    def matched(self, proc, pubs, subs, node: str | None = None) -> None:
        """Wait until the probe's publishers ``pubs`` and subscriptions ``subs`` have matched the node's
        and, given the ``node`` (started with ``expect_argv``), until it says its readers have matched
        the probe's writers: a test that sends one message, not a stream, needs both."""
        wait_until(lambda: all(pub.get_subscription_count() > 0 for pub in pubs)
                   and all(sub.get_publisher_count() > 0 for sub in subs),
                   "the node's endpoints matched the probe's", self.step, procs=[proc])
        if node is not None:
            self.ready.wait(node, self.step, procs=[proc])

    def tick(self, ns: int, yaw: float = 0.5) -> None:
        c = Clock()
        c.clock.sec, c.clock.nanosec = ns_to_stamp(ns)
        self.clock.publish(c)
        self.send_odom(ns, quaternion_from_yaw(yaw))

    def send_odom(self, ns: int, q) -> None:
        o = Odometry()
        o.header.stamp.sec, o.header.stamp.nanosec = ns_to_stamp(ns)
        (o.pose.pose.orientation.x, o.pose.pose.orientation.y, o.pose.pose.orientation.z,
         o.pose.pose.orientation.w) = q
        self.odom.publish(o)

    def command(self, ns: int, speed: float = 2.5, heading: float = 1.0) -> None:
        m = GuidanceCommand(behavior="find_plume", active=True, heading=heading, speed=speed)
        m.header.stamp.sec, m.header.stamp.nanosec = ns_to_stamp(ns)
        self.cmd.publish(m)

    def answered(self, ns: int) -> GuidanceCommand | None:
        """The guidance stamped ``ns`` received so far, if any."""
        got = [g for g in self.guidance if g.header.stamp.sec * S + g.header.stamp.nanosec == ns]
        return got[-1] if got else None

    def answer(self, ns: int) -> GuidanceCommand:
        """Wait for the guidance stamped ``ns``."""
        return wait_until(lambda: self.answered(ns), f"the guidance of tick {ns / S:.1f} s", self.step)


def test_lockstep_arbiter_takes_its_tick_only_from_the_simulators_clock(ros_context, spawn):
    """Issue 19: a future-stamped nav/odom became the arbiter's tick; it masked every behavior and sent a
    safe stop stamped in the future. Now the future stamp is rejected and the next real tick is answered
    by the behavior; a negative speed and a non-rotation quaternion are rejected and counted too."""
    p = spawn([procs.executable("cpt_arbiter_node"), "--ros-args", "-p", "inputs:=[find_plume]", "-p", "lockstep:=true",
               "-p", "reliable_sensors:=true", "-p", "lockstep_guard:=1.0",
               *expect_argv({"clock": (1, 0), "nav/odom": (1, 0), "cpt/cmd/find_plume": (1, 0),
                             "cpt/guidance": (0, 1)})])
    pr = Probe(ros_context)
    pr.matched(p, (pr.odom, pr.clock, pr.cmd), (pr.guidance_sub, pr.diag_sub), node="cpt_arbiter")
    arbiter = "cpt_arbiter"
    k = 100 * S
    pr.tick(k)
    pr.command(k)
    first = pr.answer(k)
    assert first.behavior == "find_plume" and first.speed == 2.5
    future = k + 1000 * S
    pr.send_odom(future, quaternion_from_yaw(0.5))  # the future stamp
    # before, the future stamp became a tick, forced through as a safe stop after lockstep_guard: now
    # it is rejected, and that counter (not a wait past the guard) is what says it has been handled
    pr.diag.wait(arbiter, {"rejected nav/odom: stamp ahead of the simulator's clock": 1}, pr.step)
    assert pr.answered(future) is None
    for j in range(1, 6):
        tk = k + j * S // 10
        pr.tick(tk, yaw=0.5)
        pr.command(tk, speed=-5.0)  # rejected: never reaches cpt/guidance
        pr.send_odom(tk, (0.0, 0.0, 1e200, 1e200))  # rejected before the gate: not a rotation
        pr.command(tk + 30 * S)  # far ahead of the clock: rejected, never held
        pr.command(tk)
        got = pr.answer(tk)
        assert got is not None and got.behavior == "find_plume" and got.speed == 2.5, (j, got)
    assert all(g.speed >= 0.0 for g in pr.guidance)
    assert pr.answered(future) is None  # five real ticks later, still never a tick of its own
    d = pr.diag.wait(arbiter, {"rejected cpt/cmd/find_plume: negative speed": 5,
                               "rejected cpt/cmd/find_plume: stamp ahead of the simulator's clock": 5,
                               "rejected nav/odom: orientation not a unit quaternion": 5}, pr.step)
    assert int(d["rejected nav/odom: stamp ahead of the simulator's clock"]) == 1, d
    assert int(d["rejected cpt/cmd/find_plume: negative speed"]) == 5, d
    assert int(d["rejected cpt/cmd/find_plume: stamp ahead of the simulator's clock"]) == 5, d
    assert int(d["rejected nav/odom: orientation not a unit quaternion"]) == 5, d
    assert "inputs masked as silent" not in d, d


def test_a_future_stamped_odometry_message_does_not_end_a_free_running_behavior(ros_context, spawn):
    """Issue 19: after one nav/odom stamped 1000 s ahead, a behavior rejected every real message as
    'stamp went backwards' for the rest of the run. Now it is rejected and counted; real data flows on."""
    from cpt_mission.layers import by_name

    p = spawn([procs.executable(by_name("find_plume").executable), "--ros-args", "-p", "reliable_sensors:=true"])
    pr = Probe(ros_context)
    from geometry_msgs.msg import TwistStamped

    from cpt_interfaces.msg import Concentration
    cur = pr.node.create_publisher(TwistStamped, "/sensors/current", QOS)
    conc = pr.node.create_publisher(Concentration, "/sensors/fluorometer", QOS)
    cmds: list[GuidanceCommand] = []
    cmd_sub = pr.node.create_subscription(GuidanceCommand, "/cpt/cmd/find_plume", cmds.append, QOS)
    pr.matched(p, (cur, conc, pr.odom), (cmd_sub, pr.diag_sub))

    def good(ns=None):
        ns = ns or pr.node.get_clock().now().nanoseconds
        pr.send_odom(ns, quaternion_from_yaw(0.0))
        c = TwistStamped()
        c.header.stamp.sec, c.header.stamp.nanosec = ns_to_stamp(ns)
        c.twist.linear.x = 2.0
        cur.publish(c)
        m = Concentration(concentration=0.0)
        m.header.stamp.sec, m.header.stamp.nanosec = ns_to_stamp(ns)
        conc.publish(m)

    def stream() -> None:  # good data at 10 Hz
        good()
        pr.spin(0.1)

    # the streams are in once Find-Plume bids on them (before, its ticks are inactive: no samples yet)
    wait_until(lambda: any(c.active for c in cmds), "an active Find-Plume command on good data", stream, procs=[p])
    pr.send_odom(pr.node.get_clock().now().nanoseconds + 1000 * S, quaternion_from_yaw(0.0))
    n_bad = len(cmds)
    for _ in range(20):
        stream()
    wait_until(lambda: sum(c.active for c in cmds[n_bad:]) >= 10, "Find-Plume bidding after the future stamp",
               pr.step, procs=[p])
    assert p.poll() is None
    # the diagnostics of a tick no earlier than the last bid received: every good sample before it counted
    n_active = sum(c.active for c in cmds)
    d = pr.diag.wait("cpt_find_plume", {"rejected nav/odom: stamp ahead of the clock": 1, "active ticks": n_active},
                     pr.step)
    assert int(d.get("rejected nav/odom: stamp ahead of the clock", 0)) == 1, d
    assert not any("backwards" in key for key in d), d
