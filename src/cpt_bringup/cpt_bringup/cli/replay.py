"""`cpt replay BAG.mcap [--rate R]`: republish a bag with its recorded QoS and /clock from log_time."""

from __future__ import annotations

import os
import sys

from cpt_bringup.cli._common import DOMAIN, number
from cpt_mission.errors import CptError

COMMAND = "replay"
HELP = "republish a bag (recorded QoS, /clock from log_time) so live nodes run on its time"
DESCRIPTION = (
    "Publishes every message of BAG.mcap (or --topics) in log_time order with the QoS its publishers "
    "offered when recorded, and /clock (rosgraph_msgs/Clock) from log_time, paced at --rate times real "
    "time (0 = as fast as possible, order kept). A recorded /clock is replaced by the generated one; "
    "with --no-clock no clock is generated and a recorded /clock is replayed as it was. Before the first "
    "message it waits until --wait-readers readers have matched its publishers and every reader it has "
    "discovered on a replayed topic has matched (a reader matched late would miss the first messages), "
    "at most --wait-timeout s; then it replays anyway and says what had not matched."
)


def add_arguments(p):
    p.add_argument("bag", metavar="BAG.mcap")
    p.add_argument("--rate", type=number(0.0), default=1.0, metavar="R", help="real-time factor (default 1; 0 = max)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="replay only these topics")
    p.add_argument("--domain", type=DOMAIN, metavar="N", help="ROS_DOMAIN_ID to publish on (default: environment)")
    p.add_argument("--no-clock", dest="clock", action="store_false", help="do not publish /clock")
    p.add_argument("--wait-readers", type=number(0, integer=True), default=1, metavar="N",
                   help="readers that must have matched the replayed topics before the first message (default 1; "
                        "0: start once every discovered reader has matched); e.g. a node's number of inputs")
    p.add_argument("--wait-timeout", type=number(0.0, 1e6, unit="s"), default=30.0, metavar="S",
                   help="s to wait for those matches before replaying anyway (default 30)")
    p.add_argument("--delay", type=number(0.0, 1e6, unit="s"), default=0.0, metavar="S",
                   help="extra s to wait after the matches, before the first message (default 0)")


def run(args) -> int:
    from cpt_bag.errors import BagError
    from cpt_bag.reader import BagReader

    try:
        reader = BagReader(args.bag)
    except BagError as exc:
        raise CptError(str(exc)) from None
    if reader.recovery is not None:
        if reader.message_count == 0:
            raise CptError(f"{args.bag}: truncated bag with no complete message ({reader.recovery.describe()})")
        print(f"cpt replay: warning: truncated bag: {reader.recovery.describe()}", file=sys.stderr)
    from cpt_bag.replayer import Replayer

    try:  # everything about the bag is checked before DDS starts
        Replayer.plan(reader, args.topics, args.clock)
    except BagError as exc:
        raise CptError(str(exc)) from None
    if args.domain is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain)

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from cpt_ros.node import STOP, ros_session, stop_signals_noted

    def stop() -> bool:
        return STOP.signum is not None

    with stop_signals_noted(raise_after=False):
        with ros_session(signal_handler_options=SignalHandlerOptions.NO) as nodes:
            node = rclpy.create_node("cpt_replay")
            nodes.append(node)
            try:
                replayer = Replayer(node, reader, args.rate, args.topics, args.clock)
            except BagError as exc:
                raise CptError(str(exc)) from None
            from cpt_bringup.progress import Progress

            left = replayer.wait_for_readers(args.wait_readers, args.wait_timeout, should_stop=stop)
            if left and not stop():
                print(f"cpt replay: warning: not matched after {args.wait_timeout:g} s: {'; '.join(left)}; "
                      "replaying anyway (--wait-readers, --wait-timeout)", file=sys.stderr)
            progress = Progress(f"replaying {os.path.basename(args.bag)} at x{args.rate:g}", unit="s of log time")
            n = replayer.run(delay=args.delay, should_stop=stop, progress=progress)
            progress.close()
            if not stop():
                replayer.wait_for_acks()
    print(f"replayed {n} messages from {args.bag} at rate {args.rate:g}" + (" (interrupted)" if stop() else ""))
    return 130 if stop() else 0
