"""Matched before it speaks (``cpt_ros.matched``): a node reports its own endpoints' matches, names a
pair that cannot match with its QoS policy, and the launcher's start-up wait says so in one line."""

from __future__ import annotations

import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from cpt_bringup.graph import Observer, _wait_up
from cpt_mission.errors import CptError
from cpt_ros.matched import ReadyReport, format_table, parse_table

VOLATILE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class _NoProcesses:
    """What ``_wait_up`` asks of a graph besides the observer: no process of it has died."""

    def dead(self) -> list[str]:
        return []


def _spin_until(ex, cond, what: str, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < end, f"{what} within {timeout:g} s"
        ex.spin_once(timeout_sec=0.05)


def test_the_table_round_trips_and_a_bad_entry_is_named():
    table = {"nav/odom": (1, 5), "cpt/guidance": (1, 2)}
    assert parse_table(format_table(table)) == table
    assert parse_table([""]) == {}
    with pytest.raises(ValueError, match="'nav/odom=5' is not TOPIC=WRITERS:READERS"):
        parse_table(["nav/odom=5"])


@pytest.mark.parametrize("reader_qos, matches", [(VOLATILE, True), (LATCHED, False)], ids=["compatible", "wrong_qos"])
def test_a_reader_reports_its_match_or_names_the_qos_that_prevents_it(reader_qos, matches, ros_context, ros_domain):
    """A reader expecting one writer: matched, its report empties and the launcher's wait returns; on
    a QoS its writer cannot serve (transient_local from a volatile writer), the report and the
    launcher's line name the peer and the policy, and the launcher gives up (exit 1)."""
    writer = Node("matched_writer", context=ros_context)
    writer.create_publisher(String, "matched/t", VOLATILE)
    reader = Node("matched_reader", context=ros_context)
    reader.create_subscription(String, "matched/t", lambda _m: None, reader_qos)
    report = ReadyReport(reader, {"matched/t": (1, 1)})
    obs = Observer(ros_domain)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(reader)
    try:
        if matches:
            _spin_until(ex, lambda: report.ready, "the reader matched its writer")
            _spin_until(obs.executor, lambda: obs.ready.ready("/matched_reader") and not obs.missing(
                ["matched_reader"], {}), "the launcher got the report")
            assert _wait_up(_NoProcesses(), obs, ["matched_reader"], {}, 0.0, ros_domain) >= 0.0
        else:
            _spin_until(ex, lambda: "incompatible QoS" in " ".join(report.last or []),
                        "the reader discovered its writer's QoS")
            assert report.last == ["/matched/t: 0/1 writers matched (incompatible QoS with /matched_writer: "
                                   "ERROR: Volatile publisher and transient local subscription)"], report.last
            _spin_until(obs.executor, lambda: obs.ready.of("/matched_reader") == report.last and not obs.missing(
                ["matched_reader"], {}), "the launcher got the report")
            with pytest.raises(CptError) as err:
                _wait_up(_NoProcesses(), obs, ["matched_reader"], {}, 0.0, ros_domain)
            assert err.value.code == 1
            assert str(err.value) == (f"graph discovered but not matched after 0 s on domain {ros_domain}: "
                                      f"matched_reader: {report.last[0]}")
    finally:
        ex.remove_node(reader)
        obs.node.destroy_node()  # its participant stays to the run's end (tests/conftest.py: _SessionRos)
