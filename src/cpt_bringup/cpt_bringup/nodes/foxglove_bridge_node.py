"""cpt_foxglove_bridge_node: serve the graph's topics over the Foxglove WebSocket protocol (like foxglove_bridge).

A thin rclpy wrapper over ``cpt_bringup.foxglove.bridge``: parameters, a one-line exit 2 when the
port is taken, a warning when it listens beyond this host. ``cpt launch --foxglove`` starts it in
the graph; ``cpt view`` runs it in the foreground against any running graph or replay.
"""

from __future__ import annotations

import sys

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from cpt_bringup.foxglove import DEFAULT_HOST, DEFAULT_MAX_RATE, DEFAULT_PORT, check_host
from cpt_bringup.foxglove.bridge import FoxgloveBridge


class FoxgloveBridgeNode(Node):
    """``now``: the bridge's time source (``FoxgloveBridge``); default the node's clock."""

    def __init__(self, now=None, **kwargs):
        super().__init__("cpt_foxglove_bridge", **kwargs)

        def param(name, default, description):
            return self.declare_parameter(name, default, ParameterDescriptor(description=description)).value

        host = str(param("host", DEFAULT_HOST, "Address to listen on (127.0.0.1: this host only)."))
        port = int(param("port", DEFAULT_PORT, "TCP port of the WebSocket server (0: any free port)."))
        namespace = str(param("namespace_filter", "", "Serve only topics under this namespace ('' = all)."))
        exclude = [t for t in param("exclude", [""], "Topics never served.") if t]
        max_rate = float(param("max_rate", DEFAULT_MAX_RATE, "Hz of wall time: a stream (volatile topic) goes to the clients "
                               "at most this often (latched topics: every message); 0 = every message."))
        if not max_rate >= 0.0:
            raise SystemExit(f"cpt_foxglove_bridge: max_rate must be >= 0 Hz, not {max_rate}")
        if (warning := check_host(host)) is not None:
            self.get_logger().warning(warning)
        try:
            self.bridge = FoxgloveBridge(self, host, port, namespace, exclude, max_rate=max_rate, now=now)
        except RuntimeError as exc:
            raise SystemExit(f"cpt_foxglove_bridge: cannot serve on {host}:{port}: "
                             f"{str(exc).split(': ', 1)[-1]}") from None
        self.get_logger().info(f"Foxglove WebSocket server on ws://{host}:{self.bridge.port}")

    def destroy_node(self):
        self.bridge.close()
        return super().destroy_node()


def _paced(node: FoxgloveBridgeNode, executor) -> int:
    from cpt_ros.node import spin_paced

    spin_paced(executor, node.bridge.min_gap_ns and 1e9 / node.bridge.min_gap_ns)
    return 0


def main(args=None) -> int:
    from cpt_ros.node import run_node

    return run_node(FoxgloveBridgeNode, args, body=_paced)


if __name__ == "__main__":
    sys.exit(main())
