"""A surge peer declares with its own rule (``behaviors.<peer>.declare``) in every front end, and an
explicit ``declare.*`` (a file or ``--set``) replaces that rule and means what it says."""

from __future__ import annotations

import json

import pytest
import yaml

from cpt_bringup.cli import benchmark as bm_cli
from cpt_bringup.cli.main import main as cpt_main
from cpt_experiments import plan as sp
from cpt_mission import params as P
from cpt_mission.mission import Mission
from cpt_mission.scenario import load_scenario, load_scenario_text

PAPER_DECLARE = load_scenario("paper")["declare"]
#: a peer rule unlike the paper's, so every front end shows which one it used
RULE = ["behaviors.surge_cast.declare.method=refined", "behaviors.surge_cast.declare.eps_t=9",
        "behaviors.surge_cast.declare.n_dec=4"]
PEER = ["strategy=surge_cast", *RULE]


def _rule(declare: dict) -> tuple:
    return declare["method"], declare["eps_t"], declare["n_dec"]


def _front_ends(sets: list[str], tmp_path) -> dict[str, tuple]:
    """(method, eps_t, n_dec) of the declarator each front end builds for ``sets``."""
    s = load_scenario("paper", sets)
    out = {"mission": _rule(P.flatten(Mission(s, 1).cores["declare_source"].params.declare))}
    from cpt_bringup import graph

    out["launch"] = _rule(graph.node_parameters(s, 1, True, 0.0, True)["declare_source"]["declare"])
    strategy = s["strategy"]
    _, cells = bm_cli._cells(["paper"], [x for x in sets if not x.startswith("strategy=")], [strategy])
    out["benchmark"] = _rule(cells[0][2]["declare"])
    base = [x for x in sets if not x.startswith("declare.")]
    axes = [sp.Axis(x.split("=")[0], (yaml.safe_load(x.split("=")[1]),)) for x in sets if x.startswith("declare.")]
    out["sweep"] = _rule(sp.build_cells("paper", base, axes)[0].scenario["declare"])
    mc = tmp_path / "mc"
    assert cpt_main(["montecarlo", "--runs", "1", "--workers", "1", "--executor", "pool", "--seed", "3",
                     "--out", str(mc), *[a for x in sets for a in ("--set", x)]]) == 0
    out["montecarlo"] = _rule(json.loads((mc / "scenario.json").read_text())["declare"])
    return out


def test_a_peer_declares_with_its_own_rule_in_mission_montecarlo_sweep_benchmark_and_launch(tmp_path):
    got = _front_ends(PEER, tmp_path)
    assert got == dict.fromkeys(got, ("refined", 9.0, 4)), got


def test_an_explicit_declare_set_replaces_the_peers_rule_and_means_what_it_says(tmp_path):
    got = _front_ends([*PEER, "declare.eps_t=4"], tmp_path)
    # eps_t as said; the rest paper.yaml's, not the peer's (refined, 4)
    assert got == dict.fromkeys(got, (PAPER_DECLARE["method"], 4.0, PAPER_DECLARE["n_dec"])), got


def test_a_scenario_file_with_declare_keys_is_explicit_too(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text("strategy: surge_cast\ndeclare: {n_dec: 3}\n")
    s = load_scenario(str(f), RULE)
    assert _rule(s["declare"]) == (PAPER_DECLARE["method"], PAPER_DECLARE["eps_t"], 3)


def test_the_paper_strategy_and_the_self_declaring_peers_keep_declare_as_it_is():
    for strategy in ("paper", "infotaxis", "particle_filter"):
        assert load_scenario("paper", [f"strategy={strategy}", *RULE])["declare"] == PAPER_DECLARE


def test_each_surge_peer_has_its_rule_in_paper_yaml():
    """The default rule of each peer is its scenario block (what its tuning chose), applied when the
    strategy is set, and the mission JSON names the declarator it used."""
    paper = load_scenario("paper")
    for peer, cls in P.DECLARE_RULES.items():
        rule = paper["behaviors"][peer]["declare"]
        assert set(rule) == {"method", "eps_t", "n_dec"} and cls() == cls(**rule)
        s = load_scenario("paper", [f"strategy={peer}"])
        assert _rule(s["declare"]) == _rule(rule)
        assert {k: v for k, v in s["declare"].items() if k not in rule} == \
            {k: v for k, v in PAPER_DECLARE.items() if k not in rule}


def test_a_grid_over_strategies_gives_each_cell_its_strategys_rule():
    cells = sp.build_cells("paper", RULE, [sp.Axis("strategy", ("paper", "surge_cast"))])
    assert [_rule(c.scenario["declare"]) for c in cells] == [_rule(PAPER_DECLARE), ("refined", 9.0, 4)]
    # a grid over the peer's rule itself
    cells = sp.build_cells("paper", ["strategy=surge_cast"],
                              [sp.Axis("behaviors.surge_cast.declare", ({"eps_t": 8}, {"method": "refined"}))])
    own = load_scenario("paper")["behaviors"]["surge_cast"]["declare"]  # a mapping sets its keys in the block
    assert [_rule(c.scenario["declare"]) for c in cells] == [(own["method"], 8.0, own["n_dec"]),
                                                             ("refined", own["eps_t"], own["n_dec"])]


def test_a_recorded_scenario_reloads_with_the_declarator_it_ran():
    """A bag's ``cpt_scenario`` is the loaded scenario: its declare block is explicit and unchanged."""
    s = load_scenario("paper", PEER)
    again = load_scenario_text(yaml.safe_dump(s, sort_keys=False), "bag")
    assert again["declare"] == s["declare"]


@pytest.mark.parametrize("bad", ["behaviors.surge_cast.declare.method=nope", "behaviors.surge_spiral.declare.n_dec=0",
                                 "behaviors.surge_cast.declare.eps_tt=3"])
def test_a_bad_rule_value_is_one_line_exit_2(bad, capsys):
    assert cpt_main(["mission", "--set", bad, "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "behaviors.surge_" in err[0] and "Traceback" not in err[0]
