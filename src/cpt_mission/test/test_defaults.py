"""One source of defaults: every dataclass default equals the paper scenario's value.

A node started by hand (no params file) and a core built without arguments then behave as the
`paper` scenario does; a default that drifts from paper.yaml fails here naming the scenario key.
"""

import dataclasses

import pytest

from cpt_mission import layers as L
from cpt_mission import params as P
from cpt_mission.scenario import _paths, get, load_scenario
from cpt_ros.fields import field_spec


def _leaf_keys(s: dict) -> list[str]:
    return [k for k in _paths(s) if not isinstance(get(s, k), dict) and k.split(".")[0] not in ("name", "obstacles")]


def _instances(obj, out: dict | None = None) -> dict:
    """Every params dataclass instance reachable from ``obj`` (dicts, dataclasses), keyed by class."""
    out = {} if out is None else out
    if isinstance(obj, dict):
        for v in obj.values():
            _instances(v, out)
    elif dataclasses.is_dataclass(obj):
        out.setdefault(type(obj), []).append(obj)
        for f in dataclasses.fields(obj):
            _instances(getattr(obj, f.name), out)
    return out


PAPER = load_scenario("paper")
KEYS = _leaf_keys(PAPER)


def test_every_paper_key_lands_in_a_checked_field():
    for key in KEYS:
        targets = P.targets(key)
        assert targets or key in P.BARE, f"{key}: no dataclass field takes it (cpt_mission.params)"
        for cls, name in targets:
            assert field_spec(cls, name) is not None, f"{key}: {cls.__name__}.{name} has no bounds (spec)"


@pytest.mark.parametrize("builder", sorted(L.build_all(PAPER)))
def test_dataclass_defaults_equal_the_paper_scenario(builder):
    """Each core's params built from paper.yaml == the default-constructed dataclass, field by field
    (derived fields too: the area bounds of Find-Plume and the map, home, T_hard, the avoid layer's
    turn rate)."""
    built = L.build_all(PAPER)[builder]
    wrong = []
    for cls, objs in _instances(built).items():
        default = cls()
        for obj in objs:
            for f in dataclasses.fields(obj):
                v, d = getattr(obj, f.name), getattr(default, f.name)
                if dataclasses.is_dataclass(v):
                    continue
                if v != d:
                    key = P.scenario_key(cls, f.name, KEYS) or "(no scenario key)"
                    wrong.append(f"{key}: paper.yaml {v!r} != {cls.__name__}.{f.name} default {d!r}")
    assert not wrong, "; ".join(wrong)


def test_paper_values_are_the_first_target_defaults():
    """The same comparison from the scenario side: every key's YAML value is its field's default."""
    for key in KEYS:
        if key in P.BARE:
            continue
        cls, name = P.targets(key)[0]
        value = get(PAPER, key)
        default = getattr(cls(), name)
        if isinstance(default, tuple):
            value = tuple(value)
        assert value == default, f"{key}: paper.yaml {value!r} != {cls.__name__}.{name} default {default!r}"


def test_the_bare_keys_default_as_the_paper():
    assert PAPER["behaviors"]["plume_map"]["enabled"] is False  # the paper evaluates without the map
