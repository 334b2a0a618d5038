"""`cpt bag info BAG.mcap`: topics, types, counts, duration and size of a bag, like `ros2 bag info`."""

from __future__ import annotations

import json

from cpt_bringup.errors import CptError

COMMAND = "bag"
HELP = "inspect a bag: `cpt bag info BAG.mcap`"
DESCRIPTION = (
    "Bag tools. `info` prints what `ros2 bag info` prints (files, size, storage, duration, start/end, "
    "message count, topics with types and counts) plus the chunk compression; a bag cut short by a "
    "crash is read up to its last complete chunk and the loss is reported."
)


def add_arguments(p):
    sub = p.add_subparsers(dest="bag_command", metavar="SUBCOMMAND")
    info = sub.add_parser("info", help="summarise a bag", description="Summarise a rosbag2 MCAP bag.")
    info.add_argument("bag", metavar="BAG.mcap")
    info.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    from cpt_bringup.bag.errors import BagError
    from cpt_bringup.bag.info import bag_info, format_info

    if getattr(args, "bag_command", None) != "info":
        raise CptError("expected a subcommand: info (e.g. `cpt bag info mission.mcap`)")
    try:
        info = bag_info(args.bag)
    except BagError as exc:
        raise CptError(str(exc)) from None
    print(json.dumps(info) if args.json else format_info(info))
    return 0
