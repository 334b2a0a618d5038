"""Scenarios: the built-in `paper` scenario is the schema; files and `--set` override it.

A scenario is a nested dict loaded from YAML. Every key a user may give exists in
``scenarios/paper.yaml`` (with its provenance in a comment there); a file gives any subset and
is merged over it, then each ``--set a.b=v`` overrides one key. Validation names the nearest
valid key for a typo and says what is allowed for a bad value, in one line (``ScenarioError``).
"""

from __future__ import annotations

import copy
import difflib
import math
from importlib import resources
from pathlib import Path
from typing import Any

import yaml


class ScenarioError(ValueError):
    """An invalid scenario, file or override; the message is one line meant for the user."""


# Constraints beyond "same type as in the paper scenario". Keys are dotted paths.
# (lo, hi): inclusive numeric range (None = unbounded); a tuple of strings: allowed choices.
RANGES: dict[str, tuple] = {
    "t_max": (1.0, 1e6),
    "flow.K": (0.0, 100.0),
    "flow.grid_spacing": (0.5, 50.0),
    "flow.meander": ("large", "small", "none"),
    "flow.update_period": (0.01, 1.0),
    "plume.release_rate": (0.0, 1000.0),
    "plume.sigma": (0.0, 20.0),
    "plume.r0_sq": (1e-9, 100.0),
    "plume.gamma": (0.0, 10.0),
    "plume.q": (0.0, None),
    "plume.spin_up_s": (0.0, 10000.0),
    "vehicle.speed_mode": ("ground", "water"),
    "vehicle.max_speed": (0.01, 20.0),
    "vehicle.max_turn_rate": (0.01, 100.0),
    "sensors.fluorometer.rate": (0.1, 1000.0),
    "sensors.fluorometer.noise_std": (0.0, None),
    "sensors.current.rate": (0.1, 1000.0),
    "sensors.current.noise_std": (0.0, 10.0),
    "sensors.nav.rate": (0.1, 1000.0),
    "sensors.nav.noise_std": (0.0, 10.0),
    "declare.method": ("siz_t", "joe2005", "refined"),
    "declare.eps_t": (0.01, 1000.0),
    "declare.n_dec": (1, 1000),
    "declare.refined_n_dec": (1, 1000),
    "declare.refined_max_outliers": (0, 999),
    "declare.refined_max_long_contacts": (0, 1000),
    "declare.refined_long_contact_s": (0.0, 1e6),
    "declare.refined_max_span_s": (0.0, 1e6),
    "declare.refined_fallback_after_s": (0.0, 1e6),
    "declare.refined_fallback_min_lcdps": (1, 1000),
    "declare.refined_fallback_radius": (0.0, 1000.0),
    "mission.control_period": (0.01, 10.0),
    "mission.success_radius": (0.0, 1000.0),
    "mission.home_radius": (0.01, 100.0),
}


def builtin_names() -> list[str]:
    root = resources.files("cpt_bringup") / "scenarios"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def _read_yaml(text: str, origin: str) -> dict:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ScenarioError(f"{origin}:{where} is not valid YAML ({getattr(exc, 'problem', exc)})") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ScenarioError(f"{origin}: a scenario is a mapping of keys, got {type(data).__name__}")
    return data


def _builtin(name: str) -> dict:
    path = resources.files("cpt_bringup") / "scenarios" / f"{name}.yaml"
    return _read_yaml(path.read_text(), f"scenario {name!r}")


def _paths(d: dict, prefix: str = "") -> list[str]:
    out = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        out.append(key)
        if isinstance(v, dict):
            out.extend(_paths(v, key + "."))
    return out


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "true/false"
    if isinstance(v, int | float):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return f"a list of {len(v)} numbers" if v and all(isinstance(x, int | float) for x in v) else "a list"
    if v is None:
        return "null"
    return type(v).__name__


# Keys whose value may be null or a free-form list (their default says nothing of their type).
FREE_FORM = {"obstacles"}


