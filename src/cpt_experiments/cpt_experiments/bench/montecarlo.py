"""Benchmarks of the Monte Carlo batch and of the plume map's tick (docs/benchmarks.md).

Keys:

* ``plume_map_tick_us`` — median wall µs of one ``PlumeMap.update`` over the ticks of a recorded
  mission: the paper scenario with Construct-Plume-Map (seed 1) is run once, every tick's Sensing and
  detection fed to its map is kept, and the same ticks are replayed into a fresh map, each timed.
  Beside it, in the same process: ``montecarlo_mission_tick_us``, the runner's median tick of the same
  mission without the map (the baseline), and ``plume_map_tick_ratio`` = the map's tick / that tick.
* ``montecarlo_missions_per_s`` — missions per wall second of ``cpt montecarlo``'s own path (Dask,
  a local cluster of 2 one-thread workers, cluster start-up included, as in summary.json's
  ``wall_s``) on the paper scenario, the first N missions of ``--seed 2026``.
* ``montecarlo_best_missions_per_s`` — the same for ``declare.method=refined`` with
  Construct-Plume-Map, the configuration with the best results (README "Results"); and
  ``montecarlo_best_over_paper``, how many times longer a best mission takes than a paper one.

N is sized for ~30 s per batch on an idle 2-core machine (``--quick``: ~5 s).
"""

from __future__ import annotations

import io
import statistics
import tempfile
import time
from pathlib import Path

KEYS = ["plume_map_tick_us", "montecarlo_missions_per_s", "montecarlo_best_missions_per_s"]

PAPER: list[str] = []
BEST = ["declare.method=refined", "behaviors.plume_map.enabled=true"]
WORKERS = 2
SEED = 2026


def _recorded_map_ticks(seed: int = 1):
    """The (Sensing, detected) pairs a mission of the paper scenario with the map fed to its map,
    the map's params, and the runner's wall time per tick of the same mission without the map (µs)."""
    from cpt_mission.mission import Mission
    from cpt_mission.scenario import load_scenario

    m = Mission(load_scenario("paper", BEST[1:]), seed)
    pm = m.cores["plume_map"].map
    ticks: list = []
    update = pm.update

    def record(s, detected):
        ticks.append((s, detected))
        update(s, detected)

    pm.update = record
    while m.tick():
        pass

    base = Mission(load_scenario("paper", []), seed)
    tick_ns = []
    while True:
        t0 = time.perf_counter_ns()
        more = base.tick()
        tick_ns.append(time.perf_counter_ns() - t0)
        if not more:
            break
    return ticks, pm.params, statistics.median(tick_ns) / 1e3


def plume_map_tick(quick: bool = False) -> dict:
    from cpt_behaviors.core.plume_map import PlumeMap

    ticks, params, mission_tick_us = _recorded_map_ticks()
    PlumeMap(params).update(*ticks[0])  # compile or load the kernels' cache
    best = None
    for _ in range(1 if quick else 3):  # the machine is shared: the best of the repetitions' medians
        pm = PlumeMap(params)
        ns = []
        for s, z in ticks:
            t0 = time.perf_counter_ns()
            pm.update(s, z)
            ns.append(time.perf_counter_ns() - t0)
        med = statistics.median(ns) / 1e3
        best = med if best is None else min(best, med)
    return {"plume_map_tick_us": round(best, 2), "montecarlo_mission_tick_us": round(mission_tick_us, 2),
            "plume_map_tick_ratio": round(best / mission_tick_us, 3), "plume_map_ticks": len(ticks),
            "plume_map_window_transitions": pm.window_transitions}


def batch_rate(sets: list[str], runs: int) -> tuple[float, float]:
    """(missions per wall s, wall s) of ``cpt montecarlo --runs runs --seed 2026 --workers 2`` with ``sets``."""
    from cpt_experiments import sweep as sw

    with tempfile.TemporaryDirectory(prefix="cpt-bench-mc-") as tmp:
        run = sw.open_run("montecarlo", Path(tmp) / "mc", False, "paper", sets, [], runs, SEED)
        res = sw.execute_run(run, None, WORKERS, stream=io.StringIO())
        if len(res.rows) != runs:
            raise RuntimeError(f"the benchmark batch finished {len(res.rows)} of {runs} missions")
    return runs / res.wall_s, res.wall_s


def run(quick: bool = False) -> dict:
    out = plume_map_tick(quick)
    # best: 100 missions (~250 s on 2 workers), so the whole `cpt bench` stays inside a quarter hour
    paper_runs, best_runs = (40, 30) if quick else (300, 100)
    paper_rate, paper_wall = batch_rate(PAPER, paper_runs)
    best_rate, best_wall = batch_rate(BEST, best_runs)
    out.update({
        "montecarlo_missions_per_s": round(paper_rate, 3),
        "montecarlo_best_missions_per_s": round(best_rate, 3),
        "montecarlo_best_over_paper": round(paper_rate / best_rate, 3),
        "montecarlo_runs": paper_runs, "montecarlo_wall_s": round(paper_wall, 2),
        "montecarlo_best_runs": best_runs, "montecarlo_best_wall_s": round(best_wall, 2),
        "montecarlo_workers": WORKERS,
    })
    return out
