"""cpt_relay_node: relay one topic to another without deserialising (like topic_tools relay).

Used to bridge a real vehicle's topic names to cpt's (or vice versa) and by `cpt doctor` to
prove a two-process exchange. Topics are the relative names ``in`` and ``out``: remap them
with ``--ros-args -r in:=/auv/fluorometer -r out:=/sensors/fluorometer``.
"""

from __future__ import annotations

import sys

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from cpt_bag.msgtypes import get_message_class
from cpt_ros.node import run_node


class RelayNode(Node):
    def __init__(self):
        super().__init__("cpt_relay")
        type_name = self.declare_parameter(
            "message_type",
            "std_msgs/msg/String",
            ParameterDescriptor(description="Type of the relayed topic, pkg/msg/Type."),
        ).value
        depth = self.declare_parameter(
            "depth", 10, ParameterDescriptor(description="History depth of both QoS profiles (messages).")
        ).value
        try:
            msg_class = get_message_class(type_name)
        except ValueError as exc:
            raise SystemExit(f"cpt_relay_node: error: {exc}") from None
        qos = QoSProfile(depth=int(depth), reliability=ReliabilityPolicy.RELIABLE)
        self.count = 0
        self._pub = self.create_publisher(msg_class, "out", qos)
        self._sub = self.create_subscription(msg_class, "in", self._on_message, qos, raw=True)
        self.get_logger().info(
            f"relaying {type_name}: {self._sub.topic_name} -> {self._pub.topic_name}"
        )

    def _on_message(self, data: bytes) -> None:
        self._pub.publish(data)
        self.count += 1


def main(args=None) -> int:
    """Runs as every cpt node does (``cpt_ros.node.run_node``): one-line errors, exit 0 on SIGINT/SIGTERM."""
    return run_node(RelayNode, args)


if __name__ == "__main__":
    sys.exit(main())
