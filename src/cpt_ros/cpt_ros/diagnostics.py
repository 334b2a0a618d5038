"""Diagnostics: counters and a status line on ``diagnostics`` once per wall second."""

from __future__ import annotations

from collections import Counter

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from cpt_ros import topics
from cpt_ros.qos import RELIABLE

#: at most this many counter keys per node: keys are reasons (a fixed set), never values, and a new key
#: past the limit is counted under OVERFLOW, so a message can never grow without bound
MAX_KEYS = 64
OVERFLOW = "other (diagnostics key limit reached)"


class Diagnostics:
    """Counters and a status line published on ``diagnostics`` once per wall second."""

    def __init__(self, node: Node, name: str | None = None, period: float = 1.0):
        self.node = node
        self.name = name or node.get_fully_qualified_name()
        self.counts: Counter[str] = Counter()
        self.values: dict[str, str] = {}
        self.level = DiagnosticStatus.OK
        self.message = "ok"
        self._pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, RELIABLE)
        self._timer = node.create_timer(period, self.publish, clock=rclpy.clock.Clock())

    def count(self, key: str, n: int = 1) -> None:
        if key not in self.counts and len(self.counts) >= MAX_KEYS:
            key = OVERFLOW
        self.counts[key] += n

    def status(self, level: int, message: str) -> None:
        self.level, self.message = level, message

    def publish(self) -> None:
        self._pub.publish(self.array())

    def array(self) -> DiagnosticArray:
        """The DiagnosticArray: one status, the counters (reasons -> counts) sorted, then the values."""
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        st = DiagnosticStatus(level=bytes([self.level]) if isinstance(self.level, int) else self.level,
                              name=self.name, message=self.message, hardware_id="cpt")
        st.values = [KeyValue(key=k, value=str(v)) for k, v in sorted(self.counts.items())]
        st.values += [KeyValue(key=k, value=v) for k, v in sorted(self.values.items())]
        msg.status = [st]
        return msg
