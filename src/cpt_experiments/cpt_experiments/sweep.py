"""Parameter sweeps and Monte Carlo batches as Dask tasks, stored as they finish, resumable.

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

import copy
import csv
import hashlib
import io
import itertools
import json
import logging
import math
import os
import sys
import time
import uuid
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import Any

import cpt_experiments
from cpt_experiments import montecarlo as mc
from cpt_mission import scenario as scn
from cpt_mission.errors import CptError
from cpt_mission.files import NotAFile, open_regular

FORMAT = 3  # 2: the active_ticks column; 3: the references' rule and the loss measures (t_arrive_s ...)
STORE_FIELDS = ["cell", *mc.CSV_FIELDS]
# A task's missions: up to 50 while much is left, so Dask's cost per task (~5 ms measured with 2
# workers) is ~0.03 % of a task (50 x ~0.3 s); fewer towards the end so the workers finish
# together (a 1000-mission run ends with single-mission tasks: ~1.5 % of those few tasks).
MIN_BATCH, MAX_BATCH = 1, 50
MAX_AXIS_VALUES = 10_000
DEFAULT_OBJECTIVE = "max:success_rate,min:mean_error_m,min:mean_t_d_s"
# summary.json keys an objective may rank by (numbers; None ranks last)
RANKABLE = ("success_rate", "success", "spurious", "over_time", "mean_error_m", "mean_dx_m", "mean_dy_m",
            "mean_downflow_m", "within_2m", "within_2_5m", "within_5_10m", "mean_t_d_s", "mean_t_mission_s",
            "mean_error_declared_m", "collisions", "verified")
_INT_FIELDS = {"cell", "index", "seed", "lcdp_count", "collisions", "lcdp_near"}
_STR_FIELDS = {"outcome"}
_TICKS_FIELDS = {"active_ticks"}
_BOOL_FIELDS = {"verified"}

log = logging.getLogger(__name__)


# --------------------------------------------------------------------------------------- the grid
@dataclass(frozen=True)
class Axis:
    """One ``--grid KEY=VALUES``: the key exactly as given and its values in order."""

    key: str
    values: tuple


def _number(text: str, spec: str) -> Decimal:
    try:
        d = Decimal(text.strip())
    except InvalidOperation:
        raise CptError(f"--grid {spec!r}: {text.strip()!r} is not a number") from None
    if not d.is_finite():
        raise CptError(f"--grid {spec!r}: {text.strip()!r} is not a finite number")
    return d


def parse_grid(spec: str) -> Axis:
    """Parse ``KEY=START:STOP:STEP`` (stop included), ``KEY=V1,V2,...`` or ``KEY=[YAML list]``.

    Values are read as ``--set`` reads them (YAML), so ``--grid k=4`` means what ``--set k=4`` does;
    ranges are computed in decimal so ``0.1:0.3:0.1`` gives 0.1, 0.2, 0.3 and not 0.30000000000000004.
    """
    import yaml

    hint = "expected KEY=START:STOP:STEP or KEY=V1,V2,... (e.g. declare.eps_t=2:10:1, declare.n_dec=3,4,6)"
    if "=" not in spec:
        raise CptError(f"--grid {spec!r}: {hint}")
    key, _, text = spec.partition("=")
    key, text = key.strip(), text.strip()
    if not key:
        raise CptError(f"--grid {spec!r}: empty key; {hint}")
    if not text:
        raise CptError(f"--grid {spec!r}: no values; {hint}")
    if text.startswith("["):
        try:
            values = yaml.safe_load(text)
        except yaml.YAMLError:
            raise CptError(f"--grid {spec!r}: {text!r} is not a YAML list") from None
        if not isinstance(values, list) or not values:
            raise CptError(f"--grid {spec!r}: expected a non-empty list of values")
    elif ":" in text and "," not in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise CptError(f"--grid {spec!r}: a range is START:STOP:STEP (stop included), e.g. 2:10:1")
        start, stop, step = (_number(p, spec) for p in parts)
        if step <= 0:
            raise CptError(f"--grid {spec!r}: the step must be > 0")
        if stop < start:
            raise CptError(f"--grid {spec!r}: the stop {stop} is below the start {start}")
        n = int((stop - start) / step) + 1
        if n > MAX_AXIS_VALUES:
            raise CptError(f"--grid {spec!r}: {n} values; at most {MAX_AXIS_VALUES} per key")
        ds = [start + i * step for i in range(n)]
        values = [int(d) if all(x == x.to_integral_value() for x in ds) else float(d) for d in ds]
    else:
        items = [t.strip() for t in text.split(",")]
        if any(not t for t in items):
            raise CptError(f"--grid {spec!r}: an empty value in the list")
        values = [scn.parse_set(f"{key}={t}")[1] for t in items]
    canon = [json.dumps(v, sort_keys=True) for v in values]
    dup = next((v for v, c in zip(values, canon, strict=True) if canon.count(c) > 1), None)
    if dup is not None:
        raise CptError(f"--grid {spec!r}: the value {dup!r} is given twice")
    if len(values) > MAX_AXIS_VALUES:
        raise CptError(f"--grid {spec!r}: {len(values)} values; at most {MAX_AXIS_VALUES} per key")
    return Axis(key, tuple(values))


@dataclass(frozen=True)
class Cell:
    """One grid point: the grid values (keys as given) and the validated scenario they make."""

    index: int
    params: dict
    scenario: dict

    def label(self) -> str:
        return ", ".join(f"{k}={_fmt_value(v)}" for k, v in self.params.items()) or "(no grid)"


def _fmt_value(v: Any) -> str:
    return json.dumps(v) if isinstance(v, list | dict) else str(v)


def _set_text(key: str, value: Any) -> str:
    # JSON is YAML flow syntax; parse_set reads it back to the same value
    return f"{key}={json.dumps(value)}"


def _declare_axes(keys: list[str]) -> frozenset[str]:
    """The ``declare.*`` keys a grid gives (a ``declare`` block axis gives all of them)."""
    out = {k.split(".", 1)[1] for k in keys if k.startswith("declare.")}
    if "declare" in keys:
        out |= set(scn.load_scenario("paper")["declare"])
    return frozenset(out)


def build_cells(scenario: str, sets: list[str], axes: list[Axis]) -> list[Cell]:
    """Every grid cell's scenario, validated before any mission runs (the scenario's one-line errors).

    Each axis value is validated once with the scenario loader; a cell is the base scenario with
    its values set (as the loader coerced them) and the loader's cross-key checks (area, source,
    home, obstacles), so a 10^4-cell grid takes no 10^4 YAML loads.
    """
    keys = [a.key for a in axes]
    for k in keys:
        if keys.count(k) > 1:
            raise CptError(f"--grid {k}: the key is given twice; give all its values in one --grid")
    set_keys = {scn.parse_set(s)[0] for s in sets}
    for k in keys:
        if k in set_keys:
            raise CptError(f"{k} is both --set and --grid; give it once")
    try:
        base = scn.load_scenario(scenario, sets)
    except scn.ScenarioError as exc:
        raise CptError(str(exc)) from None
    coerced: list[list[Any]] = []
    for a in axes:
        vals = []
        for v in a.values:
            try:
                one = scn.load_scenario(scenario, [*sets, _set_text(a.key, v)])
            except scn.ScenarioError as exc:
                raise CptError(f"--grid {a.key}={_fmt_value(v)}: {exc}") from None
            try:
                vals.append(scn.get(one, a.key))  # a block's value: the block with the mapping's keys set
            except (KeyError, TypeError):
                raise CptError(f"--grid {a.key}: not a single scenario value; give a leaf key") from None
        coerced.append(vals)
    # the declarator of each cell: the cell's strategy's own rule unless declare.* is given (the loader's rule)
    given = scn.declare_given(scenario, sets) | _declare_axes(keys)
    cells = []
    for i, combo in enumerate(itertools.product(*[range(len(a.values)) for a in axes])):
        s = copy.deepcopy(base)
        for a, vals, j in zip(axes, coerced, combo, strict=True):
            *head, last = a.key.split(".")
            node = s
            for h in head:
                node = node[h]
            node[last] = copy.deepcopy(vals[j])
        scn.resolve_declare(s, given)
        params = {a.key: a.values[j] for a, j in zip(axes, combo, strict=True)}
        if len(axes) > 1:
            try:
                scn._check_consistency(s)  # the loader's cross-key checks, for this combination
            except scn.ScenarioError as exc:
                label = ", ".join(f"{k}={_fmt_value(v)}" for k, v in params.items())
                raise CptError(f"--grid cell {label}: {exc}") from None
        cells.append(Cell(i, params, s))
    return cells


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:16]


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


@dataclass(frozen=True)
class Plan:
    """What a run computes: its cells and paired seeds. Its manifest is its identity on disk."""

    kind: str  # "sweep" or "montecarlo"
    scenario_arg: str
    sets: tuple[str, ...]
    axes: tuple[Axis, ...]
    runs: int
    seed: int
    cells: tuple[Cell, ...]

    @property
    def seeds(self) -> list[int]:
        return mc.mission_seeds(self.seed, self.runs)

    @property
    def base(self) -> dict:
        return self.cells[0].scenario

    @property
    def total(self) -> int:
        return self.runs * len(self.cells)

    def manifest(self) -> dict:
        return {
            "format": FORMAT, "kind": self.kind, "cpt_version": cpt_experiments.__version__,
            "scenario": self.scenario_arg, "sets": list(self.sets),
            "grid": [{"key": a.key, "values": list(a.values)} for a in self.axes],
            "runs": self.runs, "seed": self.seed,
            "cells": [{"cell": c.index, "params": c.params, "scenario_sha256": _digest(c.scenario)} for c in self.cells],
            "base_scenario": self.cells[0].scenario,
        }


def make_plan(kind: str, scenario: str, sets: list[str], grid: list[str] | list[Axis], runs: int, seed: int) -> Plan:
    """Validate everything a run needs (grid specs, every cell's scenario, runs, seed) up front."""
    if runs < 1:
        raise CptError(f"--runs {runs}: expected at least 1")
    if not 0 <= seed < 2**32:
        raise CptError(f"--seed {seed}: expected an integer in 0 .. 4294967295")
    axes = [g if isinstance(g, Axis) else parse_grid(g) for g in grid]
    cells = build_cells(scenario, list(sets), axes)
    return Plan(kind, scenario, tuple(sets), tuple(axes), runs, seed, tuple(cells))


# ------------------------------------------------------------------------------------- the store
def to_row(result: dict) -> dict:
    """A mission dict as store/missions.csv columns (the same cells ``missions.csv`` always had)."""
    return mc.to_row(result)


def from_row(row: dict) -> dict:
    """A stored row (strings) back to the mission dict fields summarise() and the plots read."""
    out: dict[str, Any] = {}
    for k in STORE_FIELDS:
        v = row.get(k, "")
        if v == "" or v is None:
            out[k] = None
        elif k in _INT_FIELDS:
            out[k] = int(v)
        elif k in _STR_FIELDS:
            out[k] = v
        elif k in _TICKS_FIELDS:
            out[k] = mc.ticks_from_text(v)
        elif k in _BOOL_FIELDS:
            out[k] = v == "True"
        else:
            out[k] = float(v)
    x, y = out.pop("declared_x"), out.pop("declared_y")
    out["declared"] = None if x is None else [x, y]
    return out


class Store:
    """``DIR/store``: the run's manifest and its append-only mission table (one block per task).

    Rows are appended with one write and an fsync per task; a write cut short by a kill leaves at
    most a partial last line, which ``open`` cuts off (those missions are simply run again).
    """

    def __init__(self, out: Path):
        self.out = out
        self.root = out / "store"
        self.manifest_path = self.root / "manifest.json"
        self.table = self.root / "missions.csv"
        self.created_out = False

    # -- opening
    @classmethod
    def create(cls, out: Path, plan: Plan) -> Store:
        """A new run in ``out``; refuse a folder that holds another run (it may be hours of work)."""
        st = cls(out)
        if st.manifest_path.exists():
            raise CptError(f"{out} already holds a cpt run ({st.manifest_path}); continue it with --resume {out}"
                           " or choose another --out")
        try:
            if out.exists() and not out.is_dir():
                raise CptError(f"--out {out}: exists and is not a folder")
            st.created_out = not out.exists()
            st.root.mkdir(parents=True, exist_ok=True)
            with open(st.table, "w", newline="") as f:
                csv.writer(f).writerow(STORE_FIELDS)
            _write_atomic(st.manifest_path, json.dumps(plan.manifest(), indent=1) + "\n")
        except OSError as exc:
            raise CptError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None
        return st

    @classmethod
    def resume(cls, out: Path) -> tuple[Store, dict]:
        """An existing run's store and manifest (checked against a plan by ``check_plan``)."""
        st = cls(out)
        if not st.manifest_path.is_file():
            raise CptError(f"--resume {out}: no cpt run there ({st.manifest_path} is missing)")
        try:
            manifest = json.loads(st.manifest_path.read_text())
        except (OSError, ValueError) as exc:
            raise CptError(f"--resume {out}: cannot read {st.manifest_path} ({exc})") from None
        if manifest.get("format") != FORMAT:
            raise CptError(f"--resume {out}: store format {manifest.get('format')!r}, this cpt reads {FORMAT}")
        if not os.access(st.table, os.W_OK) or not os.access(out, os.W_OK):
            raise CptError(f"--resume {out}: cannot write there")
        return st, manifest

    # -- rows
    def read(self) -> list[dict[str, str]]:
        """The stored rows (strings, as written), without a partial last line, first copy of each mission."""
        try:
            with open_regular(self.table) as f:
                data = f.read()
        except FileNotFoundError:
            raise CptError(f"{self.table} is missing; the run folder is incomplete") from None
        except NotAFile as exc:
            raise CptError(f"the run's store cannot be read: {exc}") from None
        except OSError as exc:
            raise CptError(f"cannot read {self.table}: {exc.strerror or exc}") from None
        if data and not data.endswith(b"\n"):
            cut = data.rfind(b"\n") + 1
            data = data[:cut]
            with open(self.table, "r+b") as f:  # drop the cut-off line so appends start on a fresh line
                f.truncate(cut)
        rows, seen = [], set()
        reader = csv.DictReader(io.StringIO(data.decode()))
        if reader.fieldnames != STORE_FIELDS:
            raise CptError(f"{self.table}: unexpected columns {reader.fieldnames}")
        for r in reader:
            key = (r["cell"], r["index"])
            if key not in seen:
                seen.add(key)
                rows.append(r)
        return rows

    def discard_if_empty(self) -> None:
        """Undo ``create`` when no mission was stored (the cluster could not be reached, say), so
        the same command can simply be run again."""
        if self.read():
            return
        for p in (self.table, self.manifest_path):
            p.unlink(missing_ok=True)
        for d in (self.root, *([self.out] if self.created_out else [])):
            try:
                d.rmdir()
            except OSError:
                break

    def append(self, results: list[dict]) -> None:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=STORE_FIELDS, extrasaction="ignore", lineterminator="\n")
        for r in results:
            w.writerow(to_row(r))
        with open(self.table, "a", newline="") as f:
            f.write(buf.getvalue())
            f.flush()
            os.fsync(f.fileno())


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def check_plan(manifest: dict, plan: Plan, out: Path) -> None:
    """Refuse to resume ``out`` with a plan other than the one it was started with (one line)."""
    old = manifest
    where = f"--resume {out}"
    if old.get("kind") != plan.kind:
        raise CptError(f"{where}: that folder holds a cpt {old.get('kind')} run, not a {plan.kind}")
    if old.get("cpt_version") != cpt_experiments.__version__:
        raise CptError(f"{where}: it was run with cpt {old.get('cpt_version')}, this is cpt {cpt_experiments.__version__}")
    new = plan.manifest()
    if json.loads(json.dumps(new["grid"])) != old.get("grid"):
        def show(g):
            return " × ".join(f"{a['key']}={','.join(_fmt_value(v) for v in a['values'])}" for a in g) or "no grid"

        raise CptError(f"{where}: that folder holds a sweep of {show(old.get('grid', []))}, not {show(new['grid'])}")
    for k in ("runs", "seed"):
        if old.get(k) != new[k]:
            raise CptError(f"{where}: that folder holds --{k} {old.get(k)}, not --{k} {new[k]}")
    if [c["scenario_sha256"] for c in old.get("cells", [])] != [c["scenario_sha256"] for c in new["cells"]]:
        a, b = _flat(old.get("base_scenario", {})), _flat(new["base_scenario"])
        diff = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
        what = f" (first difference: {diff[0]} = {_fmt_value(a.get(diff[0]))} there, {_fmt_value(b.get(diff[0]))} now)" \
            if diff else ""
        raise CptError(f"{where}: that folder was run with another scenario{what}")


