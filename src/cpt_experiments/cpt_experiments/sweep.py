"""Parameter sweeps and Monte Carlo batches as Dask tasks, stored as they finish, resumable (the plan and
its store: ``plan.py``; the Dask execution: ``dask_run.py``; here: opening a run, running it, its outputs).

A run is a *plan*: the Cartesian grid of scenario keys (no key = one cell, a Monte Carlo batch)
and N missions per cell with the same seeds ``mc.mission_seeds(seed, N)`` in every cell, so cells
are paired and each cell's mission i is ``cpt mission --seed <seed i>`` with that cell's scenario.
Missions run in batches (one Dask task = several missions, so scheduling costs little beside a
~0.3 s mission) on a local cluster or an existing one (``dask.distributed``: its scheduler
re-runs the tasks of a worker that dies). Each finished task's missions are appended to
``DIR/store/missions.csv`` at once, so an interrupted run loses only running tasks and
``--resume`` runs only the missions not stored. The final files are always built from the store,
so a resumed run writes the same files as an uninterrupted one (apart from wall times).
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cpt_experiments import montecarlo as mc
from cpt_experiments.dask_run import TaskProgress, connect, execute
from cpt_experiments.plan import (
    DEFAULT_OBJECTIVE,
    RANKABLE,
    Axis,
    Plan,
    Store,
    check_plan,
    check_rows,
    fmt_value,
    from_row,
    make_plan,
)
from cpt_mission.errors import CptError


# -------------------------------------------------------------------------------------- results
def results_by_cell(rows: list[dict[str, str]], plan: Plan) -> list[list[dict]]:
    """The parsed missions of each cell, by index (what summarise() and the plots take)."""
    cells: list[list[dict]] = [[] for _ in plan.cells]
    for r in rows:
        d = from_row(r)
        cells[d["cell"]].append(d)
    for c in cells:
        c.sort(key=lambda d: d["index"])
    return cells


def cell_summaries(rows: list[dict[str, str]], plan: Plan) -> list[dict]:
    """summary.json of each cell; a cell's ``wall_s`` is the sum of its missions' run times."""
    out = []
    for ms in results_by_cell(rows, plan):
        out.append(mc.summarise(ms, float(sum(m["wall_s"] or 0.0 for m in ms))))
    return out


@dataclass(frozen=True)
class Objective:
    """How the best cell is chosen: summary keys, each maximised or minimised, in order (ties → next)."""

    terms: tuple[tuple[str, str], ...]

    def text(self) -> str:
        return ", then ".join(f"{d} {k}" for d, k in self.terms)

    def rank(self, summary: dict) -> tuple:
        key = []
        for d, k in self.terms:
            v = summary.get(k)
            bad = v is None or (isinstance(v, float) and math.isnan(v))
            key.append((bad, 0.0 if bad else (-v if d == "max" else v)))
        return tuple(key)


def parse_objective(text: str) -> Objective:
    """``max:success_rate,min:mean_error_m``: the best cell by the first term, ties by the next."""
    terms = []
    for part in text.split(","):
        d, _, k = part.strip().partition(":")
        if d not in ("max", "min") or not k:
            raise CptError(f"--objective {text!r}: expected max:KEY or min:KEY terms, e.g. {DEFAULT_OBJECTIVE}")
        if k not in RANKABLE:
            import difflib

            near = difflib.get_close_matches(k, RANKABLE, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else f"; one of {', '.join(RANKABLE)}"
            raise CptError(f"--objective {text!r}: {k!r} is not a summary key{hint}")
        terms.append((d, k))
    return Objective(tuple(terms))


def best_cell(summaries: list[dict], objective: Objective) -> int:
    return min(range(len(summaries)), key=lambda i: (objective.rank(summaries[i]), i))


def write_missions_csv(path: Path, rows: list[dict[str, str]], plan: Plan, with_grid: bool) -> None:
    """The tidy per-mission table: one row a mission, (cell, grid values,) the missions.csv columns.

    Values are written as stored (the strings DictWriter made from the mission dict), so a
    Monte Carlo's missions.csv is the one it always was.
    """
    ordered = sorted(rows, key=lambda r: (int(r["cell"]), int(r["index"])))
    keys = [a.key for a in plan.axes] if with_grid else []
    fields = (["cell", *keys] if with_grid else []) + mc.CSV_FIELDS
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(fields)
        for r in ordered:
            cell = plan.cells[int(r["cell"])]
            head = [r["cell"], *[fmt_value(cell.params[k]) for k in keys]] if with_grid else []
            w.writerow(head + [r.get(k, "") for k in mc.CSV_FIELDS])


def _csv_value(v: Any) -> Any:
    return json.dumps(v) if isinstance(v, list | dict) else ("" if v is None else v)


def write_sweep_outputs(out: Path, plan: Plan, rows: list[dict[str, str]], objective: Objective,
                        heatmap: tuple[str, str] | None = None, at: dict[str, Any] | None = None) -> dict:
    """sweep.json, sweep.csv (a row a cell), missions.csv (a row a mission), heatmap PNG, scenario.json.

    Returns sweep.json's content; ``heatmap``/``at`` choose the 2-D slice (default: the first two
    grid keys, the other keys at the best cell's values).
    """
    summaries = cell_summaries(rows, plan)
    best = best_cell(summaries, objective)
    keys = [a.key for a in plan.axes]
    doc = {
        "kind": "sweep", "scenario": plan.base["name"], "sets": list(plan.sets),
        "grid": {a.key: list(a.values) for a in plan.axes}, "runs": plan.runs, "seed": plan.seed,
        "cells_n": len(plan.cells), "missions": plan.total,
        "objective": objective.text(),
        "best": {"cell": best, "params": plan.cells[best].params, "summary": summaries[best]},
        "cells": [{"cell": c.index, "params": c.params, "summary": s} for c, s in zip(plan.cells, summaries, strict=True)],
    }
    (out / "sweep.json").write_text(json.dumps(doc, indent=1) + "\n")
    skeys = list(summaries[0].keys())
    with open(out / "sweep.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow([*keys, *skeys])
        for c, s in zip(plan.cells, summaries, strict=True):
            w.writerow([fmt_value(c.params[k]) for k in keys] + [_csv_value(s[k]) for k in skeys])
    write_missions_csv(out / "missions.csv", rows, plan, with_grid=True)
    (out / "scenario.json").write_text(json.dumps(plan.base, indent=2) + "\n")
    files = [out / "sweep.json", out / "sweep.csv", out / "missions.csv"]
    if keys:
        files.append(write_heatmap(out, plan, summaries, best, heatmap, at))
    doc["files"] = [str(p) for p in files]
    return doc


def heatmap_slice(plan: Plan, best: int, heatmap: tuple[str, str] | None, at: dict[str, Any] | None
                  ) -> tuple[str, str | None, dict[str, Any]]:
    """The 2-D slice to draw: x key, y key (None for a 1-D grid), the fixed values of the others."""
    keys = [a.key for a in plan.axes]
    if heatmap:
        x, y = heatmap
        for k in (x, y):
            if k not in keys:
                raise CptError(f"--heatmap {x},{y}: {k!r} is not a --grid key ({', '.join(keys)})")
        if x == y:
            raise CptError(f"--heatmap {x},{y}: two different grid keys, please")
    else:
        x, y = keys[0], (keys[1] if len(keys) > 1 else None)
    fixed = {k: plan.cells[best].params[k] for k in keys if k not in (x, y)}
    for k, v in (at or {}).items():
        if k not in keys:
            raise CptError(f"--at {k}: not a --grid key ({', '.join(keys)})")
        if k in (x, y):
            raise CptError(f"--at {k}: that key is an axis of the heat map")
        axis = next(a for a in plan.axes if a.key == k)
        match = [a for a in axis.values if json.dumps(a) == json.dumps(v) or fmt_value(a) == fmt_value(v)]
        if not match:
            raise CptError(f"--at {k}={fmt_value(v)}: not one of the grid values "
                           f"{', '.join(fmt_value(a) for a in axis.values)}")
        fixed[k] = match[0]
    return x, y, fixed


def write_heatmap(out: Path, plan: Plan, summaries: list[dict], best: int,
                  heatmap: tuple[str, str] | None = None, at: dict[str, Any] | None = None) -> Path:
    from cpt_experiments.plots import plot_sweep_heatmaps

    x, y, fixed = heatmap_slice(plan, best, heatmap, at)
    axes = {a.key: list(a.values) for a in plan.axes}
    xs, ys = axes[x], (axes[y] if y else [None])
    grids = {k: [[math.nan] * len(xs) for _ in ys] for k in ("success_rate", "mean_error_m", "mean_t_d_s")}
    mark = None
    for c, s in zip(plan.cells, summaries, strict=True):
        if any(json.dumps(c.params[k]) != json.dumps(v) for k, v in fixed.items()):
            continue
        i = xs.index(c.params[x])
        j = ys.index(c.params[y]) if y else 0
        for k in grids:
            v = s[k]
            grids[k][j][i] = math.nan if v is None else (100.0 * v if k == "success_rate" else v)
        if c.index == best:
            mark = (i, j)
    name = "heatmap" + (f"_{x}_{y}" if heatmap else "") + "".join(f"_{k}={fmt_value(v)}" for k, v in fixed.items()
                                                                   if at and k in at)
    path = out / f"{name}.png"
    where = ", ".join(f"{k}={fmt_value(v)}" for k, v in fixed.items())
    title = (f"scenario {plan.base['name']}, {plan.runs} missions a cell, seed {plan.seed}"
             + (f"; {where}" if where else ""))
    plot_sweep_heatmaps(path, x, [fmt_value(v) for v in xs], y, [fmt_value(v) for v in ys] if y else [],
                        grids, mark, title)
    return path


# ------------------------------------------------------------------------------------- a run
@dataclass
class Run:
    """A run's store opened and checked against its plan: what is stored, what is left."""

    plan: Plan
    store: Store
    rows: list[dict[str, str]]
    done: set[tuple[int, int]]
    new: bool = False

    @property
    def pending(self) -> list[tuple[int, int, int]]:
        seeds = self.plan.seeds
        return [(c.index, i, seeds[i]) for c in self.plan.cells for i in range(self.plan.runs)
                if (c.index, i) not in self.done]


