"""Layer plugins end to end: the example plugin examples/cpt_zigzag, installed, runs in every command
with no edit to cpt, and a plugin cpt cannot use is one line naming its distribution.

The example is installed into a folder of this test's own (``pip install --target``, from a copy of
its sources) that only the ``cpt`` processes started here see (``PYTHONPATH``): the project's venv,
and the other tests running beside these, keep cpt's own registry. Missions are short
(``t_max=150``) but for the graph case, which needs the declaration and the way home on the wire.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "cpt_zigzag"
CPT = [sys.executable, "-m", "cpt_bringup.cli.main"]
#: a seed on which the zig-zag's in-process mission declares and is home by 270 s (8 of seeds 1-8
#: declare 4), so the graph case carries every kind of message
GRAPH_SEED = 8
SHORT = ["--set", "t_max=150"]


def _with_path(env: dict, folder: Path) -> dict:
    return {**env, "PYTHONPATH": os.pathsep.join(p for p in (str(folder), env.get("PYTHONPATH")) if p)}


@pytest.fixture(scope="module")
def site(install_example) -> Path:
    """A folder holding the installed example (its package and its dist-info with the entry points)."""
    target = install_example(EXAMPLE)
    assert list(target.glob("cpt_zigzag-*.dist-info/entry_points.txt"))
    return target


def _cpt(args: list[str], env: dict, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(CPT + args, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)


def _json(done: subprocess.CompletedProcess) -> dict:
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout)


def test_the_examples_own_tests_pass_installed(site):
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           str(EXAMPLE / "tests")], capture_output=True, text=True, timeout=300,
                          env=_with_path(os.environ, site), cwd=ROOT)
    assert done.returncode == 0, done.stdout[-3000:]
    assert " passed" in done.stdout


def test_cpt_mission_runs_the_plugin_strategy_with_its_block_and_rule(site):
    env = _with_path(os.environ, site)
    r = _json(_cpt(["mission", "--seed", str(GRAPH_SEED), "--set", "strategy=zigzag", "--json"], env))
    assert r["strategy"] == "zigzag" and r["outcome"] == "success", r
    assert r["method"] == "siz_t" and r["lcdp_count"] > 0
    # its block is a scenario section like a built-in's: a --set reaches its core ...
    wide = _json(_cpt(["mission", "--seed", str(GRAPH_SEED), "--set", "strategy=zigzag", "--set",
                       "behaviors.zigzag.zig_angle=1.2", *SHORT, "--json"], env))
    narrow = _json(_cpt(["mission", "--seed", str(GRAPH_SEED), "--set", "strategy=zigzag", *SHORT, "--json"], env))
    assert wide["path_m"] != narrow["path_m"]
    # ... and is checked against its params' spec, in one line
    bad = _cpt(["mission", "--set", "strategy=zigzag", "--set", "behaviors.zigzag.zig_angle=3"], env)
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
        "cpt mission: error: behaviors.zigzag.zig_angle: 3.0 is out of range; allowed 0 .. 1.5708 rad"]


def test_cpt_montecarlo_and_benchmark_run_the_plugin_strategy(site, tmp_path):
    env = _with_path(os.environ, site)
    mc = _json(_cpt(["montecarlo", "--runs", "2", "--workers", "1", "--seed", "3", "--set", "strategy=zigzag",
                     *SHORT, "--out", str(tmp_path / "mc"), "--json"], env))
    assert mc["runs"] == 2 and mc["active_share"].get("zigzag", 0.0) > 0.0, mc
    bm = _json(_cpt(["benchmark", "--strategies", "paper,zigzag", "--runs", "1", "--workers", "1", "--seed", "3",
                     *SHORT, "--out", str(tmp_path / "bm"), "--json"], env))
    assert [c["strategy"] for c in bm["cells"]] == ["paper", "zigzag"]
    # cpt benchmark's default is still cpt's own strategies: a recorded command means what it meant
    from cpt_bringup.cli.benchmark import _strategies

    assert "zigzag" not in _strategies(None)


def test_cpt_sweep_runs_over_the_plugins_parameters(site, tmp_path):
    env = _with_path(os.environ, site)
    done = _cpt(["sweep", "--grid", "behaviors.zigzag.zig_angle=0.3,0.5", "--runs", "1", "--workers", "1",
                 "--seed", "3", "--set", "strategy=zigzag", *SHORT, "--out", str(tmp_path / "sw")], env)
    assert done.returncode == 0, done.stderr[-2000:]
    cells = json.loads((tmp_path / "sw" / "sweep.json").read_text())["cells"]
    assert [c["params"] for c in cells] == [{"behaviors.zigzag.zig_angle": 0.3}, {"behaviors.zigzag.zig_angle": 0.5}]
    assert all(c["summary"]["active_share"].get("zigzag", 0.0) > 0.0 for c in cells)


def test_the_plugin_strategy_through_the_graph_equals_the_runner(site, ros_domain, tmp_path):
    from cpt_bringup import procs

    sys.path.insert(0, str(Path(__file__).parent))
    from test_graph_peers import assert_same_mission

    env = _with_path(procs.ros_env(), site)
    args = ["--seed", str(GRAPH_SEED), "--set", "strategy=zigzag", "--json"]
    mission = _json(_cpt(["mission", *args], env))
    run = tmp_path / "run"
    launched = _cpt(["launch", *args, "--domain", str(ros_domain), "--run-dir", str(run), "--timeout", "250"], env)
    assert "Traceback" not in launched.stderr
    assert_same_mission(mission, _json(launched), "zigzag")
    from cpt_bringup.graph import run_logs

    logs = run_logs(run)
    assert "[cpt_zigzag]: zigzag ready (lockstep mode; inputs sensing)" in logs  # the generic node, composed
    assert any("[cpt_declare_source]" in ln and "source declared at" in ln for ln in logs.splitlines())


# -- plugins cpt cannot use: one line each, naming the distribution ------------------------------------

_DIST = "cpt_broken_plugin-0.1.dist-info"
_OK_PARAMS = """
from dataclasses import dataclass
from cpt_ros.fields import spec
from cpt_behaviors.core.types import Command

