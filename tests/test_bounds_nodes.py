"""The same bad value is refused alike by `cpt mission`, `cpt launch` and a node started by hand with -p.

Rows: ``BAD_VALUES`` of ``src/cpt_bringup/test/test_bounds.py``. A node is started in this process
(its console script's ``main`` with ``--ros-args -p name:=value``), so the whole table runs in
seconds; it must exit 2 with one line and no traceback, and for a single-value fault the body after
the parameter name is the scenario's body word for word.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
from pathlib import Path

import pytest
import yaml

from cpt_bringup.cli.main import main as cpt_main
from cpt_mission import layers as L
from cpt_mission import params as P
from cpt_mission.scenario import ScenarioError, load_scenario
from cpt_ros.types import IoParams

_spec = importlib.util.spec_from_file_location(
    "bad_values", Path(__file__).resolve().parents[1] / "src" / "cpt_bringup" / "test" / "test_bounds.py")
_mod = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_mod)
BAD_VALUES = _mod.BAD_VALUES

SIM_SECTIONS = {"area", "source", "home", "t_max", "flow", "plume", "vehicle", "sensors", "camera"}


def node_main(key: str):
    """The ``main`` of the node that takes the scenario key as a parameter."""
    section, _, rest = key.partition(".")
    targets = P.targets(key)
    if targets and targets[0][0] is IoParams:  # how the layer nodes read a vehicle's sensors
        layer = L.by_name("find_plume")
    elif section in SIM_SECTIONS or key in ("mission.success_radius", "mission.control_period"):
        return importlib.import_module("cpt_sim.nodes.sim_node").main
    elif section == "declare" or key in ("mission.home_radius", "mission.visit_declared"):
        layer = L.by_name("declare_source")
    elif key in ("behaviors.threshold", "behaviors.lambda_s"):
        layer = L.by_name("maintain_plume")
    else:
        layer = L.by_name(rest.split(".")[0])
    scripts = {}
    for pkg in ("cpt_behaviors", "cpt_declare"):
        text = (Path(__file__).resolve().parents[1] / "src" / pkg / "setup.py").read_text()
        for line in text.splitlines():
            if " = " in line and "_node:main" in line:
                name, _, target = line.strip(" ',").partition(" = ")
                scripts[name] = target
    module, _, func = scripts[layer.executable].partition(":")
    return getattr(importlib.import_module(module), func)


def ros_text(text: str) -> str:
    """The value as a -p override: rcl types an array by its elements, so a list's numbers are written
    as floats ([0, 0] -> [0.0, 0.0]); scalars as typed."""
    value = yaml.safe_load(text)
    if isinstance(value, list) and value and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        return "[" + ", ".join(".inf" if v == math.inf else "-.inf" if v == -math.inf else ".nan" if v != v
                               else repr(float(v)) for v in value) + "]"
    return text


def _scenario_message(key: str, text: str) -> str:
    with pytest.raises(ScenarioError) as e:
        load_scenario("paper", [f"{key}={text}"])
    return str(e.value)


@pytest.mark.parametrize("key, text, ros_name", BAD_VALUES)
def test_cpt_launch_refuses_it_with_the_mission_line_before_starting_a_node(key, text, ros_name, capsys, tmp_path):
    msg = _scenario_message(key, text)
    assert cpt_main(["launch", "--set", f"{key}={text}", "--run-dir", str(tmp_path / "run")]) == 2
    _, err = capsys.readouterr()
    assert err == f"cpt launch: error: {msg}\n"
    assert not (tmp_path / "run").exists(), "no graph may start for a bad scenario"


@pytest.mark.parametrize("key, text, ros_name", [row for row in BAD_VALUES if row[2] is not None])
def test_a_node_started_with_p_refuses_it_in_one_line_with_the_same_body(key, text, ros_name, ros_domain, capsys):
    msg = _scenario_message(key, text)
    code = node_main(key)(["node", "--ros-args", "-p", f"{ros_name}:={ros_text(text)}"])
    _, err = capsys.readouterr()
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    body = msg[len(key) + 2:]
    cross_field = any(w in body for w in ("is not below", "is not above", "empty area", "lies outside"))
    if not cross_field:
        assert lines[0].endswith(f"{ros_name}: {body}"), (lines[0], body)
