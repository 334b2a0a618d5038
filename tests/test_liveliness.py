"""DDS liveliness as the lockstep gates see it (``cpt_ros.liveliness``), across processes."""

from __future__ import annotations

import os
import signal
import sys
import time

from rclpy.event_handler import QoSSubscriptionEventType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from cpt_ros.liveliness import Liveliness
from cpt_ros.node import lean_for_lockstep
from cpt_ros.qos import COMMANDS, LIVELINESS_LEASE_S
from cpt_ros.waits import wait_until

#: a writer that never publishes: only its participant's automatic liveliness speaks for it
WRITER = """
import rclpy
from std_msgs.msg import String
from cpt_ros import discovery
from cpt_ros.qos import COMMANDS
discovery.init()
node = rclpy.create_node("silent_writer")
node.create_publisher(String, "cmd/x", COMMANDS)
while True:
    rclpy.spin_once(node, timeout_sec=1.0)
"""


def test_a_lean_lockstep_reader_follows_a_silent_writers_liveliness(ros_context, spawn):
    """A writer that has not published yet is alive as soon as it is matched; the DDS assertion
    takes over within a few seconds and survives ``lean_for_lockstep`` (which drops every other QoS
    event handler); a SIGSTOPped writer is dead within the lease."""
    child = spawn([sys.executable, "-c", WRITER])
    node = Node("live_reader", context=ros_context)
    node.lockstep = True
    live = Liveliness()
    sub = live.subscribe(node, "x", String, "cmd/x", lambda _m: None, COMMANDS)
    assert not live.alive("x")  # nothing matched yet
    lean_for_lockstep(node)
    assert [h.event_type for h in sub.event_handlers] == [QoSSubscriptionEventType.RCL_SUBSCRIPTION_LIVELINESS_CHANGED]
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)

    def step():
        ex.spin_once(timeout_sec=0.05)

    try:
        wait_until(lambda: sub.get_publisher_count() > 0, "the writer matched", step, procs=[child])
        assert live.alive("x")  # matched, not yet asserted: waited for, not masked
        wait_until(lambda: "x" in live._alive, "the writer's first liveliness event", step)
        assert live.alive("x")
        t0 = time.monotonic()  # before the stop: a late test process can only make the wait look longer
        os.kill(child.pid, signal.SIGSTOP)
        # the DDS verdict (alive_count 0) while the writer's endpoint still lingers in the graph (until its
        # participant's lease, ~20 s): what tells a stopped writer from a live one, in place of a bound
        wait_until(lambda: live._alive.get("x") == 0, "the stopped writer's liveliness lost", step)
        assert not live.alive("x") and sub.get_publisher_count() > 0
        # a lower bound, not a deadline: load can only lengthen it; the verdict is the lease's, not instant
        assert time.monotonic() - t0 > 0.5 * LIVELINESS_LEASE_S
    finally:
        os.kill(child.pid, signal.SIGCONT)
        ex.remove_node(node)
        node.destroy_node()


class _Sub:
    def __init__(self, n: int):
        self.n = n

    def get_publisher_count(self) -> int:
        return self.n


def test_alive_prefers_the_dds_verdict_then_the_last_message_then_the_match():
    clock = [100.0]  # s: the test's own clock, moved by hand past the lease
    live = Liveliness(lease=0.2, now=lambda: clock[0])
    live._subs["a"] = _Sub(1)
    assert live.alive("a")  # matched, never heard
    live._subs["a"] = _Sub(0)
    assert not live.alive("a")
    live.heard("a")
    assert live.alive("a")
    clock[0] += 0.19
    assert live.alive("a")  # heard within the lease
    clock[0] += 0.02
    assert not live.alive("a")  # heard once, silent past the lease: the match no longer counts
    live._alive["a"] = 1
    assert live.alive("a")
    live._alive["a"] = 0
    live._subs["a"] = _Sub(1)
    assert not live.alive("a")  # DDS says dead although the endpoint lingers in the graph
    assert not live.alive("never-subscribed")