@dataclass(frozen=True)
class P:
    speed: float = spec(1.0, lo=0.0, hi=5.0, unit="m/s")
"""
#: case -> (entry_points.txt, the module brokenplug.py, what the one line says)
BROKEN = {
    "clash": ("[cpt.layers]\nfind_plume = brokenplug:Core", _OK_PARAMS + """
class Core:
    PARAMS = P
    def __init__(self, params): pass
    def step(self, s): return Command("find_plume", False)
""", "plugin layer 'find_plume' (cpt.layers, distribution cpt-broken-plugin) clashes with cpt's built-in layer"),
    "no_step": ("[cpt.layers]\nwander = brokenplug:Core", _OK_PARAMS + """
class Core:
    PARAMS = P
""", "(cpt.layers = brokenplug:Core, distribution cpt-broken-plugin): core Core has no step(sensing, **inputs)"),
    "no_defaults": ("[cpt.layers]\nwander = brokenplug:Core", _OK_PARAMS + """
@dataclass(frozen=True)
class Q:
    speed: float
    gain: float = spec(1.0, lo=0.0, hi=5.0)

class Core:
    PARAMS = Q
    def step(self, s): return Command("wander", False)
""", "distribution cpt-broken-plugin): params class Q has no default for speed"),
    "no_import": ("[cpt.layers]\nwander = brokenplug:Core", "import numpy_which_is_not_there\n",
                  "plugin 'wander' (cpt.layers = brokenplug:Core, distribution cpt-broken-plugin) does not import: "
                  "ModuleNotFoundError"),
    "no_spec": ("[cpt.layers]\nwander = brokenplug:Core", _OK_PARAMS + """
@dataclass(frozen=True)
class Q:
    gain: float = 1.0

