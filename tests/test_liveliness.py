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

    def spin_until(cond, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond():
            ex.spin_once(timeout_sec=0.05)
        return cond()

    try:
        assert spin_until(lambda: sub.get_publisher_count() > 0, 30.0), "writer never matched"
        assert live.alive("x")  # matched, not yet asserted: waited for, not masked
        assert spin_until(lambda: "x" in live._alive, 3 * LIVELINESS_LEASE_S), "no liveliness event"
        assert live.alive("x")
        os.kill(child.pid, signal.SIGSTOP)
        t0 = time.monotonic()
        assert spin_until(lambda: not live.alive("x"), 3 * LIVELINESS_LEASE_S)
        assert time.monotonic() - t0 > 0.5 * LIVELINESS_LEASE_S  # the lease, not an instant verdict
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
    live = Liveliness(lease=0.2)
    live._subs["a"] = _Sub(1)
    assert live.alive("a")  # matched, never heard
    live._subs["a"] = _Sub(0)
    assert not live.alive("a")
    live.heard("a")
    assert live.alive("a")
    time.sleep(0.25)
    assert not live.alive("a")  # heard once, silent past the lease: the match no longer counts
    live._alive["a"] = 1
    assert live.alive("a")
    live._alive["a"] = 0
    live._subs["a"] = _Sub(1)
    assert not live.alive("a")  # DDS says dead although the endpoint lingers in the graph
    assert not live.alive("never-subscribed")
