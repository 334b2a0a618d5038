"""Graph benchmark: lockstep real-time factor of the full node graph, and what recording costs.

``graph_realtime_factor`` = simulated mission seconds / wall seconds of the mission (after the
graph is up), all nodes as separate processes, at the paper scenario's 0.1 s control period.
``record_overhead`` = relative slow-down of the same mission when ``--record`` is on.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

KEYS = ["graph_realtime_factor", "record_overhead"]


def _mission(scenario: dict, seed: int, tmp: Path, record: bool, tag: str) -> dict:
    from cpt_bringup.graph import run_graph

    bag = str(tmp / f"{tag}.mcap") if record else None
    result, _ = run_graph(scenario, seed, run_dir=tmp / tag, record=bag, log=lambda m: None,
                          mission_timeout=600)
    return result


def run(quick: bool) -> dict:
    from cpt_bringup.bench.bag import measure_record_overhead
    from cpt_bringup.core.scenario import load_scenario

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    # a fixed-length mission (no declaration can end it early), so both runs simulate the same time
    t_mission = 60.0 if quick else 200.0
    scenario = load_scenario("paper", [f"t_max={t_mission}", "declare.n_dec=1000"])
    seed = 11
    with tempfile.TemporaryDirectory(prefix="cpt-bench-graph-") as d:
        tmp = Path(d)
        runs: list[dict] = []

        def wall(record: bool) -> float:
            r = _mission(scenario, seed, tmp, record, f"run{len(runs)}")
            runs.append(r)
            return r["wall_s"]

        repeats = 1 if quick else 2
        overhead = measure_record_overhead(wall, repeats=repeats)
        plain = min(runs[:repeats], key=lambda r: r["wall_s"])
        recorded = min(runs[repeats:], key=lambda r: r["wall_s"])
        sim_s = t_mission
        return {
            "graph_realtime_factor": sim_s / plain["wall_s"],
            "record_overhead": overhead,
            "graph_mission_sim_s": sim_s,
            "graph_mission_wall_s": plain["wall_s"],
            "graph_recorded_wall_s": recorded["wall_s"],
            "graph_ticks_per_s": sim_s / float(scenario["mission"]["control_period"]) / plain["wall_s"],
        }
