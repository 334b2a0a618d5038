"""Scenario loading: paper defaults, overlays, --set overrides and one-line validation errors."""

import pytest

from cpt_mission.scenario import ScenarioError, builtin_names, load_scenario, load_scenario_text, parse_set


def test_paper_scenario_carries_the_papers_values():
    s = load_scenario()
    assert s["name"] == "paper"
    assert s["area"] == {"x": [0.0, 100.0], "y": [-50.0, 50.0]}
    assert s["source"] == [20.0, 0.0] and s["home"] == [80.0, -30.0]
    assert s["flow"]["mean"] == [2.0, 0.0] and s["t_max"] == 1000.0
    assert {k: s["declare"][k] for k in ("method", "eps_t", "n_dec")} == {"method": "siz_t", "eps_t": 6.0, "n_dec": 6}
    assert s["plume"]["release_rate"] == 10.0


def test_set_overrides_one_key_and_coerces_numbers():
    s = load_scenario("paper", ["declare.eps_t=4", "flow.mean=[0, 2]", "declare.method=refined"])
    assert s["declare"]["eps_t"] == 4.0 and isinstance(s["declare"]["eps_t"], float)
    assert s["flow"]["mean"] == [0.0, 2.0]
    assert s["declare"]["method"] == "refined"
    assert s["declare"]["n_dec"] == 6  # untouched keys keep the paper's value


def test_file_is_merged_over_paper(tmp_path):
    f = tmp_path / "north.yaml"
    f.write_text("flow: {mean: [0.0, 1.0]}\nsource: [0.0, -30.0]\n")
    s = load_scenario(str(f))
    assert s["name"] == "north"
    assert s["flow"]["mean"] == [0.0, 1.0] and s["flow"]["K"] == 10.0
    assert s["source"] == [0.0, -30.0]


@pytest.mark.parametrize(
    "override, fragment",
    [
        ("declare.eps_tt=3", "did you mean 'declare.eps_t'"),
        ("vehicle.speedmode=ground", "did you mean 'vehicle.speed_mode'"),
        ("declare.method=foo", "declare.method: 'foo' is not one of siz_t, joe2005, refined"),
        ("flow.mean=[1]", "flow.mean: [1.0] has 1 element; allowed a list of 2 finite numbers"),
        ("t_max=-1", "out of range"),
        ("declare.n_dec=2.5", "declare.n_dec: 2.5 is not an integer; allowed 1 .. 1000"),
        ("declare.eps_t=.nan", "finite"),
        ("source=[200, 0]", "outside the area"),
        ("declare=3", "expected a mapping"),
        ("eps_t", "expected key=value"),
    ],
)
def test_invalid_values_give_one_clear_line(override, fragment):
    with pytest.raises(ScenarioError) as e:
        load_scenario("paper", [override])
    msg = str(e.value)
    assert fragment in msg and "\n" not in msg


def test_missing_and_broken_files_are_clear(tmp_path):
    with pytest.raises(ScenarioError, match="neither a built-in"):
        load_scenario(str(tmp_path / "nope.yaml"))
    bad = tmp_path / "bad.yaml"
    bad.write_text("flow: {mean: [1, 2\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(str(bad))
    lst = tmp_path / "list.yaml"
    lst.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="mapping"):
        load_scenario(str(lst))


def test_parse_set_reads_yaml_values():
    assert parse_set("a.b=3") == ("a.b", 3)
    assert parse_set("a=[1, 2]") == ("a", [1, 2])
    assert parse_set("m=siz_t") == ("m", "siz_t")


def test_paper_is_a_builtin():
    assert "paper" in builtin_names()


def test_paper_yaml_has_no_numbers_hidden_in_strings():
    """YAML 1.1 reads 8.3e8 as a string; every string value of the schema must be a real word."""
    from cpt_mission.scenario import _paths, get

    s = load_scenario()
    for path in _paths(s):
        v = get(s, path)
        if isinstance(v, str):
            with pytest.raises(ValueError):
                float(v)


def test_optional_numbers_accept_null_or_number():
    assert load_scenario("paper", ["declare.refined_eps=4"])["declare"]["refined_eps"] == 4.0
    assert load_scenario("paper", ["declare.refined_eps=null"])["declare"]["refined_eps"] is None
    with pytest.raises(ScenarioError, match=r"^declare.refined_eps: 'abc' is not a number; allowed null or 0.01 .. 1000 m$"):
        load_scenario("paper", ["declare.refined_eps=abc"])