def _check_value(path: str, value: Any, default: Any) -> Any:
    """Coerce/validate one value against the paper default's type and RANGES; return the value."""
    if path.split(".")[0] in FREE_FORM:
        return value
    if default is None:
        # optional numbers: null (= derive it) or a finite number
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise ScenarioError(f"{path}: expected null or a finite number, got {value!r}")
        return float(value)
    if isinstance(default, dict):
        if not isinstance(value, dict):
            raise ScenarioError(f"{path}: expected a mapping with keys {sorted(default)}, got {value!r}")
        return value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ScenarioError(f"{path}: expected true/false, got {value!r}")
    elif isinstance(default, int | float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(f"{path}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ScenarioError(f"{path}: expected a finite number, got {value!r}")
        if isinstance(default, int) and not isinstance(value, int):
            if float(value).is_integer():
                value = int(value)
            else:
                raise ScenarioError(f"{path}: expected an integer, got {value!r}")
        elif isinstance(default, float):
            value = float(value)
    elif isinstance(default, str):
        if not isinstance(value, str):
            raise ScenarioError(f"{path}: expected a string, got {value!r}")
    elif isinstance(default, list):
        numeric = all(isinstance(x, int | float) and not isinstance(x, bool) for x in default)
        if not isinstance(value, list) or (numeric and len(value) != len(default)):
            raise ScenarioError(f"{path}: expected {_type_name(default)}, got {value!r}")
        if numeric:
            for x in value:
                if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                    raise ScenarioError(f"{path}: expected {_type_name(default)} (finite), got {value!r}")
            value = [float(x) for x in value]
    rule = RANGES.get(path)
    if rule and isinstance(rule[0], str):
        if value not in rule:
            raise ScenarioError(f"{path}: {value!r} is not one of {', '.join(rule)}")
    elif rule:
        lo, hi = rule
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise ScenarioError(
                f"{path}: {value!r} is out of range; allowed {lo if lo is not None else '-inf'}"
                f" .. {hi if hi is not None else 'inf'}"
            )
    return value


def _merge(base: dict, over: dict, schema: dict, prefix: str, valid: list[str]) -> None:
    for k, v in over.items():
        path = f"{prefix}{k}"
        if not isinstance(k, str) or k not in schema:
            near = difflib.get_close_matches(path, valid, n=1, cutoff=0.5)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise ScenarioError(f"unknown scenario key {path!r}{hint}")
        default = schema[k]
        if isinstance(default, dict) and k not in FREE_FORM:
            _check_value(path, v, default)
            _merge(base[k], v, default, path + ".", valid)
        else:
            base[k] = _check_value(path, v, default)


def parse_set(item: str) -> tuple[str, Any]:
    """Parse one ``a.b=value`` override; the value is YAML (numbers, true/false, [x, y], strings)."""
    if "=" not in item:
        raise ScenarioError(f"--set {item!r}: expected key=value, e.g. declare.eps_t=4")
    key, _, text = item.partition("=")
    key = key.strip()
    if not key:
        raise ScenarioError(f"--set {item!r}: empty key")
    try:
        value = yaml.safe_load(text) if text.strip() else ""
    except yaml.YAMLError:
        value = text
    if isinstance(value, str):
        # YAML 1.1 reads "1e6" as a string; users mean the number
        try:
            value = float(value)
        except ValueError:
            pass
    return key, value


def _nest(key: str, value: Any) -> dict:
    out: dict = {}
    cur = out
    parts = key.split(".")
    for p in parts[:-1]:
        cur = cur.setdefault(p, {})
    cur[parts[-1]] = value
    return out


def load_scenario(name_or_file: str | None = None, sets: list[str] | None = None) -> dict:
    """Return the validated scenario dict: `paper` ⊕ built-in NAME or FILE ⊕ each ``--set``.

    ``name`` is the built-in scenario's name (``scenario["name"]``); built-ins other than
    `paper` are themselves overlays on `paper`.
    """
    schema = _builtin("paper")
    valid = _paths(schema)
    scenario = copy.deepcopy(schema)
    name = "paper"
    if name_or_file and name_or_file != "paper":
        if name_or_file in builtin_names():
            overlay, name = _builtin(name_or_file), name_or_file
        else:
            path = Path(name_or_file)
            if not path.exists():
                raise ScenarioError(
                    f"scenario {name_or_file!r} is neither a built-in ({', '.join(builtin_names())}) nor a file"
                )
            try:
                text = path.read_text()
            except (OSError, UnicodeDecodeError) as exc:
                raise ScenarioError(f"cannot read scenario file {path}: {exc}") from None
            overlay, name = _read_yaml(text, str(path)), path.stem
        overlay.pop("name", None)
        _merge(scenario, overlay, schema, "", valid)
    for item in sets or []:
        key, value = parse_set(item)
        _merge(scenario, _nest(key, value), schema, "", valid)
    scenario["name"] = name
    _check_consistency(scenario)
    return scenario


def _inside(area: dict, p: list[float]) -> bool:
    return area["x"][0] <= p[0] <= area["x"][1] and area["y"][0] <= p[1] <= area["y"][1]


def _check_consistency(s: dict) -> None:
    area = s["area"]
    for axis in ("x", "y"):
        lo, hi = area[axis]
        if not lo < hi:
            raise ScenarioError(f"area.{axis}: expected [min, max] with min < max, got {area[axis]}")
    if not isinstance(s["obstacles"], list):
        raise ScenarioError(f"obstacles: expected a list (see the obstacles scenario), got {s['obstacles']!r}")
    try:
        from cpt_sim.core.obstacles import parse_obstacles

        parse_obstacles(s["obstacles"])
    except ValueError as exc:
        raise ScenarioError(str(exc).splitlines()[0]) from None
    for key in ("source", "home"):
        if not _inside(area, s[key]):
            raise ScenarioError(f"{key}: {s[key]} lies outside the area x={area['x']}, y={area['y']}")


def get(scenario: dict, path: str) -> Any:
    cur: Any = scenario
    for p in path.split("."):
        cur = cur[p]
    return cur
