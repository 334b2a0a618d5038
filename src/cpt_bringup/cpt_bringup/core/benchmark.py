"""`cpt benchmark`: every strategy x scenario on the same mission seeds, by the Monte Carlo batch code.

Each cell (strategy, scenario) is one ``montecarlo.run_batch`` over ``montecarlo.mission_seeds(seed,
runs)`` with the scenario's ``strategy`` key set, so mission *i* of every cell meets the same plume,
flow and sensor noise (the world depends on the seed only, never on the vehicle's path) and the
``paper`` cell is `cpt montecarlo --seed S --runs N` exactly (same function, same seeds).

Per cell: Table I's outcome counts with 95 % Wilson intervals, the mean error, T_D and T_T over
successful missions (as Table I), and the search path (``path_m``: the true track from the start to
the declaration) over successful missions, also divided by the straight-line distance start ->
source — GSL's search-distance measure (1 = a straight run to the source).
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from cpt_bringup.core import montecarlo as mc

__all__ = ["CELL_KEYS", "MISSION_FIELDS", "cell_summary", "markdown_table", "plot_benchmark", "run_cells",
           "write_outputs"]

#: benchmark.json: the fixed keys of every cell, in this order
CELL_KEYS = ("strategy", "scenario", "runs", "success_rate", "spurious", "over_time", "mean_error_m", "mean_t_d_s",
             "mean_t_mission_s", "mean_path_m")
#: benchmark.csv: one row per mission
MISSION_FIELDS = ["strategy", "scenario", "index", "seed", "outcome", "declared_x", "declared_y", "error_m", "dx_m",
                  "dy_m", "downflow_m", "t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "path_m", "path_total_m",
                  "path_ratio", "collisions", "wall_s"]


def straight_line(scenario: dict) -> float:
    """m from the start (home) to the true source: the shortest possible search."""
    return math.dist(scenario["home"], scenario["source"])


def cell_summary(strategy: str, name: str, scenario: dict, results: list[dict], wall_s: float) -> dict:
    """``montecarlo.summarise`` of one cell plus the benchmark's keys (intervals, paths)."""
    s = mc.summarise(results, wall_s)
    n = s["runs"]
    succ = [r for r in results if r["outcome"] == "success"]
    d0 = straight_line(scenario)
    paths = [r["path_m"] for r in succ if r.get("path_m") is not None]
    s.update({
        "strategy": strategy, "scenario": name,
        "spurious_ci95": list(mc.wilson_interval(s["spurious"], n)),
        "over_time_ci95": list(mc.wilson_interval(s["over_time"], n)),
        "mean_path_m": float(np.mean(paths)) if paths else None,
        "mean_path_ratio": float(np.mean(paths) / d0) if paths and d0 > 0 else None,
        "straight_line_m": d0,
    })
    return s


def run_cells(cells: list[tuple[str, str, dict]], seeds: list[int], workers: int,
              on_result: Callable[[str, str, dict], None] | None = None) -> tuple[list[tuple[str, str, dict, list, float]], bool]:
    """Run every (strategy, scenario name, scenario) cell on ``seeds``; stops at the first interrupt.

    Returns ([(strategy, name, scenario, results, wall_s)], interrupted)."""
    done = []
    for strategy, name, scenario in cells:
        t0 = time.perf_counter()
        results, interrupted = mc.run_batch(
            scenario, seeds, min(workers, len(seeds)),
            on_result=None if on_result is None else (lambda r, st=strategy, nm=name: on_result(st, nm, r)))
        if results:
            done.append((strategy, name, scenario, results, time.perf_counter() - t0))
        if interrupted:
            return done, True
    return done, False


def _pct(k: int, n: int, ci: list[float]) -> str:
    return f"{100 * k / n:.1f} % [{100 * ci[0]:.1f}–{100 * ci[1]:.1f}]" if n else "—"


def _num(x, spec=".1f") -> str:
    return "—" if x is None else format(x, spec)


