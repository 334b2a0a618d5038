"""Scenarios: the built-in `paper` scenario is the schema; files and `--set` override it.

A scenario is a nested dict loaded from YAML. Every key a user may give exists in
``scenarios/paper.yaml`` (with its provenance in a comment there) or, for an installed layer
plugin, in its params dataclass (``schema``); a file gives any subset and
is merged over it, then each ``--set a.b=v`` overrides one key. Validation names the nearest
valid key for a typo and says what is allowed for a bad value, in one line (``ScenarioError``).

The checks are not kept here: a value is checked against the core dataclass field it lands in
(``cpt_mission.params.targets``; bounds, units and choices are that field's metadata,
``cpt_ros.fields``), then the merged scenario builds every core's params, so cross-field checks
(min < max, p_false < p_detect, ...) run too. The message is ``"{scenario key}: {body}"`` with the
body a node started with ``-p`` shows for the same value under its parameter name.

Hostile input costs one line too: a scenario file must be a regular file of at most
``MAX_YAML_BYTES``, its YAML is read by ``cpt_ros.yamltext`` (nesting and size, aliases expanded,
limited while it is composed: a "billion laughs" file is refused before it is built; the nodes'
YAML parameters are read the same way), and every message is cut to ``MAX_MESSAGE`` characters.
"""

from __future__ import annotations

import copy
import difflib
import functools
import re
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from cpt_mission import layers as L
from cpt_mission import params as P
from cpt_mission import plugins
from cpt_mission.files import NotAFile, open_regular
from cpt_ros.fields import FieldError, validate_value
from cpt_ros.yamltext import TooLarge, load

#: limits of a scenario document (file, ``--set`` value or a bag's ``cpt_scenario`` metadata)
MAX_YAML_BYTES = 1 << 20
MAX_MESSAGE = 300
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}")


def _one_line(msg: str, limit: int = MAX_MESSAGE) -> str:
    """The first line, at most ``limit`` characters (its start and its end, where the reason is)."""
    text = " ".join(str(msg).split())
    if len(text) <= limit:
        return text
    return f"{text[:limit - 80]} ... {text[-75:]}"


def brief(value: Any, limit: int = 60) -> str:
    """A value as a message shows it, never longer than ``limit`` characters."""
    text = repr(value)  # bounded: a document has at most MAX_NODES values
    return text if len(text) <= limit else text[:limit - 5] + " ..."


class ScenarioError(ValueError):
    """An invalid scenario, file or override; the message is one line meant for the user."""

    def __init__(self, message: str):
        super().__init__(_one_line(message))


