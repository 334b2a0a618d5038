"""`cpt bag info|repair|render`: what a bag holds (like `ros2 bag info`), a repaired copy, its picture."""

from __future__ import annotations

import json

from cpt_mission.errors import CptError

COMMAND = "bag"
HELP = "inspect a bag: `cpt bag info BAG.mcap`, `cpt bag repair IN OUT`, `cpt bag render BAG.mcap --png F`"
DESCRIPTION = (
    "Bag tools. `info` prints what `ros2 bag info` prints (files, size, storage, duration, start/end, "
    "message count, topics with types and counts) plus the chunk compression, and checks every chunk "
    "(decompression, CRC); a bag cut short by a crash is read up to its last complete chunk, a corrupt "
    "stretch is skipped to the next whole chunk, and each loss is reported. `repair` writes what can be "
    "read as a complete, indexed bag (like `ros2 bag reindex`). `render` draws the recorded mission "
    "(track by behavior, LCDPs by age, the SIZ_T box, the declared point, home) into a PNG. Limits: "
    "CPT_BAG_MAX_RATIO (default 100: chunks read in one pass decompress to at most 100 x the file size) "
    "and CPT_BAG_MAX_CHUNK_MB (default 256 MiB a chunk)."
)


def add_arguments(p):
    sub = p.add_subparsers(dest="bag_command", metavar="SUBCOMMAND")
    info = sub.add_parser("info", help="summarise a bag", description="Summarise a rosbag2 MCAP bag.")
    info.add_argument("bag", metavar="BAG.mcap")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.add_argument("--quick", action="store_true",
                      help="describe the bag from its summary without reading the chunks (no integrity check)")
    rep = sub.add_parser("repair", help="rewrite a cut or corrupt bag as a complete, indexed one",
                         description="Write every message that can still be read from IN (a bag cut by a crash, "
                                     "or with corrupt stretches) into OUT, a complete MCAP with summary, indexes "
                                     "and statistics that rosbags and mcap_ros2 open (as `ros2 bag reindex` does "
                                     "for rosbag2). Topics keep their definitions, type hashes and QoS; metadata "
                                     "is copied. Nothing lost is invented.")
    rep.add_argument("bag", metavar="IN.mcap")
    rep.add_argument("out", metavar="OUT.mcap")
    rep.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    rep.add_argument("--json", action="store_true", help="print one JSON object")
    render = sub.add_parser("render", help="draw a recorded mission into a PNG",
                            description="Draw a recorded mission from the bag alone: the track coloured by the "
                                        "behavior in control, the LCDPs coloured by age, the declaring SIZ_T box "
                                        "(diameter vs eps_T), the declared point and its verification, home, the "
                                        "true source and obstacles (the scenario in the bag), the plume if recorded.")
    render.add_argument("bag", metavar="BAG.mcap")
    render.add_argument("--png", required=True, metavar="FILE", help="output PNG")
    render.add_argument("--dpi", type=int, default=100, help="resolution (default 100: 700 x 620 px)")


def run(args) -> int:
    from cpt_bag.errors import BagError
    from cpt_bag.info import bag_info, format_info

    if getattr(args, "bag_command", None) == "render":
        return _render(args)
    if getattr(args, "bag_command", None) == "repair":
        return _repair(args)
    if getattr(args, "bag_command", None) != "info":
        raise CptError("expected a subcommand: info, repair or render (e.g. `cpt bag info mission.mcap`)")
    try:
        info = bag_info(args.bag, check=not args.quick)
    except BagError as exc:
        raise CptError(str(exc)) from None
    print(json.dumps(info) if args.json else format_info(info))
    return 0


def _repair(args) -> int:
    from pathlib import Path

    from cpt_bag.errors import BagError
    from cpt_bag.repair import repair
    from cpt_bringup.cli._common import output_file

    out = output_file("OUT", args.out, (".mcap",))
    if out.exists() and not args.force:
        raise CptError(f"{out} exists; pass --force to overwrite it")
    if Path(args.bag).exists() and out.exists() and out.samefile(args.bag):
        raise CptError(f"OUT {out} is the bag being repaired; write the copy elsewhere")
    try:
        r = repair(args.bag, out)
    except BagError as exc:
        raise CptError(str(exc)) from None
    if args.json:
        print(json.dumps(r.as_dict()))
    else:
        print(f"wrote {r.out}: {r.messages} messages on {r.topics} topics, {r.metadata} metadata records"
              + (f"; the source had lost: {r.damage}" if r.damage else "; the source was whole"))
    return 0


def _render(args) -> int:
    from pathlib import Path

    from cpt_bag.errors import BagError
    from cpt_bag.reader import BagReader
    from cpt_bag.render import picture_of, render_png, title_of
    from cpt_bringup.cli._common import check_dpi, output_file
    from cpt_bringup.progress import Progress

    png = output_file("--png", args.png, (".png",))
    check_dpi(args.dpi)
    try:
        reader = BagReader(args.bag)
        pic = picture_of(reader, progress=Progress(f"reading {Path(args.bag).name}", unit="msgs"))
    except BagError as exc:
        raise CptError(str(exc)) from None
    try:
        render_png(pic, png, title_of(pic, args.bag), dpi=args.dpi)
    except OSError as exc:
        raise CptError(f"--png {png}: {exc.strerror or exc}") from None
    if reader.damage():
        import sys

        print(f"cpt bag render: warning: damaged bag: {reader.damage()}", file=sys.stderr)
    print(f"wrote {png} ({len(pic.track)} poses, {len(pic.lcdps)} LCDPs, "
          f"declared {f'({pic.declared[0]:.2f}, {pic.declared[1]:.2f})' if pic.declared else 'nothing'})")
    return 0
