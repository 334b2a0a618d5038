"""Benchmarks of the Monte Carlo batch and of the plume map's tick, where users run them: in a plain
process and in a worker of ``cpt montecarlo``'s own local Dask cluster (docs/benchmarks.md,
docs/performance.md).

Keys:

* ``plume_map_tick_us`` / ``plume_map_tick_mean_us`` — median / mean wall µs of one
  ``PlumeMap.update`` (the default update, misses scored once per ``evidence_period``) over the
  ticks of a recorded mission: the paper scenario with Construct-Plume-Map (seed 1) is run once,
  every tick's Sensing and detection fed to its map is kept, and the same ticks are replayed into
  a fresh map, each timed. The default's work is uneven (a scoring about once a second), so the
  mean is its cost; ``plume_map_exact_tick_us`` / ``..._mean_us`` time the exact update (every tick
  scored) on the same ticks. Beside them, in the same process: ``montecarlo_mission_tick_us`` /
  ``..._mean_us``, the runner's tick of the same mission without the map (the baseline), and
  ``plume_map_tick_ratio`` = the map's mean tick / the baseline's mean tick.
* ``plume_map_worker_tick_mean_us``, ``plume_map_exact_worker_tick_mean_us``,
  ``montecarlo_worker_mission_tick_mean_us``: the same three, measured inside a worker of the local
  cluster ``cpt montecarlo`` starts (its allocator and thread settings, not the plain process's).
* ``montecarlo_missions_per_s`` — missions per wall second of ``cpt montecarlo``'s own path (Dask,
  a local cluster of 2 one-thread workers, cluster start-up included, as in summary.json's
  ``wall_s``) on the paper scenario, the first N missions of ``--seed 2026``.
* ``montecarlo_best_missions_per_s`` — the same for ``declare.method=refined`` with
  Construct-Plume-Map, the configuration with the best results (README "Results"); and
  ``montecarlo_best_over_paper``, how many times longer a best mission takes than a paper one.
* ``montecarlo_paper_over_sim_floor`` — the paper batch's worker seconds per mission over the
  simulator's alone (``montecarlo_sim_floor_mission_s``: the same workers run the first 40 of the
  batch's missions with a pilot instead of the behaviors, each for its mission's duration): what
  the behaviors, the declarator and the runner add to the simulation.

N is sized for ~30 s per batch on an idle 2-core machine (``--quick``: ~5 s). ``bench_load_1min``
is the load average before and after.
"""

from __future__ import annotations

import io
import os
import statistics
import tempfile
import time
from pathlib import Path

KEYS = ["plume_map_tick_us", "montecarlo_missions_per_s", "montecarlo_best_missions_per_s"]

PAPER: list[str] = []
BEST = ["declare.method=refined", "behaviors.plume_map.enabled=true"]
EXACT = "behaviors.plume_map.evidence_period=0"
WORKERS = 2
SEED = 2026
#: missions of the paper batch the simulator-only floor re-runs
FLOOR_MISSIONS = 40


def _recorded_map_ticks(seed: int = 1):
    """The (Sensing, detected) pairs a mission of the paper scenario with the map fed to its map,
    and the map's params."""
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
    return ticks, pm.params


def _mission_ticks_us(seed: int = 1) -> tuple[float, float]:
    """(median, mean) wall µs of the runner's tick of the paper scenario's mission ``seed``, no map."""
    from cpt_mission.mission import Mission
    from cpt_mission.scenario import load_scenario

    base = Mission(load_scenario("paper", []), seed)
    tick_ns = []
    while True:
        t0 = time.perf_counter_ns()
        more = base.tick()
        tick_ns.append(time.perf_counter_ns() - t0)
        if not more:
            break
    return statistics.median(tick_ns) / 1e3, statistics.fmean(tick_ns) / 1e3


def _replay_us(ticks, params, reps: int) -> tuple[float, float, object]:
    """(median, mean) µs per update of ``ticks`` replayed into a fresh map: the best of ``reps``
    repetitions of each (the machine is shared), and the last map."""
    from cpt_behaviors.core.plume_map import PlumeMap

    PlumeMap(params).update(*ticks[0])  # compile or load the kernels' cache
    med = mean = float("inf")
    for _ in range(reps):
        pm = PlumeMap(params)
        ns = []
        for s, z in ticks:
            t0 = time.perf_counter_ns()
            pm.update(s, z)
            ns.append(time.perf_counter_ns() - t0)
        med = min(med, statistics.median(ns) / 1e3)
        mean = min(mean, statistics.fmean(ns) / 1e3)
    return med, mean, pm


def map_ticks(quick: bool = False) -> dict:
    """The map's default and exact update and the runner's tick without the map, in this process."""
    from dataclasses import replace

    ticks, params = _recorded_map_ticks()
    reps = 1 if quick else 3
    med, mean, pm = _replay_us(ticks, params, reps)
    ex_med, ex_mean, _ = _replay_us(ticks, replace(params, evidence_period=0.0), reps)
    base = min((_mission_ticks_us() for _ in range(reps)), key=lambda x: x[1])
    return {"plume_map_tick_us": round(med, 2), "plume_map_tick_mean_us": round(mean, 2),
            "plume_map_exact_tick_us": round(ex_med, 2), "plume_map_exact_tick_mean_us": round(ex_mean, 2),
            "montecarlo_mission_tick_us": round(base[0], 2), "montecarlo_mission_tick_mean_us": round(base[1], 2),
            "plume_map_tick_ratio": round(mean / base[1], 3), "plume_map_ticks": len(ticks),
            "plume_map_window_transitions": pm.window_transitions,
            "plume_map_scorings": pm.n_scorings}


