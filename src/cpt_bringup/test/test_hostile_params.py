"""Hostile parameters, scenario files and output paths (issue 19): each is one line and exit 2 before
any work — never a traceback, an allocation of gigabytes, or a batch lost after it ran."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cpt_bringup.cli.main import main as cpt_main
from cpt_mission import scenario as scn


def run(capsys, *args) -> tuple[int, str, str]:
    code = cpt_main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and len(lines[0]) <= 340, err  # "cpt mission: error: " + <= 300
    return code, out, err


def refused(*sets: str) -> str:
    with pytest.raises(scn.ScenarioError) as e:
        scn.load_scenario("paper", list(sets))
    msg = str(e.value)
    assert "\n" not in msg and len(msg) <= scn.MAX_MESSAGE, msg
    return msg


# ------------------------------------------------------------------ values the issue measured
@pytest.mark.parametrize("sets", [
    ["area.x=[0, 1.0e+12]"],                                  # 1.46 TiB of flow grid
    ["behaviors.reacquire_plume.n_segments=0"],               # IndexError
    ["behaviors.reacquire_plume.n_segments=100000000"],       # 5.7 GB of petals
    ["behaviors.plume_map.cell=0"], ["behaviors.plume_map.cell=0.0001"],
    ["behaviors.avoid_obstacle.path_step=0"], ["behaviors.avoid_obstacle.heading_step=0"],
    ["sensors.sonar.angle_increment=0"],
    ["behaviors.lambda_s=-1"], ["behaviors.find_plume.speed=-5"],
    ["obstacles=[{kind: rock, center: [80, -30], radius: 3}]"],  # a rock on top of home
])
def test_the_issues_parameters_are_refused_in_one_line(sets):
    refused(*sets)


def test_a_rock_on_home_names_home():
    assert "covers home" in refused("obstacles=[{kind: rock, center: [80, -30], radius: 3}]")


def test_numbers_like_1e3_parse_as_numbers():
    s = scn.load_scenario("paper", ["flow.mean=[1e0, 0]", "t_max=1e3", "declare.eps_t=5E0"])
    assert s["flow"]["mean"] == [1.0, 0.0] and s["t_max"] == 1000.0 and s["declare"]["eps_t"] == 5.0
    assert "flow.mean" in refused("flow.mean=[1e3, 0]")  # a number now, out of range: not "not a number"
    assert "not a number" not in refused("flow.mean=[1e3, 0]")


def test_deep_yaml_is_refused_not_a_recursion_error(tmp_path, capsys):
    refused("declare.eps_t=" + "[" * 5000 + "]" * 5000)
    f = tmp_path / "deep.yaml"
    f.write_text("declare: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n")
    code, _, err = run(capsys, "mission", "--scenario", f)
    assert code == 2 and "nested deeper" in err


def test_a_billion_laughs_scenario_is_refused_fast_and_short(tmp_path, capsys, peak_memory):
    """443 bytes that expand to 10^9 values: 12 s, 1.2 GB and a 358 MB error line before."""
    text = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True))
    assert len(text) < 600
    f = tmp_path / "lol.yaml"
    f.write_text(text)
    (code, _, err), peak = peak_memory(run, capsys, "mission", "--scenario", f)
    # refused by the alias count before anything is expanded: no memory to speak of, a short line
    # (its speed is no claim here: a loaded machine changes it; that it never expands does not)
    assert code == 2 and "aliases expanded" in err and peak < 64 * 2**20 and len(err) < 600, (peak, len(err))
    flow = "[&a [x, x, x, x, x, x, x, x, x, x]" + "".join(
        f", &{c} [{', '.join(['*' + p] * 10)}]" for p, c in zip("abcdefgh", "bcdefghi", strict=True)) + "]"
    assert "aliases expanded" in refused("declare.eps_t=" + flow)  # the same through --set


def test_a_recursive_alias_is_refused():
    assert "recursive" in refused("area.x=&a [0, *a]")


def test_huge_values_make_short_messages():
    msg = refused("area.x=[" + ", ".join(["1"] * 10_000) + "]")
    assert "10000 elements" in msg
    assert len(refused("declare.method=" + "x" * 100_000)) <= scn.MAX_MESSAGE
    assert len(refused("no.such." + "k" * 5000 + "=1")) <= scn.MAX_MESSAGE


def test_a_huge_scenario_file_is_refused_by_size(tmp_path, capsys):
    f = tmp_path / "big.yaml"
    f.write_text("# " + "x" * (scn.MAX_YAML_BYTES + 10) + "\n")
    code, _, err = run(capsys, "mission", "--scenario", f)
    assert code == 2 and "larger than" in err


# -------------------------------------------------------------------------------- output paths
@pytest.fixture
def no_missions(monkeypatch):
    """Fail the test if any mission starts: the path must be refused before."""
    import cpt_mission.mission as mission_mod

    def boom(*a, **k):
        raise AssertionError("a mission ran before the output path was checked")

    monkeypatch.setattr(mission_mod, "run_mission", boom)
    monkeypatch.setattr(mission_mod.Mission, "__init__", boom)


@pytest.mark.parametrize("executor", ["pool", "dask"])
@pytest.mark.parametrize("where", ["file", "/dev/null", "/proc", "/proc/x/y"])
def test_montecarlo_out_is_checked_before_any_mission(tmp_path, capsys, no_missions, executor, where):
    out = tmp_path / "afile" if where == "file" else Path(where)
    if where == "file":
        out.write_text("x")
    code, _, err = run(capsys, "montecarlo", "--runs", "3", "--executor", executor, "--workers", "1", "--out", out)
    assert code == 2 and "--out" in err


@pytest.mark.parametrize("plot", ["missing/dir/m.png", "m.xyz", "/proc/m.png", "/dev/null"])
def test_mission_plot_path_is_checked_before_the_mission(tmp_path, capsys, no_missions, monkeypatch, plot):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "mission", "--plot", plot)
    assert code == 2 and "--plot" in err


@pytest.mark.parametrize("args, word", [
    (["--t", "1e9"], "--t"), (["--dpi", "0"], "--dpi"), (["--dpi", "20000"], "--dpi"),
    (["--png", "nope/p.png"], "--png"), (["--png", "p.gif"], "--png"),
])
def test_snapshot_refuses_what_would_hang_or_fail_late(tmp_path, capsys, monkeypatch, args, word):
    monkeypatch.chdir(tmp_path)
    argv = ["snapshot", *args] + ([] if "--png" in args else ["--png", "p.png"])
    code, _, err = run(capsys, *argv)
    assert code == 2 and word in err  # a usage error before any work (a hang: pytest-timeout's)


@pytest.mark.parametrize("args, word", [
    (["--record", "nope/r.mcap"], "--record"), (["--record", "r.bag"], "--record"),
    (["--record", "/dev/null"], "--record"), (["--run-dir", "/proc/run"], "--run-dir"),
])
def test_launch_outputs_are_checked_before_the_graph(tmp_path, capsys, monkeypatch, args, word):
    from cpt_bringup import graph

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(graph, "run_graph", lambda *a, **k: pytest.fail("the graph started"))
    code, _, err = run(capsys, "launch", *args)
    assert code == 2 and word in err


def test_bag_render_and_verify_mask_use_the_same_check(tmp_path, capsys):
    bag = Path(__file__).resolve().parents[3] / "bags" / "paper_seed1.mcap"
    assert "folder" in run(capsys, "bag", "render", bag, "--png", tmp_path / "no" / "x.png")[2]
    assert run(capsys, "verify", "--eval", "--n", "1", "--mask", tmp_path / "m.jpg")[0] == 2


# ------------------------------------------------------------- a batch is never lost at the end
def _mc(tmp_path, *extra) -> list[str]:
    # ~0.1 s missions: a 10 Hz fluorometer, home near the source
    return ["montecarlo", "--runs", "3", "--seed", "5", "--set", "sensors.fluorometer.rate=10",
            "--set", "home=[35,-5]", "--executor", "pool", "--workers", "1", "--out", str(tmp_path / "mc"), *extra]


def test_the_pool_stores_each_mission_and_an_output_error_loses_none(tmp_path, capsys, monkeypatch):
    from cpt_experiments import montecarlo as mc

    real = mc.write_outputs
    monkeypatch.setattr(mc, "write_outputs", lambda *a, **k: (_ for _ in ()).throw(OSError(28, "No space left")))
    code, _, err = run(capsys, *_mc(tmp_path))
    assert code == 1 and "3 finished missions are stored" in err and "--resume" in err
    stored = (tmp_path / "mc" / "store" / "missions.csv").read_text().splitlines()
    assert len(stored) == 4  # header + 3 missions
    monkeypatch.setattr(mc, "write_outputs", real)
    import cpt_mission.mission as mission_mod

    monkeypatch.setattr(mission_mod, "run_mission", lambda *a, **k: pytest.fail("a stored mission ran again"))
    code, out, err = run(capsys, "montecarlo", "--resume", tmp_path / "mc", "--executor", "pool", "--json")
    assert code == 0, err
    assert json.loads(out)["runs"] == 3 and (tmp_path / "mc" / "missions.csv").exists()


# ------------------------------------------------------------------ numeric flags (issue 24)
BAG = Path(__file__).resolve().parents[3] / "bags" / "paper_seed1.mcap"


@pytest.fixture()
def nothing_starts(monkeypatch):
    """Starting a graph, a ROS session or the doctor's relay fails the test: a bad flag must be refused
    while the command line is parsed, before anything runs."""
    import cpt_ros.node
    from cpt_bringup import graph
    from cpt_bringup.cli import doctor

    def started(*_a, **_k):
        raise AssertionError("started with a bad flag")

    for owner, name in ((graph, "run_graph"), (graph, "run_no_sim"), (cpt_ros.node, "ros_session"),
                        (doctor, "relay_exchange")):
        monkeypatch.setattr(owner, name, started)


@pytest.mark.parametrize("cmd, flag", [
    (["launch"], "--timeout"), (["launch"], "--discovery-timeout"), (["launch", "--no-sim"], "--timeout"),
    (["launch"], "--realtime"), (["launch", "--composed"], "--processes"), (["launch"], "--domain"),
    (["replay", BAG], "--rate"), (["replay", BAG], "--delay"), (["replay", BAG], "--domain"),
    (["record", "{tmp}/r.mcap"], "--duration"), (["record", "{tmp}/r.mcap"], "--chunk-interval"),
    (["record", "{tmp}/r.mcap"], "--discovery-period"), (["record", "{tmp}/r.mcap"], "--domain"),
    (["view"], "--max-rate"), (["view"], "--duration"), (["view"], "--domain"),
    (["doctor"], "--timeout"), (["doctor"], "--count"),
])
@pytest.mark.parametrize("value", ["-1", "nan", "inf", "1e400"])
def test_a_negative_or_not_finite_numeric_flag_is_one_line_before_anything_starts(
        tmp_path, capsys, nothing_starts, cmd, flag, value):
    code, _, err = run(capsys, *[str(c).format(tmp=tmp_path) for c in cmd], f"{flag}={value}")
    assert code == 2 and f"argument {flag}: " in err and "allowed" in err, err


def test_verify_eval_refuses_a_negative_seed_in_one_line(capsys):
    code, _, err = run(capsys, "verify", "--eval", "--n", "2", "--seed", "-1")
    assert code == 2 and "--seed -1" in err
