"""The in-process mission runner and Monte Carlo: determinism, seeds, scoring, outputs, a success bound."""

from __future__ import annotations

import csv
import json

import pytest

from cpt_bringup.cli.main import main as cpt_main
from cpt_experiments import montecarlo as mc
from cpt_mission.mission import Mission, run_mission
from cpt_mission.scenario import load_scenario

SUMMARY_KEYS = {"runs", "success", "spurious", "over_time", "success_rate", "mean_error_m", "mean_dx_m",
                "mean_dy_m", "within_2m", "within_2_5m", "within_5_10m", "mean_t_d_s", "mean_t_mission_s", "wall_s"}
MISSION_KEYS = {"outcome", "declared", "error_m", "t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "seed"}


@pytest.fixture(scope="module")
def paper():
    return load_scenario("paper")


def test_same_seed_gives_the_same_mission_and_other_seeds_differ(paper):
    a, b, c = run_mission(paper, 5), run_mission(paper, 5), run_mission(paper, 6)
    assert a == b
    assert a["declared"] != c["declared"]
    assert MISSION_KEYS <= a.keys()


def test_mission_seed_from_a_batch_reproduces_that_mission(paper):
    seeds = mc.mission_seeds(123, 3)
    assert len(set(seeds)) == 3 and seeds == mc.mission_seeds(123, 3)
    results, interrupted = mc.run_batch(paper, seeds, workers=1)
    assert not interrupted
    assert results[2]["declared"] == run_mission(paper, seeds[2])["declared"]


def test_rotated_flow_scenario_works_without_code_change():
    north = load_scenario("flow_north")
    results, _ = mc.run_batch(north, mc.mission_seeds(3, 8), workers=2)
    s = mc.summarise(results, 0.0)
    assert s["success"] >= 7, s
    assert s["mean_dy_m"] > 0.0, "the bias is down-flow, here +y"


def test_declaration_reaches_the_declare_layer_and_the_vehicle_returns_home(paper):
    m = Mission(paper, 2, trace=True)
    r = m.run()
    assert r["outcome"] == "success"
    assert m.cores["declare_source"].mission_complete
    hx, hy = paper["home"]
    assert abs(m.trace.x[-1] - hx) < 3.0 and abs(m.trace.y[-1] - hy) < 3.0
    assert "declare_source" in m.trace.active
    assert r["t_mission_s"] > r["t_declare_s"] >= r["t_d_s"]


def test_summary_follows_table_one_definitions():
    rs = [
        {"outcome": "success", "declared": [21, 0], "error_m": 1.0, "dx_m": 1.0, "dy_m": 0.0, "downflow_m": 1.0,
         "t_d_s": 100.0, "t_mission_s": 300.0},
        {"outcome": "success", "declared": [24, 0], "error_m": 4.0, "dx_m": 4.0, "dy_m": 0.0, "downflow_m": 4.0,
         "t_d_s": 200.0, "t_mission_s": 400.0},
        {"outcome": "spurious", "declared": [40, 0], "error_m": 20.0, "dx_m": 20.0, "dy_m": 0.0, "downflow_m": 20.0,
         "t_d_s": None, "t_mission_s": 500.0},
        {"outcome": "over_time", "declared": None, "error_m": None, "dx_m": None, "dy_m": None, "downflow_m": None,
         "t_d_s": None, "t_mission_s": None},
    ]
    s = mc.summarise(rs, 1.5)
    assert SUMMARY_KEYS <= s.keys()
    assert (s["success"], s["spurious"], s["over_time"]) == (2, 1, 1)
    assert s["success_rate"] == 0.5
    assert s["mean_error_m"] == 2.5 and s["mean_dx_m"] == 2.5  # over successes, as Table I
    assert (s["within_2m"], s["within_2_5m"], s["within_5_10m"]) == (1, 1, 0)
    assert s["mean_t_d_s"] == 150.0 and s["mean_t_mission_s"] == 350.0
    lo, hi = s["success_rate_ci95"]
    assert lo < 0.5 < hi


def test_wilson_interval_is_sane_at_the_edges():
    assert mc.wilson_interval(1000, 1000)[1] == 1.0
    lo, hi = mc.wilson_interval(980, 1000)
    assert 0.968 < lo < 0.98 < hi < 0.99


def test_interrupt_keeps_the_missions_already_finished(paper):
    done = []

    def on_result(r):
        done.append(r)
        if len(done) == 2:
            raise KeyboardInterrupt

    results, interrupted = mc.run_batch(paper, mc.mission_seeds(1, 5), workers=1, on_result=on_result)
    assert interrupted and len(results) == 2


def test_montecarlo_cli_writes_summary_csv_and_figure(tmp_path, capsys):
    out = tmp_path / "mc"
    assert cpt_main(["montecarlo", "--runs", "3", "--workers", "1", "--seed", "3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "TABLE I" in text and "Li et al." in text and "980 of 1000" in text
    s = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= s.keys() and s["runs"] == 3
    rows = list(csv.DictReader(open(out / "missions.csv")))
    assert len(rows) == 3 and {"seed", "outcome", "error_m"} <= rows[0].keys()
    assert (out / "montecarlo.png").stat().st_size > 1000


def test_mission_cli_prints_json_and_draws_the_plot(tmp_path, capsys):
    png = tmp_path / "m.png"
    assert cpt_main(["mission", "--seed", "2", "--json", "--plot", str(png)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert MISSION_KEYS <= d.keys() and d["seed"] == 2
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("args, fragment", [
    (["mission", "--set", "declare.eps_tt=3"], "declare.eps_t"),
    (["mission", "--seed", "-1"], "--seed"),
    (["montecarlo", "--runs", "0"], "--runs"),
    (["mission", "--scenario", "nope"], "neither a built-in"),
])
def test_bad_arguments_exit_2_with_one_line(args, fragment, capsys):
    assert cpt_main(args) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1


def test_visit_declared_takes_one_picture_and_reports_the_verdict():
    verify = load_scenario("verify")
    r5 = run_mission(verify, 5)
    assert r5["verified"] is True  # declared 1.6 m from the source: in the camera's view
    r3 = run_mission(verify, 3)
    assert r3["error_m"] > 2.2 and r3["verified"] is False  # 2.4 m off: the source is not under the camera
    assert run_mission(load_scenario("paper"), 5)["verified"] is None  # the paper never visits


def test_rocks_block_the_vehicle_in_the_obstacles_scenario():
    """Rocks are applied to the vehicle each tick: the true track never enters one."""
    import numpy as np

    from cpt_sim.core.obstacles import contains

    m = Mission(load_scenario("obstacles"), 1, trace=True)
    m.run()
    x, y = np.array(m.trace.x), np.array(m.trace.y)
    for rock in m.field.obstacles.rocks:
        assert not np.any(contains(rock.shape, x, y)), rock
    # the world side corrects every tick: driven straight at a rock, the vehicle stops at its edge
    # and the mission JSON counts the contact (the avoid layer is not asked here)
    import math

    from cpt_mission import params as P
    from cpt_sim.core.pipeline import SimMission

    sim = SimMission(P.sim_params(load_scenario("obstacles"), 1))
    rock = m.field.obstacles.rocks[0]
    cx, cy = (rock.shape.x, rock.shape.y) if hasattr(rock.shape, "x") else np.mean(rock.shape.vertices, axis=0)
    xs, ys = [], []
    for _ in range(600):
        tick = sim.sense()
        xs.append(tick.truth.x)
        ys.append(tick.truth.y)
        sim.advance(math.atan2(cy - tick.truth.y, cx - tick.truth.x), 2.0)
    assert not np.any(contains(rock.shape, np.array(xs), np.array(ys)))
    assert math.hypot(xs[-1] - cx, ys[-1] - cy) < math.hypot(xs[0] - cx, ys[0] - cy) - 5.0  # it got there
    assert sim.result()["collisions"] >= 1


def test_bad_obstacle_spec_is_a_one_line_scenario_error():
    from cpt_mission.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="obstacles"):
        load_scenario("paper", ["obstacles=[{kind: rock, center: [1, 2], radius: -1}]"])


def test_a_mission_runs_its_process_blas_on_one_thread():
    """Every mission (the runner, Monte Carlo workers, sweeps), map or not: one BLAS thread, so no
    spare thread spins for a busy core (``cpt_ros.blas``); the node processes do it in run_nodes."""
    import subprocess
    import sys

    code = ("import json, threadpoolctl; from cpt_mission.mission import Mission; "
            "from cpt_mission.scenario import load_scenario; Mission(load_scenario('paper', []), 1); "
            "print(json.dumps([i['num_threads'] for i in threadpoolctl.threadpool_info() if i['user_api'] == 'blas']))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    threads = json.loads(out)
    assert len(threads) >= 2 and set(threads) == {1}, threads


def test_the_mission_json_measures_why_a_search_went_as_it_did(paper):
    """The keys the benchmark's two rules and its loss causes read: t_arrive_s (the references'
    rule, mission.arrival_radius), t_within_s, min_distance_m, lcdp_near (LCDPs within the success
    radius of the true source), t_no_contact_s of t_search_s (before the declaration)."""
    m = Mission(paper, 1, trace=True)
    r = m.run()
    sx, sy = paper["source"]
    lcdps = [(t, x, y) for t, x, y in m.trace.lcdps if t <= r["t_declare_s"] + m.t0]
    assert r["lcdp_near"] == sum(((x - sx) ** 2 + (y - sy) ** 2) ** 0.5 <= 10.0 for _, x, y in lcdps) > 0
    assert r["t_search_s"] == pytest.approx(r["t_declare_s"] + m.period, abs=1e-6)
    assert 0.0 < r["t_no_contact_s"] < r["t_search_s"]
    d = [((x - sx) ** 2 + (y - sy) ** 2) ** 0.5 for x, y in zip(m.trace.x, m.trace.y, strict=True)]
    assert r["min_distance_m"] == pytest.approx(min(d))
    assert r["t_within_s"] == pytest.approx(m.trace.t[next(i for i, e in enumerate(d) if e <= 10.0)] - m.t0)
    arrived = next((i for i, e in enumerate(d) if e <= 2.0), None)
    assert (r["t_arrive_s"] is None) == (arrived is None)
    wide = run_mission(load_scenario("paper", ["mission.arrival_radius=10"]), 1)
    assert wide["t_arrive_s"] == pytest.approx(r["t_within_s"])


def test_the_mission_line_names_scenario_strategy_and_declaration_method(capsys):
    """A user comparing strategies reads which one flew from the first line of `cpt mission`."""
    assert cpt_main(["mission", "--seed", "3", "--set", "strategy=infotaxis"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("mission seed 3 (paper, strategy infotaxis, declare infotaxis): "), first
