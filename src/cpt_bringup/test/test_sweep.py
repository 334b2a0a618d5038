"""cpt sweep without a cluster: grid specs, cells, the store, resume checks, objectives, one-line errors."""

from __future__ import annotations

import io
import json

import pytest

from cpt_bringup.cli.main import main as cpt_main
from cpt_experiments import dask_run as sd
from cpt_experiments import plan as sp
from cpt_experiments import sweep as sw
from cpt_mission.errors import CptError
from cpt_mission.mission import run_mission
from cpt_mission.scenario import load_scenario


def test_grid_range_includes_the_stop_and_keeps_decimal_steps_exact():
    assert sp.parse_grid("declare.eps_t=2:10:1").values == tuple(range(2, 11))
    assert sp.parse_grid("plume.sigma=0.1:0.3:0.1").values == (0.1, 0.2, 0.3)
    assert sp.parse_grid("declare.n_dec=3,4,6,8").values == (3, 4, 6, 8)
    assert sp.parse_grid("flow.meander=large, none").values == ("large", "none")
    assert sp.parse_grid("source=[[20, 0], [30, 5]]").values == ([20, 0], [30, 5])
    assert sp.parse_grid(" declare.eps_t = 4 ").key == "declare.eps_t"


@pytest.mark.parametrize("spec, fragment", [
    ("declare.eps_t", "expected KEY="),
    ("=1,2", "empty key"),
    ("declare.eps_t=", "no values"),
    ("declare.eps_t=2:10", "START:STOP:STEP"),
    ("declare.eps_t=10:2:1", "below the start"),
    ("declare.eps_t=2:10:0", "step must be > 0"),
    ("declare.eps_t=a:10:1", "not a number"),
    ("declare.n_dec=3,,4", "empty value"),
    ("declare.n_dec=3,4,3", "given twice"),
    ("declare.eps_t=0:1e9:1", "at most"),
])
def test_bad_grid_spec_is_one_line(spec, fragment):
    with pytest.raises(CptError, match=fragment) as e:
        sp.parse_grid(spec)
    assert "\n" not in str(e.value)


def test_cells_are_the_product_in_order_and_equal_the_loaders_scenario():
    axes = [sp.parse_grid("declare.eps_t=4,6"), sp.parse_grid("declare.n_dec=3,6,8")]
    cells = sp.build_cells("paper", ["sensors.fluorometer.rate=10"], axes)
    assert [c.params for c in cells[:4]] == [{"declare.eps_t": 4, "declare.n_dec": 3},
                                             {"declare.eps_t": 4, "declare.n_dec": 6},
                                             {"declare.eps_t": 4, "declare.n_dec": 8},
                                             {"declare.eps_t": 6, "declare.n_dec": 3}]
    assert len(cells) == 6
    for c in (cells[0], cells[5]):
        sets = ["sensors.fluorometer.rate=10"] + [f"{k}={v}" for k, v in c.params.items()]
        assert c.scenario == load_scenario("paper", sets)  # the fast path is the loader's result


@pytest.mark.parametrize("grid, sets, fragment", [
    (["declare.eps_tt=2:4:1"], [], "did you mean 'declare.eps_t'"),
    (["declare.eps_t=0:2:1"], [], "out of range"),
    (["declare.n_dec=3.5,4"], [], "--grid declare.n_dec=3.5: declare.n_dec: .*integer"),
    (["declare=1,2"], [], "expected a mapping"),
    (["declare.eps_t=2,3", "declare.eps_t=4"], [], "given twice"),
    (["declare.eps_t=2,3"], ["declare.eps_t=4"], "both --set and --grid"),
    (["source=[[20, 0], [90, 0]]", "area.x=[[0, 100], [0, 50]]"], [], "lies outside the area"),
])
def test_bad_grid_key_or_value_is_the_scenarios_one_line_error(grid, sets, fragment):
    with pytest.raises(CptError, match=fragment) as e:
        sp.make_plan("sweep", "paper", sets, grid, 2, 0)
    assert "\n" not in str(e.value)


def test_cells_share_the_mission_seeds_of_montecarlo():
    plan = sp.make_plan("sweep", "paper", [], ["declare.n_dec=4,6"], 3, 7)
    from cpt_experiments.montecarlo import mission_seeds

    assert plan.seeds == mission_seeds(7, 3)
    assert [j[2] for j in sw.Run(plan, None, [], set()).pending] == mission_seeds(7, 3) * 2


