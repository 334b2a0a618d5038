"""`cpt benchmark`: the paper's strategy and its peers on the same scenarios and mission seeds."""

from __future__ import annotations

import json
import math
import os
import resource
import sys
import time
from pathlib import Path

from cpt_bringup.cli._common import check_seed
from cpt_mission.errors import CptError

COMMAND = "benchmark"
HELP = "compare strategies (paper, surge-cast, surge-spiral, infotaxis, particle filter) over scenarios"
DESCRIPTION = (
    "Runs every strategy x scenario cell on the same --runs mission seeds (derived from --seed as "
    "`cpt montecarlo` derives them, so the paper row is `cpt montecarlo` on those seeds; default seed 11, "
    "a batch no strategy was tuned on) and prints two success rules side by side: the paper's (declared "
    "within the success radius, 10 m, by T_max: success, spurious and over-time rates with 95 %% "
    "intervals, the mean error, T_D) and the references' (GSL, OTTO: the vehicle came within "
    "--arrival-radius of the source by T_max: the share that arrived, P(never arrived), the median / "
    "90th / 99th percentile of the arrival time), with T_T and path / straight-line distance; then, "
    "for each strategy below the paper's, why it loses (spurious, never near the source, near it but "
    "undeclared with its LCDPs there, time out of the plume). Each peer declares with its own rule "
    "(behaviors.<peer>.declare) unless --set declare.* says otherwise. Writes DIR/benchmark.json (cells: "
    "strategy, scenario, runs, success_rate, spurious, over_time, mean_error_m, mean_t_d_s, "
    "mean_t_mission_s, mean_path_m, arrival_radius_m, arrival_rate, never_arrived, t_arrive_median_s, "
    "t_arrive_p90_s, t_arrive_p99_s; detail: each cell's full summary), DIR/benchmark.csv (one row per "
    "mission), DIR/benchmark.md (the tables), DIR/cells/<scenario>/<strategy>/summary.json and "
    "DIR/benchmark.png. Ctrl-C stops early and writes the cells that finished."
)


def add_arguments(p):
    from cpt_experiments.montecarlo import default_workers

    p.add_argument("--strategies", default=None, metavar="A,B,...",
                   help="strategies to compare (default: cpt's own, the paper's first; a plugin's by name)")
    p.add_argument("--scenarios", nargs="+", default=["paper"], metavar="NAME,...|FILE",
                   help="built-in scenario names and/or YAML files, comma- or space-separated; a file's cell "
                        "is named by its file stem (default paper)")
    p.add_argument("--runs", type=int, default=300, help="missions per cell (default 300)")
    p.add_argument("--seed", type=int, default=11,
                   help="batch seed of the mission seeds (default 11: a hold-out batch; the peers are tuned on 7)")
    p.add_argument("--arrival-radius", type=float, default=None, metavar="R",
                   help="m, the references' rule: the vehicle came within R of the source by T_max (default: "
                        "the scenario's mission.arrival_radius, 2 m)")
    p.add_argument("--workers", type=int, default=default_workers(), help="worker processes (default: cores)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario key in every cell, e.g. --set declare.method=refined (repeatable)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default runs/benchmark-<time>)")
    p.add_argument("--json", action="store_true", help="print benchmark.json instead of the table")


def _strategies(text: str | None) -> list[str]:
    from cpt_mission.strategies import BUILTIN, STRATEGIES

    if text is None:  # what a recorded `cpt benchmark` ran does not change with what is installed
        return [n for n in STRATEGIES if n in BUILTIN]
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise CptError("--strategies: expected a comma-separated list, e.g. paper,infotaxis")
    for n in names:
        if n not in STRATEGIES:
            raise CptError(f"--strategies: unknown strategy {n!r}; strategies: {', '.join(STRATEGIES)}")
    if len(set(names)) != len(names):
        raise CptError(f"--strategies: {text!r} names a strategy twice")
    return names