def plume_map_tick(quick: bool = False) -> dict:
    """``map_ticks`` here, and the same in a worker of cpt's local Dask cluster."""
    from cpt_experiments import dask_run

    out = map_ticks(quick)
    with dask_run.connect(None, 1) as cluster:
        w = cluster.client.submit(map_ticks, quick, pure=False).result()
    out.update({"plume_map_worker_tick_mean_us": w["plume_map_tick_mean_us"],
                "plume_map_exact_worker_tick_mean_us": w["plume_map_exact_tick_mean_us"],
                "montecarlo_worker_mission_tick_mean_us": w["montecarlo_mission_tick_mean_us"],
                "plume_map_worker_tick_ratio": w["plume_map_tick_ratio"]})
    return out


def batch_rate(sets: list[str], runs: int) -> tuple[float, float, list[dict]]:
    """(missions per wall s, wall s, the mission rows) of ``cpt montecarlo --runs runs --seed 2026
    --workers 2`` with ``sets``."""
    from cpt_experiments import sweep as sw

    with tempfile.TemporaryDirectory(prefix="cpt-bench-mc-") as tmp:
        run = sw.open_run("montecarlo", Path(tmp) / "mc", False, "paper", sets, [], runs, SEED)
        res = sw.execute_run(run, None, WORKERS, stream=io.StringIO())
        if len(res.rows) != runs:
            raise RuntimeError(f"the benchmark batch finished {len(res.rows)} of {runs} missions")
    return runs / res.wall_s, res.wall_s, res.rows


def _pilot(s):
    """The floor's guidance: a slow circle at tracing speed (a pilot runs no behavior)."""
    return 0.05 * s.t, 2.0


def sim_only_s(jobs: list[tuple[int, float]]) -> float:
    """Worker seconds of the simulator alone (spin-up + the runner's ticks with a pilot) for each
    (seed, duration s) of ``jobs``: the floor a mission of that length cannot go under."""
    from cpt_mission.mission import Mission
    from cpt_mission.scenario import load_scenario

    total = 0.0
    for seed, duration in jobs:
        scenario = load_scenario("paper", [f"t_max={duration:.1f}"])  # the batch's workers get theirs loaded
        t0 = time.perf_counter()
        m = Mission(scenario, seed, pilot=_pilot)
        while m.tick():
            pass
        total += time.perf_counter() - t0
    return total


def sim_floor(rows: list[dict], n: int) -> tuple[float, float]:
    """(floor s, the batch's own s) per mission over the first ``n`` rows, both in cpt's workers."""
    from cpt_experiments import dask_run
    from cpt_mission.scenario import load_scenario

    t_max = float(load_scenario("paper")["t_max"])  # an over-time mission ran to T_max
    rows = sorted(rows, key=lambda r: int(r["index"]))[:n]
    jobs = [(int(r["seed"]), max(1.0, float(r["t_mission_s"] or t_max))) for r in rows]
    with dask_run.connect(None, WORKERS) as cluster:
        futs = [cluster.client.submit(sim_only_s, jobs[i::WORKERS], pure=False) for i in range(WORKERS)]
        floor = sum(f.result() for f in futs)
    return floor / len(jobs), sum(float(r["wall_s"]) for r in rows) / len(jobs)


def run(quick: bool = False) -> dict:
    load0 = os.getloadavg()[0]
    out = plume_map_tick(quick)
    # best: 100 missions, so the whole `cpt bench` stays inside a quarter hour
    paper_runs, best_runs = (40, 30) if quick else (300, 100)
    paper_rate, paper_wall, paper_rows = batch_rate(PAPER, paper_runs)
    best_rate, best_wall, _ = batch_rate(BEST, best_runs)
    floor, paper_s = sim_floor(paper_rows, 10 if quick else FLOOR_MISSIONS)
    out.update({
        "montecarlo_missions_per_s": round(paper_rate, 3),
        "montecarlo_best_missions_per_s": round(best_rate, 3),
        "montecarlo_best_over_paper": round(paper_rate / best_rate, 3),
        "montecarlo_runs": paper_runs, "montecarlo_wall_s": round(paper_wall, 2),
        "montecarlo_best_runs": best_runs, "montecarlo_best_wall_s": round(best_wall, 2),
        "montecarlo_workers": WORKERS,
        "montecarlo_sim_floor_mission_s": round(floor, 4),
        "montecarlo_paper_worker_mission_s": round(paper_s, 4),
        "montecarlo_paper_over_sim_floor": round(paper_s / floor, 3),
        "montecarlo_load_1min": f"{load0:.2f} -> {os.getloadavg()[0]:.2f}",
    })
    return out
