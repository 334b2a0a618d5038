"""`cpt declare-offline BAG.mcap`: recompute the source declaration of a recorded mission, no nodes."""

from __future__ import annotations

import json
import sys

from cpt_mission.errors import CptError

COMMAND = "declare-offline"
HELP = "recompute the declaration from a bag's LCDPs (or raw sensors) with other parameters"
DESCRIPTION = (
    "Feeds the bag's /cpt/lcdp messages (or, with --from-sensors, LCDPs re-derived from "
    "/sensors/fluorometer, /nav/odom and /sensors/current by the Maintain-Plume core) to the declarator "
    "core. Parameters: the scenario stored in the bag (else `paper`), with --set declare.method=..., "
    "declare.eps_t=..., declare.n_dec=..., behaviors.threshold=..., behaviors.lambda_s=.... Prints the "
    "declared point, its time, the method, the LCDP count and whether it equals the recorded "
    "/cpt/declared_source."
)


def add_arguments(p):
    p.add_argument("bag", metavar="BAG.mcap")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="scenario override, e.g. declare.eps_t=4 (repeatable)")
    p.add_argument("--scenario", metavar="NAME|FILE", help="use this scenario instead of the one in the bag")
    p.add_argument("--from-sensors", action="store_true", help="re-derive LCDPs from the recorded sensors")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    from cpt_bag.errors import BagError
    from cpt_bag.offline import declare_offline
    from cpt_mission.scenario import ScenarioError

    try:
        from pathlib import Path

        from cpt_bringup.progress import Progress

        r = declare_offline(args.bag, args.sets, args.from_sensors, args.scenario,
                            progress=Progress(f"decoding {Path(args.bag).name}", unit="msgs"))
    except (BagError, ScenarioError) as exc:
        raise CptError(str(exc)) from None
    if r.corrupt:
        print(f"cpt declare-offline: warning: corrupt bag: {r.corrupt}", file=sys.stderr)
    if r.truncated:
        print(f"cpt declare-offline: warning: truncated bag: {r.truncated}", file=sys.stderr)
    for note in r.notes:
        print(f"cpt declare-offline: note: {note}", file=sys.stderr)
    if args.json:
        print(json.dumps(r.as_dict()))
        return 0
    print(f"bag:       {r.bag} (scenario {r.scenario})")
    print(f"method:    {r.method} (eps_t {r.eps_t:g} m, n_dec {r.n_dec})")
    print(f"LCDPs:     {r.lcdp_total} from {'re-derived sensors' if r.lcdps_from == 'sensors' else '/cpt/lcdp'}")
    if r.declared is None:
        print("declared:  none")
    else:
        when = f"t = {r.t_declare_s:.2f} s into the mission" if r.t_declare_s is not None else "t unknown"
        print(f"declared:  ({r.declared[0]:.3f}, {r.declared[1]:.3f}) m at {when} (bag clock "
              f"{r.t_declare_stamp_s:.2f} s) after {r.lcdps_used} LCDPs")
    if r.recorded_declared is None:
        print("recorded:  no /cpt/declared_source in the bag")
    else:
        rec = r.recorded_declared
        print(f"recorded:  ({rec[0]:.3f}, {rec[1]:.3f}) m -> {'same' if r.matches_recorded else 'DIFFERENT'}")
    return 0