def _cells(items: list[str], sets: list[str], strategies: list[str]) -> tuple[list[str], list[tuple[str, str, dict]]]:
    """The scenario names and the (strategy, scenario name, scenario) cells, every one validated
    before any mission runs. Each cell's scenario is loaded with its ``strategy`` set, as
    ``cpt mission --set strategy=...`` loads it, so a peer declares with its own rule unless
    ``--set declare.*`` says otherwise (``scenario.resolve_declare``)."""
    from cpt_mission.scenario import ScenarioError, load_scenario

    names = [n.strip() for item in items for n in item.split(",") if n.strip()]
    if not names:
        raise CptError("--scenarios: expected built-in names or files, e.g. paper,flow_north")
    for item in sets:
        if item.partition("=")[0].strip() == "strategy":
            raise CptError("--set strategy=...: choose strategies with --strategies")
    seen: list[str] = []
    cells: list[tuple[str, str, dict]] = []
    for n in names:
        for strategy in strategies:
            try:
                sc = load_scenario(n, [*sets, f"strategy={strategy}"])
            except ScenarioError as exc:
                raise CptError(f"--scenarios {n}: {exc}") from None
            if strategy == strategies[0]:
                if sc["name"] in seen:
                    raise CptError(f"--scenarios: two scenarios are named {sc['name']!r}")
                seen.append(sc["name"])
            cells.append((strategy, sc["name"], sc))
    return seen, cells


def _writable(path: Path) -> Path:
    """The output folder, checked before any work (cli._common.output_dir: an unwritable one is an error now)."""
    from cpt_bringup.cli._common import output_dir

    return output_dir("--out", path)


def _cpu_s() -> float:
    """User + system CPU seconds of this process and its finished workers: the batch's cost whatever
    else the machine runs (wall time ~ this / cores on an idle machine)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run(args) -> int:
    from cpt_experiments import benchmark as bm
    from cpt_experiments import montecarlo as mc

    if args.runs < 1:
        raise CptError(f"--runs {args.runs}: expected at least 1")
    if args.workers < 1:
        raise CptError(f"--workers {args.workers}: expected at least 1")
    check_seed(args.seed)
    strategies = _strategies(args.strategies)
    sets = list(args.sets)
    if args.arrival_radius is not None:
        if not (math.isfinite(args.arrival_radius) and args.arrival_radius >= 0.0):
            raise CptError(f"--arrival-radius {args.arrival_radius}: expected a distance >= 0 m")
        if any(s.partition("=")[0].strip() == "mission.arrival_radius" for s in sets):
            raise CptError("--arrival-radius and --set mission.arrival_radius: give the radius once")
        sets.append(f"mission.arrival_radius={args.arrival_radius!r}")
    scenarios, cells = _cells(args.scenarios, sets, strategies)
    out = _writable(Path(args.out or f"runs/benchmark-{time.strftime('%Y%m%d-%H%M%S')}"))
    seeds = mc.mission_seeds(args.seed, args.runs)
    progress = mc.Progress(len(cells) * args.runs)
    t0 = time.perf_counter()
    done, interrupted = bm.run_cells(cells, seeds, args.workers,
                                     on_result=lambda st, nm, r: progress.update(f"{st} on {nm}: {r['outcome']}"))
    wall = time.perf_counter() - t0
    if not done:
        print("cpt benchmark: interrupted before any mission finished; nothing written", file=sys.stderr)
        return 130
    summaries = [bm.cell_summary(st, nm, sc, results, w) for st, nm, sc, results, w in done]
    meta = {"seed": args.seed, "runs": args.runs, "mission_seeds": "montecarlo.mission_seeds(seed, runs)",
            "strategies": strategies, "scenarios": scenarios, "sets": list(args.sets),
            "arrival_radius": sorted({sc["mission"]["arrival_radius"] for _, _, sc in cells}),
            "workers": args.workers, "wall_s": wall, "cpu_s": _cpu_s(), "load_average": list(os.getloadavg()),
            "interrupted": interrupted}
    files = bm.write_outputs(out, done, summaries, meta)
    if args.json:
        print(json.dumps({"cells": [{k: s[k] for k in bm.CELL_KEYS} for s in summaries], **meta}))
    else:
        print(bm.markdown_table(summaries))
        print(f"wall time {wall:.1f} s for {sum(len(c[3]) for c in done)} missions on {args.workers} workers, "
              f"{meta['cpu_s']:.0f} CPU s (load average {os.getloadavg()[0]:.2f} at the end)")
        print("wrote " + ", ".join(str(f) for f in files))
    if interrupted:
        print(f"cpt benchmark: interrupted; {len(done)} of {len(cells)} cells written (the last one partial)",
              file=sys.stderr)
        return 130
    return 0
