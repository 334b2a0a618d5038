"""`cpt bench`: run every benchmark module and print the figures (or one JSON object)."""

from __future__ import annotations

import importlib
import json
import pkgutil
import sys
import time

from cpt_bringup import bench as graph_benches
from cpt_experiments import bench as benches

COMMAND = "bench"
HELP = "measure speed: simulator step, graph real-time factor, bag reading, vision fps, plume map, Monte Carlo, Gymnasium env"
DESCRIPTION = (
    "Runs each benchmark in cpt_experiments.bench and cpt_bringup.bench and prints its figures. --json prints one JSON "
    "object whose keys include sim_step_us, sim_realtime_factor, sim_speedup_vs_loop, "
    "graph_realtime_factor, bag_read_msgs_per_s, record_overhead, vision_fps, viz_overhead, foxglove_overhead, "
    "live_view_overhead (a watched --foxglove view against no view: bounded at 15 %), "
    "plume_map_tick_us, montecarlo_missions_per_s, montecarlo_best_missions_per_s "
    "(each present once the part it measures exists). plume_map_tick_us / plume_map_tick_mean_us: median / "
    "mean µs of one Construct-Plume-Map update (its default: misses scored once per evidence_period, so the mean "
    "is its cost) over the ticks of a recorded mission (paper scenario with the map, seed 1); "
    "plume_map_exact_tick_*: the exact update (every tick scored) on the same ticks; beside them the runner's tick "
    "without the map (montecarlo_mission_tick_us, _mean_us) and plume_map_tick_ratio = mean over mean; the "
    "*_worker_* keys: the same inside a worker of cpt montecarlo's local Dask cluster. montecarlo_missions_per_s: "
    "missions per wall second of cpt montecarlo (Dask, 2 workers, the first 300 missions of --seed 2026, "
    "cluster start-up included) on the paper scenario; montecarlo_best_missions_per_s: the same (100 missions) "
    "for declare.method=refined with the plume map, the best-scoring configuration; "
    "montecarlo_paper_over_sim_floor: the paper batch's worker s per mission over the simulator's alone (a pilot, "
    "the same missions' lengths, the same workers). --only montecarlo runs "
    "these (~6 min idle). gym_steps_per_s, gym_vec8_steps_per_s, gym_step_over_runner_tick: the Gymnasium "
    "environment cpt/PlumeTracing-v0 (one env as gymnasium.make gives it; a sync vector of 8; one env step over "
    "the runner's mean tick, measured in the same run), with the load (--only gym, ~20 s)."
)


def add_arguments(p):
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="shorter runs (noisier figures)")
    p.add_argument("--only", nargs="*", metavar="NAME", help="run only these benchmark modules")


def modules(only=None):
    """Every benchmark module by name: the experiments' and the graph's (those need the launcher)."""
    found = [(info.name, pkg) for pkg in (benches, graph_benches) for info in pkgutil.iter_modules(pkg.__path__)]
    for name, pkg in sorted(found):
        if name.startswith("_") or (only and name not in only):
            continue
        yield name, importlib.import_module(f"{pkg.__name__}.{name}")


def run(args) -> int:
    results: dict = {}
    for name, mod in modules(args.only):
        t0 = time.perf_counter()
        out = mod.run(quick=args.quick)
        results.update(out)
        if not args.json:
            print(f"[{name}] ({time.perf_counter() - t0:.1f} s)")
            for k, v in out.items():
                print(f"  {k:32s} {v:.6g}" if isinstance(v, float) else f"  {k:32s} {v}")
            sys.stdout.flush()
    if args.json:
        print(json.dumps(results))
    return 0