def open_run(kind: str, out: Path, resume: bool, scenario: str | None, sets: list[str] | None,
             grid: list[str] | list[Axis] | None, runs: int | None, seed: int | None,
             validate: Callable[[Plan], None] | None = None) -> Run:
    """Plan and store of a new run (``out`` must be writable) or of ``--resume out``.

    Resuming, arguments left out (None) are taken from the stored manifest and arguments given
    must match it; everything is checked before any mission runs (``validate`` adds the
    caller's own checks of the plan before anything is written).
    """
    manifest = None
    if resume:
        store, manifest = Store.resume(out)
        scenario = manifest["scenario"] if scenario is None else scenario
        sets = list(manifest["sets"]) if sets is None else sets
        if grid is None:
            grid = [Axis(a["key"], tuple(a["values"])) for a in manifest["grid"]]
        runs = manifest["runs"] if runs is None else runs
        seed = manifest["seed"] if seed is None else seed
    if runs is None:
        raise CptError("--runs N is required (or --resume DIR)")
    plan = make_plan(kind, scenario or "paper", sets or [], grid or [], runs, 0 if seed is None else seed)
    if validate:
        validate(plan)
    if manifest is not None:
        check_plan(manifest, plan, out)
    else:
        store = Store.create(out, plan)
    rows = store.read()
    return Run(plan, store, rows, check_rows(rows, plan, store), new=manifest is None)


