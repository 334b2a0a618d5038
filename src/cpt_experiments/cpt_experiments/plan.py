"""A sweep's plan and its store: the grid of scenario keys, the cells, the paired mission seeds, and
``DIR/store/missions.csv`` appended as missions finish (what ``--resume`` reads back).

What a plan is and how a run uses it: ``sweep.py``.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import io
import itertools
import json
import os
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
        return ", ".join(f"{k}={fmt_value(v)}" for k, v in self.params.items()) or "(no grid)"


def fmt_value(v: Any) -> str:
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
                raise CptError(f"--grid {a.key}={fmt_value(v)}: {exc}") from None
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
                label = ", ".join(f"{k}={fmt_value(v)}" for k, v in params.items())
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
            return " × ".join(f"{a['key']}={','.join(fmt_value(v) for v in a['values'])}" for a in g) or "no grid"

        raise CptError(f"{where}: that folder holds a sweep of {show(old.get('grid', []))}, not {show(new['grid'])}")
    for k in ("runs", "seed"):
        if old.get(k) != new[k]:
            raise CptError(f"{where}: that folder holds --{k} {old.get(k)}, not --{k} {new[k]}")
    if [c["scenario_sha256"] for c in old.get("cells", [])] != [c["scenario_sha256"] for c in new["cells"]]:
        a, b = _flat(old.get("base_scenario", {})), _flat(new["base_scenario"])
        diff = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
        what = f" (first difference: {diff[0]} = {fmt_value(a.get(diff[0]))} there, {fmt_value(b.get(diff[0]))} now)" \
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
