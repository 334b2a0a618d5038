"""`cpt view`: a Foxglove WebSocket server attached to a running graph (a launch, a vehicle, a replay)."""

from __future__ import annotations

import os

from cpt_bringup.cli._common import DOMAIN, SECONDS, number
from cpt_mission.errors import CptError

COMMAND = "view"
HELP = "serve a running graph's topics to Foxglove over its WebSocket protocol (like foxglove_bridge)"
DESCRIPTION = (
    "Starts a Foxglove WebSocket server (foxglove-sdk) on --host:--port that advertises every topic of "
    "the ROS graph on --domain as a channel (cdr messages, ros2msg schemas) and forwards a topic while a "
    "Foxglove client subscribes to it, read-only. Attach it to `cpt launch`, a vehicle or `cpt replay`; "
    "open ws://HOST:PORT in Foxglove (Open connection -> Foxglove WebSocket) with the layout "
    "docs/foxglove/cpt.json. Listens on 127.0.0.1 unless --host says otherwise. Ctrl-C stops it."
)


def add_arguments(p):
    from cpt_bringup.foxglove import DEFAULT_HOST, DEFAULT_MAX_RATE, DEFAULT_PORT

    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"TCP port (default {DEFAULT_PORT}; 0 = any free)")
    p.add_argument("--host", default=DEFAULT_HOST, metavar="ADDR",
                   help="address to listen on (default 127.0.0.1: this host only)")
    p.add_argument("--domain", type=DOMAIN, metavar="N", help="ROS_DOMAIN_ID of the graph (default: environment)")
    p.add_argument("--namespace", default="", metavar="NAME", help="serve only topics under /NAME")
    p.add_argument("--exclude", nargs="*", default=[], metavar="TOPIC", help="topics never served")
    p.add_argument("--max-rate", type=number(0.0, 1e6, unit="Hz"), default=DEFAULT_MAX_RATE, metavar="HZ",
                   help=f"a stream goes to the clients at most HZ times per wall second (default {DEFAULT_MAX_RATE:g}; "
                        "latched topics: every message; 0 = every message)")
    p.add_argument("--wall-time", action="store_true",
                   help="log_time from the system clock even when the graph publishes /clock")
    p.add_argument("--duration", type=SECONDS, metavar="S", help="stop after S s of wall time")
    p.add_argument("--viz", action="store_true",
                   help="also run a cpt_viz_node (tf, markers) for a graph that has none, e.g. the replay of a "
                        "bag recorded without them")


def run(args) -> int:
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from cpt_bringup.foxglove import check_port

    check_port(args.host, args.port, "--port")
    if args.domain is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    # a --host beyond this machine: the bridge node logs the one-line warning

    from cpt_bringup.cli.record import _sim_time_present
    from cpt_bringup.nodes.foxglove_bridge_node import FoxgloveBridgeNode
    from cpt_bringup.nodes.recorder_node import spin_until_signal
    from cpt_ros.node import ros_session

    viz = None
    try:
        with ros_session(signal_handler_options=SignalHandlerOptions.NO) as nodes:
            sim = not args.wall_time and _sim_time_present(None)
            if args.viz:
                import subprocess

                from cpt_bringup import procs

                ns = ["-r", f"__ns:=/{args.namespace.strip('/')}"] if args.namespace.strip("/") else []
                viz = subprocess.Popen([procs.executable("cpt_viz_node"), "--ros-args", "-p",
                                        f"use_sim_time:={'true' if sim else 'false'}", *ns],
                                       env=procs.ros_env(None), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                       start_new_session=True)
            overrides = [Parameter("host", value=args.host), Parameter("port", value=int(args.port)),
                         Parameter("namespace_filter", value=args.namespace), Parameter("use_sim_time", value=sim),
                         Parameter("max_rate", value=float(args.max_rate))]
            if args.exclude:
                overrides.append(Parameter("exclude", value=list(args.exclude)))
            try:
                node = FoxgloveBridgeNode(parameter_overrides=overrides)
            except SystemExit as exc:
                raise CptError(str(exc.code).split(": ", 1)[-1]) from None
            nodes.append(node)
            domain = os.environ.get("ROS_DOMAIN_ID", "0")
            print(f"serving ROS_DOMAIN_ID={domain} on ws://{args.host}:{node.bridge.port} "
                  f"({'sim' if sim else 'wall'} time); Foxglove: Open connection -> Foxglove WebSocket, layout "
                  "docs/foxglove/cpt.json; Ctrl-C stops", flush=True)
            spin_until_signal(node, args.duration)
            print(f"served {node.bridge.sent} messages on {len(node.bridge.channels)} channels "
                  f"({node.bridge.throttled} above --max-rate not sent)")
    finally:
        if viz is not None:
            procs.stop(viz)
    return 0
