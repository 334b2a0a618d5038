"""`cpt montecarlo`: Table I from N independent seeded missions, in parallel."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from cpt_bringup.cli._common import add_scenario_arguments, check_seed, scenario_from_args
from cpt_bringup.errors import CptError

COMMAND = "montecarlo"
HELP = "run N missions in parallel and print Table I beside the paper's"
DESCRIPTION = (
    "Runs --runs independent missions (seeds derived from --seed), prints Table I in the paper's "
    "layout with the paper's figures beside ours and a 95 % interval for the success rate, and "
    "writes DIR/summary.json, DIR/missions.csv, DIR/table1.txt and DIR/montecarlo.png. Ctrl-C "
    "stops early and still writes the missions that finished."
)


def add_arguments(p):
    from cpt_bringup.core.montecarlo import default_workers

    p.add_argument("--runs", type=int, required=True, help="number of missions")
    p.add_argument("--workers", type=int, default=default_workers(), help="worker processes (default: cores)")
    add_scenario_arguments(p, seed_default=0)
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default runs/montecarlo-<time>)")
    p.add_argument("--json", action="store_true", help="print summary.json instead of the table")


def run(args) -> int:
    from cpt_bringup.core import montecarlo as mc

    if args.runs < 1:
        raise CptError(f"--runs {args.runs}: expected at least 1")
    if args.workers < 1:
        raise CptError(f"--workers {args.workers}: expected at least 1")
    check_seed(args.seed)
    scenario = scenario_from_args(args)
    out = Path(args.out or f"runs/montecarlo-{time.strftime('%Y%m%d-%H%M%S')}")
    seeds = mc.mission_seeds(args.seed, args.runs)
    progress = mc.Progress(args.runs)
    t0 = time.perf_counter()
    results, interrupted = mc.run_batch(scenario, seeds, min(args.workers, args.runs),
                                        on_result=lambda r: progress.update(r["outcome"]))
    wall = time.perf_counter() - t0
    if not results:
        print("cpt montecarlo: interrupted before any mission finished; nothing written", file=sys.stderr)
        return 130
    summary = mc.summarise(results, wall)
    summary.update({"scenario": scenario["name"], "seed": args.seed, "workers": args.workers,
                    "declare_method": scenario["declare"]["method"], "interrupted": interrupted})
    title = f"scenario {scenario['name']}, declare {scenario['declare']['method']}, seed {args.seed}"
    table = mc.table_one(summary, title)
    files = mc.write_outputs(out, scenario, results, summary, table)
    if args.json:
        print(json.dumps(summary))
    else:
        print(table)
        print("wrote " + ", ".join(str(f) for f in files))
    if interrupted:
        print(f"cpt montecarlo: interrupted; {len(results)} of {args.runs} missions written", file=sys.stderr)
        return 130
    return 0