def test_declare_methods_come_from_the_registry(monkeypatch):
    """declare.method admits exactly the registry's names: a new declarator needs no scenario edit."""
    from cpt_declare.core import types

    registry = dict(types.METHODS)  # the registry lives in types.py (DeclareParams reads it), methods.py fills it
    monkeypatch.setattr(types, "METHODS", registry)  # a copy: the real registry keeps its order
    registry["mine"] = registry["siz_t"]
    assert load_scenario("paper", ["declare.method=mine"])["declare"]["method"] == "mine"
    del registry["joe2005"]
    with pytest.raises(ScenarioError, match=r"^declare.method: 'joe2005' is not one of siz_t, refined, mine$"):
        load_scenario("paper", ["declare.method=joe2005"])


def test_exponent_numbers_in_files_are_numbers(tmp_path):
    """YAML 1.1 reads 1e3 (no dot, no exponent sign) as a string; a scenario file means the number."""
    f = tmp_path / "exp.yaml"
    f.write_text("t_max: 1e3\nplume: {q: 8e8, r0_sq: 1E-3, gamma: .5e-3}\nmission: {success_radius: +1e1}\n")
    s = load_scenario(str(f))
    assert s["t_max"] == 1000.0 and s["plume"]["q"] == 8e8 and s["plume"]["r0_sq"] == 1e-3
    assert s["plume"]["gamma"] == 5e-4 and s["mission"]["success_radius"] == 10.0
    assert isinstance(load_scenario("paper", ["declare.n_dec=6"])["declare"]["n_dec"], int)
    assert load_scenario("paper", ["t_max=2e3"])["t_max"] == 2000.0


def test_values_are_coerced_to_their_field_kind():
    s = load_scenario("paper", ["behaviors.reacquire_plume.n_segments=6.0", "flow.K=5", "area.x=[0, 120]"])
    assert s["behaviors"]["reacquire_plume"]["n_segments"] == 6 and isinstance(s["behaviors"]["reacquire_plume"]["n_segments"], int)
    assert s["flow"]["K"] == 5.0 and isinstance(s["flow"]["K"], float)
    assert s["area"]["x"] == [0.0, 120.0] and all(isinstance(v, float) for v in s["area"]["x"])


HUGE_ROCK = "[{kind: rock, center: [10, 10], radius: 1e200}]"
RADIUS_LINE = "obstacles[0].radius: 1e+200 is out of range; allowed 0 (exclusive) .. 1e5 m"


def test_a_huge_obstacle_is_one_line_with_the_allowed_range(tmp_path, capsys):
    """A file and --set give the same line as the simulator node's obstacles_yaml (issue 24: OverflowError;
    the node's side: cpt_sim/test/test_obstacles.py)."""
    from cpt_bringup.cli.main import main as cpt_main

    with pytest.raises(ScenarioError) as e:
        load_scenario("paper", [f"obstacles={HUGE_ROCK}"])
    assert str(e.value) == RADIUS_LINE
    f = tmp_path / "rock.yaml"
    f.write_text(f"obstacles: {HUGE_ROCK}\n")
    assert cpt_main(["mission", "--scenario", str(f)]) == 2
    err = capsys.readouterr().err
    assert err == f"cpt mission: error: {RADIUS_LINE}\n"


def test_a_recorded_scenario_from_another_version_skips_keys_it_does_not_know_and_names_them():
    """A bag stores every key of its day; a renamed parameter must not make it unreadable."""
    text = "name: paper\nbehaviors:\n  surge_cast:\n    cast_width: 2.0\n  maintain_plume:\n    speed: 1.5\n"
    with pytest.raises(ScenarioError, match="unknown scenario key 'behaviors.surge_cast.cast_width'"):
        load_scenario_text(text, "bag")
    unknown: list[str] = []
    s = load_scenario_text(text, "bag", unknown=unknown)
    assert unknown == ["'behaviors.surge_cast.cast_width'"]
    assert s["behaviors"]["maintain_plume"]["speed"] == 1.5  # the keys it knows still apply
    with pytest.raises(ScenarioError):  # and their values are still checked
        load_scenario_text(text.replace("1.5", "-3"), "bag", unknown=[])
