"""`cpt record BAG.mcap [TOPIC ...]`: record a live graph to a rosbag2-compatible MCAP bag."""

from __future__ import annotations

import os
import time

from cpt_bringup.cli._common import DOMAIN, SECONDS, number
from cpt_mission.errors import CptError

COMMAND = "record"
HELP = "record topics of a running graph to BAG.mcap (like `ros2 bag record`)"
DESCRIPTION = (
    "Records every topic (or the TOPICs given) to a rosbag2-compatible MCAP file: profile ros2, "
    "ros2msg schemas, cdr messages, offered_qos_profiles and topic_type_hash per topic, chunked with "
    "message indexes and Statistics. Topics are discovered every --discovery-period s. log_time is "
    "sim time (/clock) when a /clock publisher is present at start (or with --sim-time). Ctrl-C or "
    "SIGTERM closes the file properly; after a kill -9 at most the last --chunk-interval s are lost."
)


def add_arguments(p):
    p.add_argument("bag", metavar="BAG.mcap", help="output file")
    p.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record (default: all)")
    p.add_argument("--duration", type=SECONDS, metavar="S", help="stop after S seconds of wall time")
    p.add_argument("--domain", type=DOMAIN, metavar="N", help="ROS_DOMAIN_ID to record from (default: environment)")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--sim-time", dest="clock", action="store_const", const="sim",
                       help="log_time from /clock (use_sim_time)")
    clock.add_argument("--wall-time", dest="clock", action="store_const", const="wall",
                       help="log_time from the system clock")
    p.set_defaults(clock="auto")
    p.add_argument("--exclude", nargs="*", default=[], metavar="TOPIC", help="topics never recorded")
    p.add_argument("--scenario", metavar="NAME|FILE",
                   help="scenario to store in the bag (metadata 'cpt_scenario') for cpt declare-offline")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="scenario override stored with --scenario")
    p.add_argument("--chunk-interval", type=number(0.0, 1e6, unit="s"), default=1.0, metavar="S",
                   help="close a chunk at least every S s (crash-loss bound, default 1)")
    p.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd")
    p.add_argument("--discovery-period", type=number(0.01, 1e6, unit="s"), default=0.5, metavar="S")
    p.add_argument("--force", action="store_true", help="overwrite an existing BAG.mcap")


def _sim_time_present(context, wait: float = 0.6) -> bool:
    import rclpy

    probe = rclpy.create_node("cpt_record_probe", context=context)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < wait:
            if probe.count_publishers("/clock") > 0:
                return True
            time.sleep(0.05)
        return False
    finally:
        probe.destroy_node()


def run(args) -> int:
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from cpt_bag.errors import BagError
    from cpt_bringup.cli._common import output_file

    path = output_file("BAG", args.bag, (".mcap",))
    if path.exists() and not args.force:
        raise CptError(f"{path} exists; pass --force to overwrite it")
    scenario_yaml = ""
    if args.scenario or args.sets:
        import yaml

        from cpt_mission.scenario import ScenarioError, load_scenario

        try:
            scenario_yaml = yaml.safe_dump(load_scenario(args.scenario, args.sets), sort_keys=False)
        except ScenarioError as exc:
            raise CptError(str(exc)) from None
    if args.domain is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain)

    from cpt_bringup.nodes.recorder_node import RecorderNode, spin_until_signal
    from cpt_bringup.progress import Progress
    from cpt_ros.node import ros_session

    with ros_session(signal_handler_options=SignalHandlerOptions.NO) as nodes:
        t0 = time.monotonic()
        sim = args.clock == "sim" or (args.clock == "auto" and _sim_time_present(None))
        overrides = [Parameter("bag", value=str(path)), Parameter("use_sim_time", value=sim),
                     Parameter("chunk_interval", value=float(args.chunk_interval)),
                     Parameter("compression", value=args.compression),
                     Parameter("discovery_period", value=float(args.discovery_period)),
                     Parameter("scenario_yaml", value=scenario_yaml)]
        if args.topics:
            overrides.append(Parameter("topics", value=list(args.topics)))
        if args.exclude:
            overrides.append(Parameter("exclude", value=list(args.exclude)))
        try:
            node = RecorderNode(parameter_overrides=overrides)
        except BagError as exc:
            raise CptError(str(exc)) from None
        nodes.append(node)
        try:
            remaining = None if args.duration is None else max(0.0, args.duration - (time.monotonic() - t0))
            progress = Progress(f"recording {path.name}", unit="s" if remaining else "msgs")
            if remaining:  # a known end: how far, and the ETA
                spin_until_signal(node, remaining, lambda el: progress(min(el, remaining), remaining))
            else:
                spin_until_signal(node, None, lambda el: progress(node.recorder.received))
            progress.close()
        finally:
            node.close()  # the bag is complete before the node goes
            n, topics = node.writer.message_count, len(node.writer.topics)
    print(f"recorded {n} messages on {topics} topics to {path}")
    return 0