def _fake(cell, index, outcome="success", declared=(21.5, 0.25), verified=None):
    return {"cell": cell, "index": index, "seed": 100 + index, "outcome": outcome,
            "declared": list(declared) if declared else None, "error_m": 1.5 if declared else None,
            "dx_m": 1.5 if declared else None, "dy_m": 0.25 if declared else None, "downflow_m": 1.5 if declared else None,
            "t_declare_s": 190.1 if declared else None, "t_d_s": 150.0 if declared else None, "t_mission_s": 350.0,
            "lcdp_count": 12, "verified": verified, "collisions": 0, "wall_s": 0.3,
            "active_ticks": {"find_plume": 40 + index, "maintain_plume": 7},
            "t_arrive_s": 120.5 if declared else None, "t_within_s": 80.0, "min_distance_m": 0.75, "lcdp_near": 9,
            "t_no_contact_s": 60.5, "t_search_s": 190.2}


def test_store_round_trips_rows_and_cuts_a_partial_last_line(tmp_path):
    plan = sp.make_plan("sweep", "paper", [], ["declare.n_dec=4,6"], 3, 0)
    st = sp.Store.create(tmp_path / "run", plan)
    a = [_fake(0, 0), _fake(0, 1, "over_time", None, None), _fake(1, 2, verified=True)]
    st.append(a)
    with open(st.table, "a") as f:
        f.write("1,0,123,succ")  # a kill in the middle of a write
    rows = st.read()
    assert [sp.from_row(r) for r in rows] == a
    st.append([_fake(1, 0, verified=False)])  # appends start on a fresh line again
    rows = st.read()
    assert len(rows) == 4 and sp.from_row(rows[3])["verified"] is False


def test_new_run_refuses_a_folder_that_holds_a_run(tmp_path):
    plan = sp.make_plan("sweep", "paper", [], ["declare.n_dec=4,6"], 2, 0)
    sp.Store.create(tmp_path / "run", plan)
    with pytest.raises(CptError, match="--resume"):
        sp.Store.create(tmp_path / "run", plan)


@pytest.mark.parametrize("change, fragment", [
    ({"grid": ["declare.n_dec=4,8"]}, "holds a sweep of declare.n_dec=4,6"),
    ({"runs": 3}, "--runs 2"),
    ({"seed": 1}, "--seed 0"),
    ({"sets": ["declare.eps_t=4"]}, "another scenario (first difference: declare.eps_t"),
    ({"scenario": "flow_north"}, "another scenario"),
])
def test_resume_refuses_another_grid_or_scenario(tmp_path, change, fragment):
    args = {"scenario": "paper", "sets": [], "grid": ["declare.n_dec=4,6"], "runs": 2, "seed": 0}
    sw.open_run("sweep", tmp_path / "run", False, **args)
    with pytest.raises(CptError, match=fragment.replace("(", r"\(")) as e:
        sw.open_run("sweep", tmp_path / "run", True, **{**args, **change})
    assert "\n" not in str(e.value)


def test_resume_without_arguments_takes_the_stored_plan_and_skips_stored_missions(tmp_path):
    first = sw.open_run("sweep", tmp_path / "run", False, "paper", ["declare.eps_t=4"], ["declare.n_dec=4,6"], 2, 5)
    first.store.append([{**_fake(1, 0), "seed": first.plan.seeds[0]}])
    run = sw.open_run("sweep", tmp_path / "run", True, None, None, None, None, None)
    assert run.plan.seed == 5 and run.plan.base["declare"]["eps_t"] == 4.0
    assert run.done == {(1, 0)}
    assert [(c, i) for c, i, _ in run.pending] == [(0, 0), (0, 1), (1, 1)]


def test_a_row_from_another_run_is_refused(tmp_path):
    sw.open_run("sweep", tmp_path / "run", False, "paper", [], ["declare.n_dec=4,6"], 2, 0)
    sp.Store(tmp_path / "run").append([_fake(0, 0)])  # seed 100 is not mission 0's seed
    with pytest.raises(CptError, match="not part of this run"):
        sw.open_run("sweep", tmp_path / "run", True, None, None, None, None, None)