class Core:
    PARAMS = Q
    def step(self, s): return Command("wander", False)
""", "layer plugin 'wander': field Q.gain has no cpt_ros.fields.spec(default, lo=..., hi=..., unit=...)"),
    "no_pop": ("[cpt.layers]\nwander = brokenplug:Core", _OK_PARAMS + """
class Core:
    PARAMS = P
    OUTPUTS = ("lcdp",)
    def step(self, s): return Command("wander", False)
""", "distribution cpt-broken-plugin): core Core reports 'lcdp' but has no pop_lcdp"),
    "declarator_clash": ("[cpt.declarators]\nsiz_t = brokenplug:Core", "Core = object\n",
                         "plugin declarator 'siz_t' (cpt.declarators, distribution cpt-broken-plugin) clashes with "
                         "cpt's built-in declarator"),
    "strategy_of_no_layer": ("[cpt.strategies]\nwander = brokenplug:LAYERS", "LAYERS = ('find_plume', 'wandr')\n",
                             "strategy 'wander' runs 'wandr', which no installed layer is"),
}


def _distribution(folder: Path, entry_points: str, module: str) -> None:
    """An installed distribution cpt-broken-plugin in ``folder``: its module and its entry points."""
    (folder / "brokenplug.py").write_text(module)
    dist = folder / _DIST
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: cpt-broken-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(entry_points + "\n")


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_a_plugin_cpt_cannot_use_is_one_line_naming_its_distribution(case, tmp_path):
    entry, module, expected = BROKEN[case]
    _distribution(tmp_path, entry, module)
    done = _cpt(["mission", "--seed", "1"], _with_path(os.environ, tmp_path), timeout=120)
    assert done.returncode == 2, (done.stdout[-500:], done.stderr[-2000:])
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr[-2000:]
    assert lines[0].startswith(("cpt: error: ", "cpt mission: error: ")) and expected in lines[0], lines[0]


CENTROID = '''
import math
from cpt_declare.core.types import Declarator

class Centroid(Declarator):
    """Declares the mean of the N_dec most recent LCDPs as soon as there are N_dec."""
    method = "centroid"

    def _evaluate(self):
        w = self.window()
        n = self.params.n_dec
        if len(w) < n:
            return None
        return math.fsum(p.x for p in w) / n, math.fsum(p.y for p in w) / n, n
'''


def test_a_declarator_plugin_is_a_declare_method(tmp_path):
    _distribution(tmp_path, "[cpt.declarators]\ncentroid = brokenplug:Centroid", CENTROID)
    env = _with_path(os.environ, tmp_path)
    r = _json(_cpt(["mission", "--seed", "1", "--set", "declare.method=centroid", "--set", "declare.n_dec=2",
                    "--json"], env))
    assert r["method"] == "centroid" and r["declared"] is not None and r["lcdp_count"] >= 2, r
    paper = _json(_cpt(["mission", "--seed", "1", "--json"], env))
    assert paper["method"] == "siz_t" and paper["t_declare_s"] > r["t_declare_s"]  # 2 LCDPs, no zone test
    bad = _cpt(["mission", "--set", "declare.method=centroids"], env)
    assert bad.returncode == 2 and "is not one of siz_t, joe2005, refined, centroid" in bad.stderr, bad.stderr


@pytest.mark.parametrize("argv, said", [
    ([], "which layer? run it as cpt_layer_node --ros-args -p layer:=NAME"),
    (["--ros-args", "-p", "layer:=find_plume"], "layer 'find_plume' has its own node: run cpt_find_plume_node"),
    (["--ros-args", "-p", "layer:=nope"], "no layer 'nope'; layers: find_plume,"),
])
def test_the_generic_layer_node_refuses_a_layer_it_cannot_run_in_one_line(argv, said):
    from cpt_bringup import procs

    done = subprocess.run([procs.executable("cpt_layer_node"), *argv], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [done.stderr.strip()] and said in done.stderr, done.stderr