def check_rows(rows: list[dict[str, str]], plan: Plan, store: Store) -> set[tuple[int, int]]:
    """The (cell, index) keys stored, each checked against the plan (a foreign row = a corrupt store)."""
    seeds, done = plan.seeds, set()
    for r in rows:
        try:
            c, i, s = int(r["cell"]), int(r["index"]), int(r["seed"])
        except (TypeError, ValueError):
            raise CptError(f"{store.table}: a row with a bad cell/index/seed: {r}") from None
        if not (0 <= c < len(plan.cells) and 0 <= i < plan.runs and seeds[i] == s):
            raise CptError(f"{store.table}: row cell {c} index {i} seed {s} is not part of this run")
        done.add((c, i))
    return done


# --------------------------------------------------------------------------------- the execution
class VersionMismatch(RuntimeError):
    """A worker's cpt is not the client's: its missions might differ, so it must not run them."""


def worker_cpt_version() -> str:
    return cpt_experiments.__version__


def _worker_address() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return ""


def run_task(jobs: list[tuple[int, int, int]], scenarios: dict[int, dict], client_version: str) -> dict:
    """One Dask task: run missions (cell, index, seed) here; the mission dicts (+ cell, index, wall_s)
    and the worker that ran them (for progress lines only)."""
    if cpt_experiments.__version__ != client_version:
        raise VersionMismatch(f"Dask worker {_worker_address()} runs cpt {cpt_experiments.__version__}, "
                              f"this client cpt {client_version}")
    from cpt_mission.mission import run_mission

    out = []
    for cell, index, seed in jobs:
        t0 = time.perf_counter()
        r = run_mission(scenarios[cell], seed)
        r["cell"], r["index"], r["wall_s"] = cell, index, time.perf_counter() - t0
        out.append(r)
    return {"worker": _worker_address(), "missions": out}