@dataclass
class Outcome:
    """What ``execute_run`` did: every stored row afterwards, and whether Ctrl-C stopped it."""

    rows: list[dict[str, str]]
    interrupted: bool
    wall_s: float
    ran: int
    cluster: str


def execute_run(run: Run, scheduler: str | None, workers: int, batch: int | None = None,
                json_progress: bool = False, stream=None,
                on_start: Callable[[str, int, int], None] | None = None) -> Outcome:
    """Run a run's pending missions on Dask (local cluster or ``scheduler``), storing as they finish."""
    pending = run.pending
    t0 = time.perf_counter()
    desc, interrupted = "nothing to run", False
    progress = TaskProgress(run.plan, run.done, json_lines=json_progress, stream=stream)
    ran = [0]

    def on_task(results: list[dict], worker: str) -> None:
        ran[0] += len(results)
        progress.update(results, worker)

    if pending:
        try:
            # no more local processes than tasks could keep busy
            with connect(scheduler, max(1, min(workers, len(pending)))) as cluster:
                desc = cluster.description
                progress.restart_clock()
                if on_start:
                    on_start(desc, len(run.done), len(pending))
                interrupted = execute(cluster, run.plan, pending, run.store, on_task, batch)
        except BaseException:  # no cluster, a refused worker, Ctrl-C while starting: leave no empty run
            if run.new:
                run.store.discard_if_empty()
            raise
    elif on_start:
        on_start(desc, len(run.done), 0)
    if interrupted and run.new:
        run.store.discard_if_empty()
        if not run.store.table.exists():
            return Outcome([], True, time.perf_counter() - t0, 0, desc)
    return Outcome(run.store.read(), interrupted, time.perf_counter() - t0, ran[0], desc)