def test_objective_ranks_by_terms_in_order_and_none_last():
    obj = sw.parse_objective("max:success_rate,min:mean_error_m")
    cells = [{"success_rate": 0.9, "mean_error_m": 1.0}, {"success_rate": 1.0, "mean_error_m": 3.0},
             {"success_rate": 1.0, "mean_error_m": 2.0}, {"success_rate": None, "mean_error_m": None}]
    assert sw.best_cell(cells, obj) == 2
    assert sw.best_cell(cells, sw.parse_objective("min:mean_error_m")) == 0
    with pytest.raises(CptError, match="did you mean 'mean_error_m'"):
        sw.parse_objective("min:mean_eror_m")
    with pytest.raises(CptError, match="max:KEY or min:KEY"):
        sw.parse_objective("best:success_rate")


def test_guided_batches_are_at_most_50_and_shrink_at_the_end():
    assert sd.guided_batch(1000, 2) == 50
    assert sd.guided_batch(80, 2) == 10
    assert sd.guided_batch(3, 2) == 1


def test_json_progress_lines_carry_each_cells_completion():
    plan = sp.make_plan("sweep", "paper", [], ["declare.n_dec=4,6"], 3, 0)
    buf = io.StringIO()
    p = sd.TaskProgress(plan, {(1, 0)}, json_lines=True, stream=buf)
    p.update([_fake(0, 0), _fake(0, 1), _fake(1, 1)], "tcp://127.0.0.1:1")
    line = json.loads(buf.getvalue())
    assert (line["done"], line["total"]) == (4, 6) and line["eta_s"] is not None
    assert line["cells"] == [{"cell": 0, "params": {"declare.n_dec": 4}, "done": 2, "total": 3},
                             {"cell": 1, "params": {"declare.n_dec": 6}, "done": 2, "total": 3}]


def test_a_task_runs_the_same_mission_as_cpt_mission_and_checks_the_version():
    fast = ["sensors.fluorometer.rate=10", "home=[35,-5]"]  # a short mission
    plan = sp.make_plan("sweep", "paper", fast, ["declare.n_dec=4,6"], 1, 0)
    seed = plan.seeds[0]
    out = sd.run_task([(1, 0, seed)], {1: plan.cells[1].scenario}, sd.worker_cpt_version())
    (r,) = out["missions"]
    assert (r["cell"], r["index"]) == (1, 0) and r["wall_s"] > 0
    del r["cell"], r["index"], r["wall_s"]
    assert r == run_mission(load_scenario("paper", [*fast, "declare.n_dec=6"]), seed)
    with pytest.raises(sd.VersionMismatch, match="runs cpt .*, this client cpt 0.0.0-other"):
        sd.run_task([(1, 0, seed)], {1: plan.cells[1].scenario}, "0.0.0-other")


@pytest.fixture
def no_cluster(monkeypatch):
    """Bad input must be refused before any mission runs: starting a cluster fails the test."""
    def refuse(*a, **k):
        raise AssertionError("a cluster was started for invalid input")

    monkeypatch.setattr(sw, "connect", refuse)


