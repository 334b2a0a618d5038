"""`cpt sweep`: a Cartesian grid of scenario keys, N paired missions a cell, on Dask, resumable."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from cpt_mission.errors import CptError

COMMAND = "sweep"
HELP = "run a parameter grid (N seeded missions per cell) on Dask; heat maps and the best cell"
DESCRIPTION = (
    "Runs the Cartesian grid of every --grid KEY=VALUES (any scenario key; START:STOP:STEP with the "
    "stop included, or V1,V2,...), --runs missions per cell with the same seeds in every cell (cells "
    "are paired; seeds from --seed as in cpt montecarlo). Missions run as Dask tasks on a local "
    "cluster of --workers processes on 127.0.0.1, or on an existing cluster (--scheduler or "
    "$DASK_SCHEDULER_ADDRESS). Each finished task is stored in DIR/store at once; Ctrl-C stops and "
    "--resume DIR runs only what is missing. Writes DIR/sweep.csv (a row a cell: the grid keys, then "
    "the summary.json keys), DIR/sweep.json, DIR/missions.csv (a row a mission), DIR/heatmap.png "
    "(success rate, mean error, T_D over a 2-D slice) and prints the best cell by --objective."
)


def add_dask_arguments(p) -> None:
    """Where missions run and how they are stored: shared by `cpt sweep` and `cpt montecarlo`."""
    p.add_argument("--workers", type=int, default=None,
                   help="local Dask worker processes on 127.0.0.1 (default: cores)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run on this existing Dask scheduler instead (default $DASK_SCHEDULER_ADDRESS if set); "
                        "its workers import cpt from their own installation")
    p.add_argument("--batch", type=int, default=None, metavar="N",
                   help="missions per Dask task (default: up to 50, fewer towards the end)")
    p.add_argument("--resume", default=None, metavar="DIR",
                   help="continue the run stored in DIR: only missions not stored yet are run")


def add_arguments(p) -> None:
    p.add_argument("--grid", action="append", default=None, metavar="KEY=VALUES",
                   help="a scenario key and its values: declare.eps_t=2:10:1 (stop included) or "
                        "declare.n_dec=3,4,6,8 or source=[[20,0],[30,0]] (repeatable: the grid is the product)")
    p.add_argument("--runs", type=int, default=None, help="missions per cell")
    p.add_argument("--scenario", default=None, metavar="NAME|FILE",
                   help="built-in scenario name or a YAML file merged over `paper` (default paper)")
    p.add_argument("--set", dest="sets", action="append", default=None, metavar="KEY=VALUE",
                   help="override one scenario key in every cell (repeatable)")
    p.add_argument("--seed", type=int, default=None, help="batch seed of the missions (default 0)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (required unless --resume)")
    add_dask_arguments(p)
    p.add_argument("--objective", default=None, metavar="max:KEY,min:KEY,...",
                   help="how the best cell is chosen, ties by the next term "
                        "(default max:success_rate,min:mean_error_m,min:mean_t_d_s)")
    p.add_argument("--heatmap", default=None, metavar="KEY_X,KEY_Y",
                   help="the two grid keys of the heat map (default: the first two --grid keys)")
    p.add_argument("--at", action="append", default=[], metavar="KEY=VALUE",
                   help="value of another grid key for the heat map slice (default: the best cell's)")
    p.add_argument("--json", action="store_true",
                   help="progress as JSON lines on stderr (per-cell completion); one JSON line on stdout at the end")


def scheduler_of(args) -> str | None:
    """--scheduler, else $DASK_SCHEDULER_ADDRESS, else None (a local cluster)."""
    return args.scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or None


def check_dask_arguments(args) -> tuple[str | None, int]:
    """The scheduler address (or None) and the local worker count, with one-line errors."""
    from cpt_experiments.montecarlo import default_workers

    scheduler = scheduler_of(args)
    if args.workers is not None and args.workers < 1:
        raise CptError(f"--workers {args.workers}: expected at least 1")
    if scheduler and args.workers is not None:
        raise CptError("--workers sizes the local cluster; with --scheduler the cluster's own workers run the missions")
    if args.batch is not None and not 1 <= args.batch <= 10_000:
        raise CptError(f"--batch {args.batch}: expected 1 .. 10000 missions per task")
    if scheduler and "://" not in scheduler and ":" not in scheduler:
        raise CptError(f"--scheduler {scheduler!r}: expected tcp://HOST:PORT")
    return scheduler, args.workers or default_workers()


def out_dir(args, command: str) -> tuple[Path, bool]:
    """The run folder and whether it is resumed (--resume DIR, or --out DIR for a new run)."""
    if args.resume and args.out and Path(args.out).resolve() != Path(args.resume).resolve():
        raise CptError(f"--out {args.out} and --resume {args.resume}: give one (a resumed run writes into its own folder)")
    if args.resume:
        return Path(args.resume), True
    if not args.out:
        raise CptError(f"--out DIR is required (or --resume DIR); e.g. cpt {command} ... --out runs/{command}-1")
    return Path(args.out), False


def _parse_heatmap(text: str | None) -> tuple[str, str] | None:
    if text is None:
        return None
    parts = [t.strip() for t in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise CptError(f"--heatmap {text!r}: expected two grid keys, KEY_X,KEY_Y")
    return parts[0], parts[1]


def _parse_at(items: list[str]) -> dict:
    from cpt_mission.scenario import ScenarioError, parse_set

    out = {}
    for item in items:
        try:
            k, v = parse_set(item)
        except ScenarioError as exc:
            raise CptError(str(exc).replace("--set", "--at")) from None
        out[k] = v
    return out


def _fmt(x, spec: str) -> str:
    return "—" if x is None else format(x, spec)


def cell_line(label: str, s: dict) -> str:
    rate = "—" if s["success_rate"] is None else f"{100 * s['success_rate']:5.1f} %"
    return (f"{label}  success {rate}  spurious {s['spurious']}  over time {s['over_time']}  "
            f"error {_fmt(s['mean_error_m'], '.2f')} m  T_D {_fmt(s['mean_t_d_s'], '.0f')} s")


def run(args) -> int:
    from cpt_experiments import plan as sp
    from cpt_experiments import sweep as sw

    out, resume = out_dir(args, COMMAND)
    scheduler, workers = check_dask_arguments(args)
    objective = sw.parse_objective(args.objective or sp.DEFAULT_OBJECTIVE)
    heatmap, at = _parse_heatmap(args.heatmap), _parse_at(args.at)

    def validate(plan) -> None:
        if not plan.axes:
            raise CptError("--grid KEY=VALUES is required (at least one); for a single cell use cpt montecarlo")
        if heatmap and len(plan.axes) < 2:
            raise CptError("--heatmap needs two --grid keys")
        sw.heatmap_slice(plan, 0, heatmap, at)

    run_ = sw.open_run("sweep", out, resume, args.scenario, args.sets, args.grid, args.runs, args.seed, validate)
    plan = run_.plan

    def on_start(desc: str, stored: int, pending: int) -> None:
        if args.json:
            print(json.dumps({"event": "start", "cells": len(plan.cells), "runs": plan.runs, "missions": plan.total,
                              "stored": stored, "pending": pending, "cluster": desc, "out": str(out)}),
                  file=sys.stderr, flush=True)
        else:
            print(f"cpt sweep: {len(plan.cells)} cells × {plan.runs} missions = {plan.total}; {stored} stored, "
                  f"{pending} to run on {desc}; storing in {out}", file=sys.stderr, flush=True)

    res = sw.execute_run(run_, scheduler, workers, args.batch, json_progress=args.json, on_start=on_start)
    if res.interrupted and not res.rows:
        print("cpt sweep: interrupted before any mission finished; nothing stored", file=sys.stderr)
        return 130
    if res.interrupted:
        print(f"cpt sweep: interrupted; {len(res.rows)} of {plan.total} missions stored in {out}; "
              f"continue with: cpt sweep --resume {out}", file=sys.stderr)
        return 130
    doc = sw.write_sweep_outputs(out, plan, res.rows, objective, heatmap, at)
    best = doc["best"]
    if args.json:
        print(json.dumps({"out": str(out), "cells": len(plan.cells), "runs": plan.runs, "missions": plan.total,
                          "ran": res.ran, "wall_s": res.wall_s, "objective": doc["objective"],
                          "best": best, "files": doc["files"]}))
        return 0
    cells = doc["cells"]
    width = max(len(plan.cells[c["cell"]].label()) for c in cells)
    for c in cells[:200]:
        print(cell_line(f"{plan.cells[c['cell']].label():{width}}", c["summary"]))
    if len(cells) > 200:
        print(f"... {len(cells) - 200} more cells in {out / 'sweep.csv'}")
    print(f"best cell by {doc['objective']}: {cell_line(plan.cells[best['cell']].label(), best['summary'])}")
    print(f"{res.ran} missions run in {res.wall_s:.1f} s ({res.cluster}); wrote " + ", ".join(doc["files"]))
    return 0