def builtin_names() -> list[str]:
    root = resources.files("cpt_mission") / "scenarios"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def _read_yaml(text: str, origin: str) -> dict:
    if len(text) > MAX_YAML_BYTES:
        raise ScenarioError(f"{origin}: {len(text)} characters; a scenario has at most {MAX_YAML_BYTES}")
    try:
        data = load(text)
    except TooLarge as exc:
        raise ScenarioError(f"{origin}: refused, {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ScenarioError(f"{origin}:{where} is not valid YAML ({getattr(exc, 'problem', exc)})") from None
    except RecursionError:
        raise ScenarioError(f"{origin}: refused, nested too deeply") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ScenarioError(f"{origin}: a scenario is a mapping of keys, got {type(data).__name__}")
    return data


def _read_file(path: Path) -> str:
    """A scenario file's text: a regular file (a FIFO or a device is refused without blocking on
    it) of at most MAX_YAML_BYTES."""
    try:
        with open_regular(path) as f:
            data = f.read(MAX_YAML_BYTES + 1)
    except NotAFile as exc:
        raise ScenarioError(f"scenario {path} is {exc.kind}, not a regular file") from None
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario file {path}: {exc.strerror or exc}") from None
    if len(data) > MAX_YAML_BYTES:
        raise ScenarioError(f"scenario file {path} is larger than {MAX_YAML_BYTES} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"cannot read scenario file {path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None


@functools.lru_cache(maxsize=32)
def _builtin_parsed(name: str) -> dict:
    path = resources.files("cpt_mission") / "scenarios" / f"{name}.yaml"
    return _read_yaml(path.read_text(), f"scenario {name!r}")


def _builtin(name: str) -> dict:
    """A built-in scenario's dict (a fresh copy: callers change it); parsed once per process."""
    return copy.deepcopy(_builtin_parsed(name))


@functools.lru_cache(maxsize=1)
def _schema_parsed() -> dict:
    """`paper` with every layer plugin's block (``behaviors.<name>``, its params' defaults): the schema."""
    out = copy.deepcopy(_builtin_parsed("paper"))
    for lp in plugins.layer_plugins():
        out["behaviors"][lp.name] = P.plugin_block(lp.params, lp.name, lp.declare)
    return out


def schema() -> dict:
    """Every key a scenario may give, with its default (a fresh copy: callers change it)."""
    return copy.deepcopy(_schema_parsed())


def _paths(d: dict, prefix: str = "") -> list[str]:
    out = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        out.append(key)
        if isinstance(v, dict):
            out.extend(_paths(v, key + "."))
    return out


def _check_value(path: str, value: Any, default: Any) -> Any:
    """Check one value against the field it lands in (P.spec_of); return it coerced.

    Sequences stay lists in the scenario dict (as YAML gives them); numbers become the field's
    int or float.
    """
    if path.split(".")[0] in P.FREE_FORM:
        return value
    if isinstance(default, dict):
        if not isinstance(value, dict):
            raise ScenarioError(f"{path}: expected a mapping with keys {sorted(default)}, got {brief(value)}")
        return value
    fs = P.spec_of(path)
    if fs is None:  # a schema key no field takes: a bug in the mapping (a test covers every key)
        raise ScenarioError(f"{path}: no parameter takes this key (cpt_mission.params.targets)")
    try:
        v = validate_value(path, value, fs)
    except FieldError as exc:
        raise ScenarioError(str(exc)) from None
    return list(v) if isinstance(v, tuple) else v


def _merge(base: dict, over: dict, schema: dict, prefix: str, valid: list[str],
           unknown: list[str] | None = None) -> None:
    """Merge ``over`` into ``base``; an unknown key raises, or is skipped and named in ``unknown``."""
    for k, v in over.items():
        path = f"{prefix}{k}"
        if isinstance(k, str) and k not in schema and unknown is not None:
            unknown.append(brief(path, 80))
            continue
        if not isinstance(k, str) or k not in schema:
            near = difflib.get_close_matches(path, valid, n=1, cutoff=0.5) if len(path) < 200 else []
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise ScenarioError(f"unknown scenario key {brief(path, 80)}{hint}")
        default = schema[k]
        if isinstance(default, dict) and k not in P.FREE_FORM:
            _check_value(path, v, default)
            _merge(base[k], v, default, path + ".", valid, unknown)
        else:
            base[k] = _check_value(path, v, default)


def parse_set(item: str) -> tuple[str, Any]:
    """Parse one ``a.b=value`` override; the value is YAML (numbers, true/false, [x, y], strings)."""
    if "=" not in item:
        raise ScenarioError(f"--set {brief(item)}: expected key=value, e.g. declare.eps_t=4")
    key, _, text = item.partition("=")
    key = key.strip()
    if not key:
        raise ScenarioError(f"--set {brief(item)}: empty key")
    if len(item) > MAX_YAML_BYTES:
        raise ScenarioError(f"--set {brief(key)}: the value has {len(text)} characters; at most {MAX_YAML_BYTES}")
    try:
        value = load(text) if text.strip() else ""
    except TooLarge as exc:
        raise ScenarioError(f"--set {brief(key)}: refused, {exc}") from None
    except (yaml.YAMLError, RecursionError):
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


def _overlay(name_or_file: str | None) -> tuple[dict | None, str]:
    """The built-in NAME's or FILE's overlay on `paper` (None for `paper` itself) and the scenario's name."""
    if not name_or_file or name_or_file == "paper":
        return None, "paper"
    if name_or_file in builtin_names():
        return _builtin(name_or_file), name_or_file
    path = Path(name_or_file)
    if not path.exists():
        raise ScenarioError(
            f"scenario {brief(name_or_file, 120)} is neither a built-in ({', '.join(builtin_names())}) nor a file"
        )
    return _read_yaml(_read_file(path), str(path)), path.stem


def load_scenario(name_or_file: str | None = None, sets: list[str] | None = None) -> dict:
    """Return the validated scenario dict: `paper` ⊕ built-in NAME or FILE ⊕ each ``--set``.

    ``name`` is the built-in scenario's name (``scenario["name"]``); built-ins other than
    `paper` are themselves overlays on `paper`. ``declare`` is the declarator the mission uses
    (``resolve_declare``: the strategy's own rule unless ``declare.*`` is given).
    """
    overlay, name = _overlay(name_or_file)
    return _compose(overlay, name, sets)


def _declare_keys(overlay: dict | None, sets: list[str] | None) -> frozenset[str]:
    """The ``declare.*`` keys an overlay (a scenario file, a built-in, a bag's metadata) or a ``--set`` gives."""
    keys: set[str] = set()
    if overlay is not None and isinstance(overlay.get("declare"), dict):
        keys |= {k for k in overlay["declare"] if isinstance(k, str)}
    for item in sets or []:
        key, value = parse_set(item)
        if key == "declare" and isinstance(value, dict):
            keys |= {k for k in value if isinstance(k, str)}
        elif key.startswith("declare."):
            keys.add(key.split(".", 1)[1])
    return frozenset(keys)


def declare_given(name_or_file: str | None, sets: list[str] | None) -> frozenset[str]:
    """The ``declare.*`` keys the scenario NAME or FILE and the ``--set``s give (``resolve_declare``)."""
    return _declare_keys(_overlay(name_or_file)[0], sets)


def resolve_declare(scenario: dict, given: frozenset[str] | set[str]) -> dict:
    """Put the declarator the mission uses into ``scenario["declare"]`` (in place; returns it).

    Precedence, the one rule for ``cpt mission``, ``montecarlo``, ``sweep``, ``benchmark`` and
    ``launch`` (they all load scenarios here): if the scenario file or a ``--set`` gives any
    ``declare.*`` key (``given``), ``declare`` is paper.yaml's with those keys — exactly what they
    say, whatever the strategy; otherwise a strategy with its own rule
    (``behaviors.<strategy>.declare``: the surge peers) declares with it (method, eps_t, n_dec),
    and every other ``declare.*`` key keeps paper.yaml's value.
    """
    paper = _builtin_parsed("paper")["declare"]
    out = {k: (scenario["declare"][k] if k in given else copy.deepcopy(v)) for k, v in paper.items()}
    block = scenario["behaviors"].get(scenario.get("strategy", "paper"))
    own = block.get("declare") if isinstance(block, dict) else None
    if not given and isinstance(own, dict):
        out.update(copy.deepcopy(own))
    scenario["declare"] = out
    return scenario


def load_scenario_text(text: str, origin: str, sets: list[str] | None = None, default_name: str = "scenario",
                       unknown: list[str] | None = None) -> dict:
    """A scenario given as YAML text (a bag's ``cpt_scenario`` metadata), validated as a file is.

    Its ``name`` is kept when it is a short plain name (letters, digits, ``_.-``), else ``default_name``.
    With ``unknown`` (a list), keys this version does not have are skipped and named there instead
    of refused: a bag recorded by an older cpt stores every key of its day, and a renamed
    parameter must not make the recording unreadable. Every other check still holds.
    """
    overlay = _read_yaml(text, origin)
    name = overlay.get("name")
    return _compose(overlay, name if isinstance(name, str) and _NAME.fullmatch(name) else default_name, sets,
                    unknown)


def _compose(overlay: dict | None, name: str, sets: list[str] | None, unknown: list[str] | None = None) -> dict:
    schema_ = schema()
    valid = _paths(schema_)
    scenario = copy.deepcopy(schema_)
    if overlay is not None:
        overlay.pop("name", None)
        _merge(scenario, overlay, schema_, "", valid, unknown)
    for item in sets or []:
        key, value = parse_set(item)
        _merge(scenario, _nest(key, value), schema_, "", valid)
    scenario["name"] = name
    resolve_declare(scenario, _declare_keys(overlay, sets))
    _check_consistency(scenario)
    return scenario


def _inside(area: dict, p: list[float]) -> bool:
    return area["x"][0] <= p[0] <= area["x"][1] and area["y"][0] <= p[1] <= area["y"][1]


def _check_consistency(s: dict) -> None:
    """Cross-key checks: every core's params build from the scenario; home inside the area; obstacles."""
    try:
        L.build_all(s)
    except FieldError as exc:
        key = P.scenario_key(exc.owner, exc.name, _paths(s))
        raise ScenarioError(f"{key}: {exc.body}" if key else str(exc).splitlines()[0]) from None
    except ValueError as exc:
        raise ScenarioError(str(exc).splitlines()[0]) from None
    area = s["area"]
    if not _inside(area, s["home"]):
        raise ScenarioError(f"home: {s['home']} lies outside the area x={area['x']}, y={area['y']}")
    if not isinstance(s["obstacles"], list):
        raise ScenarioError(f"obstacles: expected a list (see the obstacles scenario), got {s['obstacles']!r}")
    try:
        obs = P.obstacles(s)
    except ValueError as exc:
        raise ScenarioError(str(exc).splitlines()[0]) from None
    except TypeError as exc:  # keys of mixed types in an item, and the like
        raise ScenarioError(f"obstacles: not a list of obstacle mappings ({exc})") from None
    from cpt_sim.core.obstacles import contains

    for rock in obs.rocks:
        if bool(contains(rock.shape, s["home"][0], s["home"][1])):
            raise ScenarioError(f"obstacles: a rock covers home {s['home']}; the vehicle would start inside it")


def get(scenario: dict, path: str) -> Any:
    cur: Any = scenario
    for p in path.split("."):
        cur = cur[p]
    return cur
