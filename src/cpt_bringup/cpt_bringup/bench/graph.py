"""Graph benchmark: lockstep real-time factor of the full node graph, composed and isolated, and
what recording costs.

``graph_realtime_factor`` = simulated mission seconds / wall seconds of the mission (after the
graph is up and matched) as ``cpt launch`` runs it by default: the mission's nodes composed in one
process on one executor (also ``graph_composed_realtime_factor``, the same run), at the paper
scenario's 0.1 s control period, on rclpy's EventsExecutor (``*_single_executor_*``: the same on the
SingleThreadedExecutor, once each). ``graph_isolated_realtime_factor`` = the same mission with every
node its own process (``cpt launch --isolated``); ``graph_composed2_realtime_factor`` with two
composed processes. The runs alternate (composed, isolated, ...), so a change of machine load during
the benchmark affects both alike; each figure is the best of its runs.
``record_overhead`` = relative slow-down of the default (composed) mission when ``--record`` is on.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

KEYS = ["graph_realtime_factor", "graph_composed_realtime_factor", "graph_isolated_realtime_factor", "record_overhead"]


def _mission(scenario: dict, seed: int, tmp: Path, tag: str, record: bool = False, composed: bool = True,
             processes: int = 1, executor: str = "events") -> dict:
    from cpt_bringup.graph import run_graph

    bag = str(tmp / f"{tag}.mcap") if record else None
    result, _ = run_graph(scenario, seed, run_dir=tmp / tag, record=bag, log=lambda m: None,
                          mission_timeout=600, composed=composed, processes=processes, executor=executor)
    return result


def run(quick: bool) -> dict:
    from cpt_experiments.bench.bag import measure_record_overhead
    from cpt_mission.scenario import load_scenario
    from cpt_ros import discovery

    os.environ.update(discovery.settings())
    # a fixed-length mission (no declaration can end it early), so every run simulates the same time
    t_mission = 60.0 if quick else 200.0
    scenario = load_scenario("paper", [f"t_max={t_mission}", "declare.n_dec=1000"])
    seed = 11
    repeats = 1 if quick else 2
    load_start = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="cpt-bench-graph-") as d:
        tmp = Path(d)
        runs: list[dict] = []  # the default graph: composed
        isolated: list[dict] = []
        composed2: list[dict] = []

        def wall(record: bool) -> float:
            # an isolated run after each composed one, so both see the same load
            r = _mission(scenario, seed, tmp, f"run{len(runs)}", record=record)
            runs.append(r)
            if not record:
                isolated.append(_mission(scenario, seed, tmp, f"isolated{len(isolated)}", composed=False))
                composed2.append(_mission(scenario, seed, tmp, f"composed2_{len(composed2)}", processes=2))
            return r["wall_s"]

        overhead = measure_record_overhead(wall, repeats=repeats)
        # what the executor buys: the same two modes once on rclpy's Python SingleThreadedExecutor
        single = _mission(scenario, seed, tmp, "isolated_single", composed=False, executor="single")
        composed_single = _mission(scenario, seed, tmp, "composed_single", executor="single")
        plain = min(runs[:repeats], key=lambda r: r["wall_s"])
        recorded = min(runs[repeats:], key=lambda r: r["wall_s"])
        one = min(isolated, key=lambda r: r["wall_s"])
        two = min(composed2, key=lambda r: r["wall_s"])
        for r in runs + isolated + composed2 + [single, composed_single]:  # the same mission every time: a benchmark, not a test
            if (r["outcome"], r["lcdp_count"]) != (plain["outcome"], plain["lcdp_count"]):
                raise RuntimeError(f"graph benchmark runs differ: {r} vs {plain}")
        sim_s = t_mission
        ticks = sim_s / float(scenario["mission"]["control_period"])
        return {
            "graph_realtime_factor": sim_s / plain["wall_s"],
            "graph_composed_realtime_factor": sim_s / plain["wall_s"],
            "graph_isolated_realtime_factor": sim_s / one["wall_s"],
            "graph_composed2_realtime_factor": sim_s / two["wall_s"],
            "record_overhead": overhead,
            "graph_mission_sim_s": sim_s,
            "graph_mission_wall_s": plain["wall_s"],
            "graph_composed_wall_s": plain["wall_s"],
            "graph_isolated_wall_s": one["wall_s"],
            "graph_composed2_wall_s": two["wall_s"],
            "graph_recorded_wall_s": recorded["wall_s"],
            "graph_ticks_per_s": ticks / plain["wall_s"],
            "graph_composed_ticks_per_s": ticks / plain["wall_s"],
            "graph_isolated_ticks_per_s": ticks / one["wall_s"],
            "graph_single_executor_realtime_factor": sim_s / composed_single["wall_s"],
            "graph_isolated_single_executor_realtime_factor": sim_s / single["wall_s"],
            "graph_composed_single_executor_realtime_factor": sim_s / composed_single["wall_s"],
            "graph_load_1min": f"{load_start:.2f} -> {os.getloadavg()[0]:.2f}",  # `uptime`'s first figure
        }
