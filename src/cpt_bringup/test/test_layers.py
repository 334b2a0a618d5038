"""The layer registry is the only list of layers, and everything that needs layers follows it."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

from cpt_bringup import graph
from cpt_mission import layers as L
from cpt_mission.mission import Mission
from cpt_mission.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[3]


def test_subsumption_order_is_find_maintain_reacquire_map_declare_avoid_geofence():
    paper = [la.name for la in L.LAYERS if la.name in L.STRATEGIES["paper"]]
    assert paper == ["find_plume", "maintain_plume", "reacquire_plume", "plume_map", "declare_source",
                     "avoid_obstacle", "geofence"]


def test_every_strategy_runs_registered_layers_in_registry_order():
    names = [la.name for la in L.LAYERS]
    for strategy, layers in L.STRATEGIES.items():
        assert set(layers) <= set(names), strategy
        sc = load_scenario("obstacles", [f"strategy={strategy}", "behaviors.plume_map.enabled=true",
                                         "behaviors.geofence.enabled=true"])
        got = [la.name for la in L.layers_for(sc)]
        assert got == [n for n in names if n in layers], strategy  # priority = registry order
        assert got[-2:] == ["avoid_obstacle", "geofence"]
        # exactly one layer declares, and one reports the mission's completion, in every strategy
        assert sum("declaration" in la.outputs for la in L.layers_for(sc)) == 1, strategy
        assert sum("mission_complete" in la.outputs for la in L.layers_for(sc)) == 1, strategy


def test_scenarios_enable_their_optional_layers():
    assert [la.name for la in L.layers_for(load_scenario("paper"))] == [
        "find_plume", "maintain_plume", "reacquire_plume", "declare_source"]
    both = load_scenario("obstacles", ["behaviors.plume_map.enabled=true", "behaviors.geofence.enabled=true"])
    assert [la.name for la in L.layers_for(both)] == [la.name for la in L.LAYERS if la.name in L.STRATEGIES["paper"]]


def test_runner_graph_and_arbiter_follow_the_registry():
    sc = load_scenario("obstacles", ["behaviors.plume_map.enabled=true", "behaviors.geofence.enabled=true"])
    names = [la.name for la in L.layers_for(sc)]
    assert list(Mission(sc, 1).layers) == names
    params = graph.node_parameters(sc, 1, True, 1.0, True)
    assert params["arbiter"]["inputs"] == names
    assert params["avoid_obstacle"]["lower_layers"] == names[:names.index("avoid_obstacle")]  # its "wanted" input
    assert [s.key for s in graph.layer_specs(sc)] == names
    topics = graph.sim_topics(sc)
    assert topics["sonar/ranges"] == (1, 1) and topics["cpt/guidance"] == (1, 2)  # sim + avoid's "command"
    assert topics["cpt/cmd/find_plume"] == (1, 2)  # arbiter + avoid's wish


def test_every_layer_has_a_console_script_and_a_scenario_block():
    # cpt_bringup: cpt_layer_node, the node of an installed plugin's layers
    scripts = "".join((ROOT / "src" / p / "setup.py").read_text() for p in ("cpt_behaviors", "cpt_declare",
                                                                                 "cpt_peers", "cpt_bringup"))
    paper = load_scenario("paper")
    for la in L.LAYERS:
        assert f"'{la.executable} = " in scripts, la.executable
        assert la.name in paper["behaviors"], la.name


def test_no_other_list_of_layer_names_in_the_code():
    """The names appear together only in the registry: a tuple/list literal holding three or more
    layer names anywhere else in the package code is a parallel list to keep in step by hand."""
    names = [la.name for la in L.LAYERS]
    alternatives = "|".join(names)
    pattern = re.compile(r"[\[(]\s*(?:\"(?:" + alternatives + r")\"\s*,\s*){2,}")
    files = subprocess.run(["git", "ls-files", "src/*/cpt_*/*.py", "src/*/cpt_*/**/*.py"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    offenders = [f for f in files if pattern.search((ROOT / f).read_text()) and not f.endswith(("cpt_mission/layers.py", "cpt_mission/strategies.py"))]
    assert not offenders, offenders


def test_peer_params_dataclass_defaults_are_the_paper_scenarios_values():
    """The peers' dataclass defaults (what a node started by hand runs) equal paper.yaml's values
    (the go-home block aside: it is the Declare-Source layer's, tested with it)."""
    import dataclasses

    paper = load_scenario("paper")
    for name in ("surge_cast", "surge_spiral", "infotaxis", "particle_filter"):
        la = L.by_name(name)
        default = type(la.params(paper))()
        got = la.params(paper)
        if hasattr(default, "home"):
            got = dataclasses.replace(got, home=default.home)
        assert got == default, name