@pytest.mark.parametrize("extra, fragment", [
    (["--grid", "declare.eps_t=2:10"], "START:STOP:STEP"),
    (["--grid", "declare.eps_tt=2,3"], "did you mean 'declare.eps_t'"),
    (["--grid", "declare.eps_t=0,3"], "out of range"),
    (["--grid", "declare.n_dec=4", "--runs", "0"], "--runs 0"),
    (["--grid", "declare.n_dec=4", "--seed", "-1"], "--seed"),
    (["--grid", "declare.n_dec=4", "--workers", "0"], "--workers 0"),
    (["--grid", "declare.n_dec=4", "--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "--workers sizes"),
    (["--grid", "declare.n_dec=4", "--objective", "max:succes_rate"], "did you mean 'success_rate'"),
    (["--grid", "declare.n_dec=4,6", "--heatmap", "declare.n_dec,declare.eps_t"], "needs two --grid keys"),
    (["--grid", "declare.n_dec=4,6", "--grid", "declare.eps_t=4,6", "--at", "declare.eps_t=5"], "axis of the heat map"),
    (["--grid", "declare.n_dec=4,6", "--grid", "declare.eps_t=4,6", "--grid", "flow.K=1,2", "--at", "flow.K=5"],
     "not one of the grid values 1, 2"),
    ([], "--grid KEY=VALUES is required"),
])
def test_sweep_bad_input_exits_2_with_one_line_before_any_mission(tmp_path, capsys, no_cluster, extra, fragment):
    args = ["sweep", "--runs", "2", "--out", str(tmp_path / "out")]
    assert cpt_main(args + extra) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists()  # nothing written either


def test_unwritable_out_is_refused_before_any_mission(tmp_path, capsys, no_cluster):
    (tmp_path / "afile").write_text("x")
    for out in (tmp_path / "afile", tmp_path / "afile" / "sub"):
        assert cpt_main(["sweep", "--grid", "declare.n_dec=4", "--runs", "2", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"--out {out}" in err and len(err.strip().splitlines()) == 1, err
    assert cpt_main(["montecarlo", "--runs", "2", "--out", str(tmp_path / "afile")]) == 2
    assert "--out" in capsys.readouterr().err


def test_resume_of_another_grid_or_no_run_exits_2(tmp_path, capsys, no_cluster):
    sw.open_run("sweep", tmp_path / "run", False, "paper", [], ["declare.n_dec=4,6"], 2, 0)
    assert cpt_main(["sweep", "--resume", str(tmp_path / "run"), "--grid", "declare.eps_t=4,6"]) == 2
    assert "holds a sweep of declare.n_dec=4,6" in capsys.readouterr().err
    assert cpt_main(["sweep", "--resume", str(tmp_path / "run"), "--set", "flow.K=2"]) == 2
    assert "another scenario" in capsys.readouterr().err
    assert cpt_main(["montecarlo", "--resume", str(tmp_path / "run")]) == 2
    assert "holds a cpt sweep run, not a montecarlo" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert cpt_main(["sweep", "--resume", str(tmp_path / "empty")]) == 2
    assert "no cpt run there" in capsys.readouterr().err
    assert cpt_main(["sweep", "--grid", "declare.n_dec=4", "--runs", "2", "--out", str(tmp_path / "run")]) == 2
    assert "already holds a cpt run" in capsys.readouterr().err


def test_outputs_of_a_sweep_from_stored_rows(tmp_path):
    """sweep.csv: grid keys as given, then the summary.json keys; heat map; the best cell."""
    run = sw.open_run("sweep", tmp_path / "run", False, "paper", [], ["declare.eps_t=4,6", "declare.n_dec=4,6"], 2, 0)
    seeds = run.plan.seeds
    results = []
    for c in run.plan.cells:
        for i in range(2):
            r = _fake(c.index, i, declared=(20.0 + c.index + 0.5, 0.0))
            r["seed"], r["error_m"] = seeds[i], c.index + 0.5
            results.append(r)
    run.store.append(results)
    doc = sw.write_sweep_outputs(run.store.out, run.plan, run.store.read(), sw.parse_objective(sp.DEFAULT_OBJECTIVE))
    assert doc["best"]["params"] == {"declare.eps_t": 4, "declare.n_dec": 4}  # lowest error, all succeed
    header = (tmp_path / "run" / "sweep.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["declare.eps_t", "declare.n_dec"]
    assert {"runs", "success", "success_rate", "mean_error_m", "mean_t_d_s", "wall_s"} <= set(header[2:])
    tidy = (tmp_path / "run" / "missions.csv").read_text().splitlines()
    assert tidy[0].startswith("cell,declare.eps_t,declare.n_dec,index,seed,outcome") and len(tidy) == 9
    assert (tmp_path / "run" / "heatmap.png").stat().st_size > 5000


def test_a_new_run_that_never_reached_a_cluster_leaves_no_folder(tmp_path, monkeypatch):
    """So the same command can simply be run again (no "already holds a cpt run")."""
    def unreachable(*a, **k):
        raise CptError("--scheduler tcp://127.0.0.1:1: cannot reach a Dask scheduler there")

    monkeypatch.setattr(sw, "connect", unreachable)
    run = sw.open_run("sweep", tmp_path / "new", False, "paper", [], ["declare.n_dec=4"], 1, 0)
    with pytest.raises(CptError, match="cannot reach"):
        sw.execute_run(run, "tcp://127.0.0.1:1", 1)
    assert not (tmp_path / "new").exists()
    kept = sw.open_run("sweep", tmp_path / "old", False, "paper", [], ["declare.n_dec=4"], 2, 0)
    kept.store.append([{**_fake(0, 0), "seed": kept.plan.seeds[0]}])
    resumed = sw.open_run("sweep", tmp_path / "old", True, None, None, None, None, None)
    with pytest.raises(CptError):
        sw.execute_run(resumed, "tcp://127.0.0.1:1", 1)
    assert (tmp_path / "old" / "store" / "missions.csv").exists()  # a run with stored missions is never removed