def guided_batch(remaining: int, nthreads: int) -> int:
    """Missions in the next task: large while much is left, small at the end so workers finish together."""
    return min(MAX_BATCH, max(MIN_BATCH, math.ceil(remaining / (4 * max(1, nthreads)))))


@dataclass
class Cluster:
    """A connected Dask client and what the run reports about it."""

    client: Any
    description: str
    local: bool

    def nthreads(self) -> int:
        return max(1, sum(self.client.nthreads().values()))


def _check_workers(client: Any, where: str) -> None:
    mine = cpt_experiments.__version__
    versions = client.run(worker_cpt_version, on_error="return")
    for addr, v in sorted(versions.items()):
        if isinstance(v, BaseException):
            raise CptError(f"Dask worker {addr} at {where} cannot run cpt ({type(v).__name__}: {v}); "
                           f"install cpt {mine} on every worker")
        if v != mine:
            raise CptError(f"Dask worker {addr} at {where} runs cpt {v}, this client cpt {mine}: refused; "
                           "install the same cpt on every worker")


@contextmanager
def connect(scheduler: str | None, workers: int, worker_timeout: float = 60.0) -> Iterator[Cluster]:
    """A Dask client: an in-process LocalCluster of ``workers`` processes on 127.0.0.1, or ``scheduler``.

    The local cluster binds the loopback interface only (scheduler, workers, nannies and their
    HTTP endpoints on random ports): nothing is reachable from outside the host. One thread per
    worker process, as a mission holds the GIL.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise CptError(f"dask.distributed is not installed ({exc}); make setup installs it") from None
    cluster = client = None
    try:
        if scheduler is None:
            try:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address="127.0.0.1:0", worker_dashboard_address=None,
                                       silence_logs=logging.ERROR)
                client = Client(cluster)
            except Exception as exc:  # noqa: BLE001 - any start-up failure is one line for the user
                raise CptError(f"cannot start a local Dask cluster: {type(exc).__name__}: {exc}", code=1) from None
            desc = f"local Dask cluster, {workers} worker process{'es' if workers != 1 else ''} on 127.0.0.1"
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise CptError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({exc})") from None
            try:
                client.wait_for_workers(1, timeout=worker_timeout)
            except TimeoutError:
                raise CptError(f"--scheduler {scheduler}: no Dask worker joined within {worker_timeout:.0f} s; "
                               f"start some with `dask worker {scheduler} --nthreads 1`", code=1) from None
            desc = f"Dask scheduler {scheduler}"
        _check_workers(client, scheduler or "the local cluster")
        c = Cluster(client, desc, scheduler is None)
        desc += f", {c.nthreads()} threads"
        c.description = desc
        yield c
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def execute(cluster: Cluster, plan: Plan, pending: list[tuple[int, int, int]], store: Store,
            on_task: Callable[[list[dict], str], None] | None = None, batch: int | None = None) -> bool:
    """Run the pending missions as Dask tasks, appending each finished task to the store.

    Tasks are submitted a window at a time (two per worker thread) so a 10^6-mission run holds
    few futures and the batch size can shrink towards the end (``guided_batch``); a worker lost
    mid-task is the scheduler's business (it re-runs the task elsewhere). Returns True if
    interrupted by Ctrl-C: the finished tasks are stored, the rest are cancelled.
    """
    from concurrent.futures import CancelledError

    from distributed import KilledWorker, as_completed

    client, version = cluster.client, cpt_experiments.__version__
    queue = deque(pending)
    scenarios = {c.index: c.scenario for c in plan.cells}
    ac = as_completed()
    tag = uuid.uuid4().hex[:8]
    state = {"n": 0, "nthreads": cluster.nthreads(), "checked": time.monotonic()}

    def submit_more() -> None:
        if time.monotonic() - state["checked"] > 5.0:  # workers may join or leave
            state["nthreads"], state["checked"] = cluster.nthreads(), time.monotonic()
        while queue and ac.count() < 2 * state["nthreads"]:
            size = batch or guided_batch(len(queue), state["nthreads"])
            jobs = [queue.popleft() for _ in range(min(size, len(queue)))]
            cells = {c for c, _, _ in jobs}
            state["n"] += 1
            fut = client.submit(run_task, jobs, {c: scenarios[c] for c in cells}, version,
                                key=f"cpt-missions-{tag}-{state['n']}", pure=False)
            ac.add(fut)

    try:
        submit_more()
        for fut in ac:
            try:
                done = fut.result()
            except VersionMismatch as exc:
                raise CptError(f"{exc}: refused; install the same cpt on every worker") from None
            except (KilledWorker, CancelledError, OSError) as exc:
                # the cluster lost the task (its workers kept dying) or the scheduler went away
                why = (str(exc).splitlines() or [""])[0][:160]
                raise CptError(f"the Dask cluster lost a task ({type(exc).__name__}: {why}); "
                               f"the finished missions are stored: continue with --resume {store.out}", code=1) from None
            fut.release()
            store.append(done["missions"])
            if on_task:
                on_task(done["missions"], done["worker"])
            submit_more()
    except KeyboardInterrupt:
        _cancel(client, ac)
        return True
    except BaseException:
        _cancel(client, ac)
        raise
    return False


def _cancel(client: Any, ac: Any) -> None:
    try:
        pending = list(ac.futures)
        if pending:
            client.cancel(pending)
    except Exception:  # noqa: BLE001 - best effort while stopping; closing the client cancels too
        log.debug("cancel failed", exc_info=True)


# ------------------------------------------------------------------------------------- progress
class TaskProgress:
    """One bar over all missions with ETA (stderr); with ``json_lines`` a JSON line a task instead,
    with the completion of each cell the task touched, for scripts."""

    def __init__(self, plan: Plan, done: set[tuple[int, int]], json_lines: bool = False, stream=None):
        stream = sys.stderr if stream is None else stream  # the stderr of now, not of import time
        self.plan, self.json_lines, self.stream = plan, json_lines, stream
        self.total, self.start_done = plan.total, len(done)
        self.done = len(done)
        self.cell_done = [0] * len(plan.cells)
        for c, _ in done:
            self.cell_done[c] += 1
        self.t0 = time.monotonic()
        self.bar = None if json_lines else mc.Progress(self.total, stream=stream, done=self.done)

    def restart_clock(self) -> None:
        """Time from when the cluster is up: its start-up is not the missions' pace."""
        self.t0 = time.monotonic()
        if self.bar is not None:
            self.bar.t0 = self.t0

    def eta(self) -> float | None:
        new = self.done - self.start_done
        if new <= 0:
            return None
        return (time.monotonic() - self.t0) / new * (self.total - self.done)

    def update(self, results: list[dict], worker: str = "") -> None:
        self.done += len(results)
        for r in results:
            self.cell_done[r["cell"]] += 1
        if self.bar is not None:
            self.bar.update(results[-1]["outcome"] if results else "", n=len(results))
            return
        cells = sorted({r["cell"] for r in results})
        eta = self.eta()
        line = {"event": "progress", "done": self.done, "total": self.total,
                "elapsed_s": round(time.monotonic() - self.t0, 2), "eta_s": None if eta is None else round(eta, 1),
                "worker": worker,
                "cells": [{"cell": c, "params": self.plan.cells[c].params, "done": self.cell_done[c],
                           "total": self.plan.runs} for c in cells]}
        self.stream.write(json.dumps(line) + "\n")
        self.stream.flush()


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
            head = [r["cell"], *[_fmt_value(cell.params[k]) for k in keys]] if with_grid else []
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
            w.writerow([_fmt_value(c.params[k]) for k in keys] + [_csv_value(s[k]) for k in skeys])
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
        match = [a for a in axis.values if json.dumps(a) == json.dumps(v) or _fmt_value(a) == _fmt_value(v)]
        if not match:
            raise CptError(f"--at {k}={_fmt_value(v)}: not one of the grid values "
                           f"{', '.join(_fmt_value(a) for a in axis.values)}")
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
    name = "heatmap" + (f"_{x}_{y}" if heatmap else "") + "".join(f"_{k}={_fmt_value(v)}" for k, v in fixed.items()
                                                                   if at and k in at)
    path = out / f"{name}.png"
    where = ", ".join(f"{k}={_fmt_value(v)}" for k, v in fixed.items())
    title = (f"scenario {plan.base['name']}, {plan.runs} missions a cell, seed {plan.seed}"
             + (f"; {where}" if where else ""))
    plot_sweep_heatmaps(path, x, [_fmt_value(v) for v in xs], y, [_fmt_value(v) for v in ys] if y else [],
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
