"""`cpt benchmark`: every strategy x scenario on the same mission seeds, by the Monte Carlo batch code.

Each cell (strategy, scenario) is one ``montecarlo.run_batch`` over ``montecarlo.mission_seeds(seed,
runs)`` with the scenario loaded with its ``strategy`` set, so mission *i* of every cell meets the
same plume, flow and sensor noise (the world depends on the seed only, never on the vehicle's path)
and the ``paper`` cell is `cpt montecarlo --seed S --runs N` exactly (same function, same seeds).

Two success rules, side by side:

* **the paper's** (Li et al. Sec. IV): declared within the success radius (10 m) by T_max — with
  Table I's outcome counts and 95 % Wilson intervals, the mean error, T_D and T_T over successful
  missions, and the search path (``path_m``: the true track from the start to the declaration)
  over successful missions, also divided by the straight-line distance start -> source (GSL's
  search-distance measure, 1 = a straight run);
* **the references'** (GSL ``checkSourceFound``, OTTO): the vehicle itself came within R
  (``mission.arrival_radius``, ``--arrival-radius``, default 2 m) of the source by T_max, no
  declaration needed — the share that arrived, P(never arrived), and the median / 90th / 99th
  percentile of the arrival time over *all* missions (a mission that never arrived counts as
  arriving after T_max, so a percentile above the arrived share is "> T_max"), as OTTO reports.

Why a strategy loses, measured (``causes``): each mission that did not succeed is spurious
(declared beyond the radius; ``mean_spurious_downflow_m`` says where along the flow), never came
within the success radius by T_max (``never_near``: the search did not find the source's
neighbourhood), or came within it and ran out of time undeclared (``near_undeclared``: the
declaration rule did not fire, with the LCDPs it had there, ``lcdp_near``); and the share of the
search time before the declaration out of the plume (``no_contact_share``: no detection in the
last λ s).
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from cpt_experiments import montecarlo as mc

__all__ = ["CELL_KEYS", "MISSION_FIELDS", "cell_summary", "markdown_table", "plot_benchmark", "quantile", "run_cells",
           "why_sentences", "write_outputs"]

#: benchmark.json: the fixed keys of every cell, in this order (the paper's rule, then the references')
CELL_KEYS = ("strategy", "scenario", "runs", "success_rate", "spurious", "over_time", "mean_error_m", "mean_t_d_s",
             "mean_t_mission_s", "mean_path_m", "arrival_radius_m", "arrival_rate", "never_arrived",
             "t_arrive_median_s", "t_arrive_p90_s", "t_arrive_p99_s")
#: benchmark.csv: one row per mission
MISSION_FIELDS = ["strategy", "scenario", "index", "seed", "outcome", "declared_x", "declared_y", "error_m", "dx_m",
                  "dy_m", "downflow_m", "t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "path_m", "path_total_m",
                  "path_ratio", "collisions", "wall_s", "t_arrive_s", "t_within_s", "min_distance_m", "lcdp_near",
                  "t_no_contact_s", "t_search_s", "method"]
#: the arrival-time percentiles reported (OTTO: median and 99th; the 90th between)
QUANTILES = ((0.5, "t_arrive_median_s"), (0.9, "t_arrive_p90_s"), (0.99, "t_arrive_p99_s"))


def straight_line(scenario: dict) -> float:
    """m from the start (home) to the true source: the shortest possible search."""
    return math.dist(scenario["home"], scenario["source"])


def quantile(values: list[float], q: float) -> float | None:
    """The q-quantile (linear between order statistics, numpy's default) of ``values``, where +inf
    stands for "never arrived"; None when it falls on or next to such a mission (it is > T_max)."""
    xs = sorted(values)
    if not xs:
        return None
    pos = q * (len(xs) - 1)
    lo, hi = math.floor(pos), math.ceil(pos)
    if not math.isfinite(xs[hi]):
        return None
    return float(xs[lo] + (xs[hi] - xs[lo]) * (pos - lo))


def _median(xs: list) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(np.median(xs)) if xs else None


def cell_summary(strategy: str, name: str, scenario: dict, results: list[dict], wall_s: float) -> dict:
    """``montecarlo.summarise`` of one cell plus the benchmark's keys (intervals, paths, the
    references' rule, the loss causes)."""
    s = mc.summarise(results, wall_s)
    n = s["runs"]
    succ = [r for r in results if r["outcome"] == "success"]
    d0 = straight_line(scenario)
    paths = [r["path_m"] for r in succ if r.get("path_m") is not None]
    arrive = [r["t_arrive_s"] if r.get("t_arrive_s") is not None else math.inf for r in results]
    arrived = sum(math.isfinite(a) for a in arrive)
    radius = scenario["mission"]["success_radius"]
    near = [r for r in results if r["outcome"] == "over_time" and r.get("t_within_s") is not None]
    spurious = [r for r in results if r["outcome"] == "spurious"]
    search = sum(r.get("t_search_s") or 0.0 for r in results)
    s.update({
        "strategy": strategy, "scenario": name,
        "method": sorted({r.get("method") for r in results if r.get("method")}),
        "declared_by": declared_by(scenario),
        "spurious_ci95": list(mc.wilson_interval(s["spurious"], n)),
        "over_time_ci95": list(mc.wilson_interval(s["over_time"], n)),
        "mean_path_m": float(np.mean(paths)) if paths else None,
        "mean_path_ratio": float(np.mean(paths) / d0) if paths and d0 > 0 else None,
        "straight_line_m": d0,
        # the references' rule: the vehicle came within R of the source by T_max
        "arrival_radius_m": scenario["mission"]["arrival_radius"],
        "arrived": arrived,
        "arrival_rate": arrived / n if n else None,
        "arrival_rate_ci95": list(mc.wilson_interval(arrived, n)),
        "never_arrived": (n - arrived) / n if n else None,
        "never_arrived_ci95": list(mc.wilson_interval(n - arrived, n)),
        **{key: quantile(arrive, q) for q, key in QUANTILES},
        # why a mission did not succeed
        "success_radius_m": radius,
        "causes": {"spurious": len(spurious),
                   "never_near": sum(r["outcome"] == "over_time" and r.get("t_within_s") is None for r in results),
                   "near_undeclared": len(near),
                   "aborted": sum(r["outcome"] == "aborted" for r in results)},
        "mean_spurious_downflow_m": mc._mean([r.get("downflow_m") for r in spurious]),
        "lcdp_near_median_undeclared": _median([r.get("lcdp_near") for r in near]),
        "lcdp_near_median_success": _median([r.get("lcdp_near") for r in succ]),
        "no_contact_share": (sum(r.get("t_no_contact_s") or 0.0 for r in results) / search) if search > 0 else None,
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


def _t(x) -> str:
    return "> T_max" if x is None else f"{x:.0f}"


def declared_by(scenario: dict) -> str:
    """How a cell's strategy declares: its declarator and settings, or its own rule."""
    from cpt_mission.layers import declare_method

    method = declare_method(scenario)
    d = scenario["declare"]
    if method == "siz_t":
        return f"siz_t {d['eps_t']:g} m / {d['n_dec']}"
    return method


def _below(rows: list[dict]) -> list[dict]:
    """The strategies with fewer successes than the paper's on this scenario (all but the paper
    when it is not in the table)."""
    paper = next((s for s in rows if s["strategy"] == "paper"), None)
    return [s for s in rows if s["strategy"] != "paper" and (paper is None or s["success"] < paper["success"])]


def markdown_table(summaries: list[dict], sentences: bool = True) -> str:
    """The benchmark tables, per scenario: both success rules side by side, then why each strategy
    below the paper's loses, and (``sentences``) one sentence per such strategy (Markdown: the
    results section of docs/strategies.md and benchmark.md)."""
    out = []
    for name in dict.fromkeys(s["scenario"] for s in summaries):
        rows = [s for s in summaries if s["scenario"] == name]
        r0 = rows[0]
        out.append(f"**{name}** ({r0['runs']} missions per strategy; straight line start → source "
                   f"{r0['straight_line_m']:.1f} m). Success: declared within {r0['success_radius_m']:g} m by "
                   f"T_max (the paper's rule); arrived: the vehicle came within {r0['arrival_radius_m']:g} m of "
                   "the source by T_max (the references' rule; arrival-time percentiles over all missions).\n")
        out.append("| strategy | declares by | success [95 % CI] | spurious | over time | mean error (m) | T̄_D (s) | "
                   "arrived [95 % CI] | never arrived | arrival median / 90th / 99th (s) | T̄_T (s) | path / straight |")
        out.append("|---" * 12 + "|")
        for s in rows:
            n = s["runs"]
            out.append(f"| {s['strategy']} | {s.get('declared_by', '—')} | {_pct(s['success'], n, s['success_rate_ci95'])} | "
                       f"{_pct(s['spurious'], n, s['spurious_ci95'])} | {_pct(s['over_time'], n, s['over_time_ci95'])} | "
                       f"{_num(s['mean_error_m'], '.2f')} | {_num(s['mean_t_d_s'], '.0f')} | "
                       f"{_pct(s['arrived'], n, s['arrival_rate_ci95'])} | "
                       f"{_pct(n - s['arrived'], n, s['never_arrived_ci95'])} | "
                       f"{_t(s['t_arrive_median_s'])} / {_t(s['t_arrive_p90_s'])} / {_t(s['t_arrive_p99_s'])} | "
                       f"{_num(s['mean_t_mission_s'], '.0f')} | {_num(s['mean_path_ratio'], '.1f')} |")
        out.append("")
        below = _below(rows)
        if below:
            out.append(f"Why a strategy below the paper's loses on {name} (missions that did not succeed, by cause; "
                       "time out of the plume = share of the search time before the declaration without a "
                       "detection in the last λ s):\n")
            out.append("| strategy | not successful | spurious (mean down-flow offset) | never within "
                       f"{r0['success_radius_m']:g} m | within {r0['success_radius_m']:g} m, undeclared (median LCDPs there) "
                       "| out of the plume |")
            out.append("|---" * 6 + "|")
            for s in [*(x for x in rows if x["strategy"] == "paper"), *below]:
                c, n = s["causes"], s["runs"]
                sp = (f"{c['spurious']} ({_num(s['mean_spurious_downflow_m'], '+.1f')} m)" if c["spurious"]
                      else "0")
                nu = (f"{c['near_undeclared']} ({_num(s['lcdp_near_median_undeclared'], '.0f')})"
                      if c["near_undeclared"] else "0")
                share = s["no_contact_share"]
                out.append(f"| {s['strategy']} | {n - s['success']} of {n} | {sp} | {c['never_near']} | {nu} | "
                           f"{'—' if share is None else f'{100 * share:.0f} %'} |")
            out.append("")
            if sentences:
                out += [f"* {line}" for line in why_sentences(rows)]
                out.append("")
    return "\n".join(out)


def why_sentences(rows: list[dict]) -> list[str]:
    """One sentence per peer on one scenario: for one below the paper's, its main loss cause with
    the numbers of the why table (nothing the tables do not show); for another, that it is not below."""
    paper = next((s for s in rows if s["strategy"] == "paper"), None)
    below = {s["strategy"] for s in _below(rows)}
    out = []
    for s in rows:
        if s["strategy"] == "paper":
            continue
        c, n = s["causes"], s["runs"]
        if s["strategy"] not in below:
            out.append(f"**{s['strategy']}** ({s['success']} of {n} successes against the paper's "
                       f"{paper['success']}) is not below the paper's strategy here.")
            continue
        lost = n - s["success"]
        head = f"**{s['strategy']}** ({s['success']} of {n} successes"
        head += f" against the paper's {paper['success']})" if paper else ")"
        share = s["no_contact_share"]
        plume = "" if share is None else f"; it was out of the plume {100 * share:.0f} % of its search time" + (
            f" (the paper {100 * paper['no_contact_share']:.0f} %)" if paper and paper.get("no_contact_share") is not None
            else "")
        main = max(("spurious", "never_near", "near_undeclared"), key=lambda k: c[k])
        if main == "near_undeclared":
            why = (f"{c['near_undeclared']} of its {lost} failures came within {s['success_radius_m']:g} m of the source "
                   f"and ran out of time undeclared, with a median of {_num(s['lcdp_near_median_undeclared'], '.0f')} "
                   f"LCDPs there ({s.get('declared_by', 'its rule')} did not fire)")
        elif main == "never_near":
            why = (f"{c['never_near']} of its {lost} failures never came within {s['success_radius_m']:g} m of the "
                   "source by T_max")
        else:
            why = (f"{c['spurious']} of its {lost} failures were spurious declarations, on average "
                   f"{_num(s['mean_spurious_downflow_m'], '+.1f')} m along the flow from the source (+ = down-flow)")
        out.append(f"{head}: {why}{plume}.")
    return out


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
    """One column per scenario: the declaration error (top) and the declaration time (middle) of
    every strategy's declared missions as box plots, success rate in the labels; the share of
    missions whose vehicle had arrived within R of the source against time (bottom: the
    references' rule)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(c[1] for c in cells))
    fig, axes = plt.subplots(3, len(names), figsize=(4.8 * len(names), 11), squeeze=False)
    for j, name in enumerate(names):
        mine = [c for c in cells if c[1] == name]
        labels = []
        errs, times = [], []
        t_max = mine[0][2]["t_max"]
        for strategy, _, _scenario, results, _ in mine:
            ok = sum(r["outcome"] == "success" for r in results)
            labels.append(f"{strategy}\n{100 * ok / len(results):.0f} %")
            decl = [r for r in results if r["declared"] is not None]
            errs.append([r["error_m"] for r in decl] or [math.nan])
            times.append([r["t_declare_s"] for r in decl] or [math.nan])
            arr = sorted(r["t_arrive_s"] for r in results if r.get("t_arrive_s") is not None)
            frac = np.arange(1, len(arr) + 1) / len(results)
            axes[2][j].step([0.0, *arr, t_max], [0.0, *frac, frac[-1] if len(arr) else 0.0], where="post",
                            label=strategy)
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
        axes[1][j].axhline(t_max, color="gray", ls="--", lw=0.8)
        if not any(math.isfinite(t) for d in times for t in d):
            axes[1][j].set_ylim(0.0, 1.1 * t_max)
        r_arr = mine[0][2]["mission"]["arrival_radius"]
        axes[2][j].set_xlim(0.0, t_max)
        axes[2][j].set_ylim(0.0, 1.0)
        axes[2][j].set_xlabel("mission time (s)")
        axes[2][j].set_ylabel(f"arrived within {r_arr:g} m")
        axes[2][j].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path = out / "benchmark.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