def markdown_table(summaries: list[dict]) -> str:
    """The benchmark table, one block per scenario (Markdown: the README's results section)."""
    out = []
    for name in dict.fromkeys(s["scenario"] for s in summaries):
        rows = [s for s in summaries if s["scenario"] == name]
        out.append(f"**{name}** ({rows[0]['runs']} missions per strategy; straight line start → source "
                   f"{rows[0]['straight_line_m']:.1f} m)\n")
        out.append("| strategy | success [95 % CI] | spurious [95 % CI] | over time [95 % CI] | mean error (m) | "
                   "T̄_D (s) | T̄_T (s) | path (m) | path / straight |")
        out.append("|---|---|---|---|---|---|---|---|---|")
        for s in rows:
            n = s["runs"]
            out.append(f"| {s['strategy']} | {_pct(s['success'], n, s['success_rate_ci95'])} | "
                       f"{_pct(s['spurious'], n, s['spurious_ci95'])} | {_pct(s['over_time'], n, s['over_time_ci95'])} | "
                       f"{_num(s['mean_error_m'], '.2f')} | {_num(s['mean_t_d_s'], '.0f')} | "
                       f"{_num(s['mean_t_mission_s'], '.0f')} | {_num(s['mean_path_m'], '.0f')} | "
                       f"{_num(s['mean_path_ratio'], '.1f')} |")
        out.append("")
    return "\n".join(out)


def write_outputs(out: Path, cells: list[tuple[str, str, dict, list, float]], summaries: list[dict],
                  meta: dict) -> list[Path]:
    """benchmark.json (fixed cell layout), benchmark.csv (per mission), benchmark.md (the table),
    cells/<scenario>/<strategy>/summary.json (montecarlo's summary) and benchmark.png."""
    out.mkdir(parents=True, exist_ok=True)
    doc = {"cells": [{k: s[k] for k in CELL_KEYS} for s in summaries], **meta, "detail": summaries}
    (out / "benchmark.json").write_text(json.dumps(doc, indent=2) + "\n")
    with open(out / "benchmark.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=MISSION_FIELDS, extrasaction="ignore")
        w.writeheader()
        for strategy, name, scenario, results, _ in cells:
            d0 = straight_line(scenario)
            for r in results:
                row = dict(mc.to_row(r), strategy=strategy, scenario=name)
                row["path_ratio"] = r["path_m"] / d0 if r.get("path_m") is not None and d0 > 0 else None
                w.writerow(row)
    (out / "benchmark.md").write_text(markdown_table(summaries) + "\n")
    for s in summaries:
        cell = out / "cells" / s["scenario"] / s["strategy"]
        cell.mkdir(parents=True, exist_ok=True)
        (cell / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
    return [out / "benchmark.json", out / "benchmark.csv", out / "benchmark.md", plot_benchmark(out, cells)]


def plot_benchmark(out: Path, cells: list[tuple[str, str, dict, list, float]]) -> Path:
    """One column per scenario: the declaration error (top) and the declaration time (bottom) of
    every strategy's declared missions as box plots, success rate in the labels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(c[1] for c in cells))
    fig, axes = plt.subplots(2, len(names), figsize=(4.8 * len(names), 8), squeeze=False)
    for j, name in enumerate(names):
        mine = [c for c in cells if c[1] == name]
        labels = []
        errs, times = [], []
        for strategy, _, _scenario, results, _ in mine:
            ok = sum(r["outcome"] == "success" for r in results)
            labels.append(f"{strategy}\n{100 * ok / len(results):.0f} %")
            decl = [r for r in results if r["declared"] is not None]
            errs.append([r["error_m"] for r in decl] or [math.nan])
            times.append([r["t_declare_s"] for r in decl] or [math.nan])
        radius = mine[0][2]["mission"]["success_radius"]
        for ax, data, label in ((axes[0][j], errs, "declaration error (m)"), (axes[1][j], times,
                                                                             "time to declaration (s)")):
            ax.boxplot(data, showfliers=True, flierprops={"markersize": 2})
            ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
            ax.set_ylabel(label)
        if any(math.isfinite(e) for d in errs for e in d):
            axes[0][j].set_yscale("log")
        else:
            axes[0][j].set_ylim(0.0, 2.0 * radius)  # nothing declared: keep the axes readable
        axes[0][j].axhline(radius, color="gray", ls="--", lw=0.8)
        axes[0][j].set_title(f"{name} ({len(mine[0][3])} missions per strategy)")
        axes[1][j].axhline(mine[0][2]["t_max"], color="gray", ls="--", lw=0.8)
        if not any(math.isfinite(t) for d in times for t in d):
            axes[1][j].set_ylim(0.0, 1.1 * mine[0][2]["t_max"])
    fig.tight_layout()
    path = out / "benchmark.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
