"""`cpt benchmark`: the benchmark.json layout, the paper row == `cpt montecarlo` on the same seeds,
and bad input refused in one line before any mission runs."""

from __future__ import annotations

import csv
import json
import math

import pytest

from cpt_bringup.cli.main import main as cpt_main
from cpt_experiments import benchmark as bm
from cpt_experiments import montecarlo as mc
from cpt_mission.scenario import load_scenario

CELL_KEYS = ["strategy", "scenario", "runs", "success_rate", "spurious", "over_time", "mean_error_m", "mean_t_d_s",
             "mean_t_mission_s", "mean_path_m", "arrival_radius_m", "arrival_rate", "never_arrived",
             "t_arrive_median_s", "t_arrive_p90_s", "t_arrive_p99_s"]


def test_benchmark_json_has_the_fixed_cell_layout_and_a_file_scenario_is_named_by_its_stem(tmp_path, capsys):
    custom = tmp_path / "north_short.yaml"
    custom.write_text("flow: {mean: [0.0, 2.0]}\nsource: [50.0, 20.0]\nhome: [80.0, 40.0]\n")
    out = tmp_path / "bm"
    rc = cpt_main(["benchmark", "--strategies", "paper,particle_filter", "--scenarios", "paper", str(custom),
                   "--runs", "2", "--seed", "5", "--workers", "1", "--set", "t_max=60", "--out", str(out)])
    assert rc == 0
    doc = json.loads((out / "benchmark.json").read_text())
    assert [list(c) for c in doc["cells"]] == [CELL_KEYS] * 4
    assert [(c["strategy"], c["scenario"]) for c in doc["cells"]] == [
        ("paper", "paper"), ("particle_filter", "paper"), ("paper", "north_short"), ("particle_filter", "north_short")]
    assert all(c["runs"] == 2 for c in doc["cells"])
    assert doc["seed"] == 5 and doc["runs"] == 2
    rows = list(csv.DictReader(open(out / "benchmark.csv")))
    assert len(rows) == 8 and {r["scenario"] for r in rows} == {"paper", "north_short"}
    # the same mission seeds in every cell
    by_cell: dict[tuple[str, str], list[str]] = {}
    for r in rows:
        by_cell.setdefault((r["strategy"], r["scenario"]), []).append(r["seed"])
    assert len(by_cell) == 4 and len({tuple(v) for v in by_cell.values()}) == 1
    assert (out / "benchmark.png").stat().st_size > 0
    assert "| particle_filter |" in (out / "benchmark.md").read_text()
    assert "| paper |" in capsys.readouterr().out


def test_paper_row_equals_montecarlo_on_the_same_seeds(tmp_path, capsys):
    """Both through montecarlo.run_batch (in-process here: the test process may hold DDS threads that
    a forked worker would inherit); montecarlo's Dask executor gives the same rows (its own tests)."""
    assert cpt_main(["montecarlo", "--runs", "3", "--seed", "11", "--executor", "pool", "--workers", "1", "--json",
                     "--out", str(tmp_path / "mc")]) == 0
    assert cpt_main(["benchmark", "--strategies", "paper", "--runs", "3", "--seed", "11", "--workers", "1",
                     "--out", str(tmp_path / "bm")]) == 0
    capsys.readouterr()
    a = json.loads((tmp_path / "mc" / "summary.json").read_text())
    b = json.loads((tmp_path / "bm" / "cells" / "paper" / "paper" / "summary.json").read_text())
    for key in ("runs", "success", "spurious", "over_time", "success_rate", "mean_error_m", "mean_dx_m", "mean_dy_m",
                "within_2m", "within_2_5m", "within_5_10m", "mean_t_d_s", "mean_t_mission_s"):
        assert a[key] == b[key], key
    cell = json.loads((tmp_path / "bm" / "benchmark.json").read_text())["cells"][0]
    assert (cell["success_rate"], cell["mean_error_m"], cell["mean_t_d_s"]) == (
        a["success_rate"], a["mean_error_m"], a["mean_t_d_s"])
    m = list(csv.DictReader(open(tmp_path / "mc" / "missions.csv")))
    k = list(csv.DictReader(open(tmp_path / "bm" / "benchmark.csv")))
    for key in ("seed", "outcome", "declared_x", "declared_y", "t_d_s", "t_mission_s", "lcdp_count"):
        assert [r[key] for r in m] == [r[key] for r in k], key


@pytest.mark.parametrize("args, fragment", [
    (["--strategies", "paper,chemotaxis"], "unknown strategy 'chemotaxis'"),
    (["--strategies", ","], "--strategies"),
    (["--scenarios", "paper,nowhere"], "--scenarios nowhere"),
    (["--scenarios", "paper", "--set", "declare.eps_tt=3"], "declare.eps_t"),
    (["--set", "strategy=infotaxis"], "--strategies"),
    (["--runs", "0"], "--runs"),
    (["--arrival-radius", "-1"], "--arrival-radius"),
    (["--arrival-radius", "nan"], "--arrival-radius"),
    (["--arrival-radius", "3", "--set", "mission.arrival_radius=4"], "give the radius once"),
    (["--out", "/proc/cpt-benchmark"], "--out"),
])
def test_bad_input_is_one_line_and_exit_2_before_any_mission(args, fragment, tmp_path, capsys, monkeypatch):
    def no_missions(*_a, **_k):
        raise AssertionError("a mission ran before the input was checked")

    monkeypatch.setattr(mc, "run_batch", no_missions)
    extra = ([] if "--out" in args else ["--out", str(tmp_path / "bm")]) + ([] if "--runs" in args else ["--runs", "1"])
    assert cpt_main(["benchmark", *args, *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and len(err.splitlines()) == 1 and "Traceback" not in err, err


def test_unwritable_out_is_refused_before_any_mission(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(mc, "run_batch", lambda *a, **k: pytest.fail("a mission ran"))
    blocker = tmp_path / "taken"
    blocker.write_text("a file, not a folder")
    assert cpt_main(["benchmark", "--runs", "1", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "writable" in err and len(err.strip().splitlines()) == 1


def test_cell_summary_counts_paths_over_successes_and_divides_by_the_straight_line():
    sc = load_scenario("paper")  # home (80, -30), source (20, 0)
    rs = [{"outcome": "success", "declared": [21, 0], "error_m": 1.0, "dx_m": 1.0, "dy_m": 0.0, "downflow_m": 1.0,
           "t_d_s": 10.0, "t_mission_s": 50.0, "path_m": 100.0},
          {"outcome": "spurious", "declared": [60, 0], "error_m": 40.0, "dx_m": 40.0, "dy_m": 0.0,
           "downflow_m": 40.0, "t_d_s": None, "t_mission_s": 60.0, "path_m": 20.0},
          {"outcome": "over_time", "declared": None, "error_m": None, "dx_m": None, "dy_m": None, "downflow_m": None,
           "t_d_s": None, "t_mission_s": None, "path_m": 900.0}]
    s = bm.cell_summary("x", "y", sc, rs, 0.0)
    assert s["mean_path_m"] == 100.0
    assert s["mean_path_ratio"] == pytest.approx(100.0 / 67.0820393)
    assert s["spurious"] == 1 and s["over_time"] == 1
    lo, hi = s["spurious_ci95"]
    assert lo < 1 / 3 < hi


def _r(outcome, t_arrive=None, t_within=None, lcdp_near=0, downflow=None, no_contact=50.0, search=100.0):
    declared = outcome in ("success", "spurious")
    return {"outcome": outcome, "declared": [21, 0] if declared else None, "error_m": 1.0 if declared else None,
            "dx_m": 1.0 if declared else None, "dy_m": 0.0 if declared else None, "downflow_m": downflow,
            "t_d_s": 10.0 if declared else None, "t_mission_s": 50.0, "path_m": 100.0, "t_arrive_s": t_arrive,
            "t_within_s": t_within, "lcdp_near": lcdp_near, "t_no_contact_s": no_contact, "t_search_s": search,
            "method": "siz_t"}


def test_quantiles_count_a_mission_that_never_arrived_as_later_than_t_max():
    xs = [10.0, 20.0, 30.0, math.inf]
    assert bm.quantile(xs, 0.5) == pytest.approx(25.0)
    assert bm.quantile(xs, 0.9) is None  # between 30 s and "never": beyond T_max
    assert bm.quantile([1.0] * 100 + [math.inf], 0.99) == 1.0 and bm.quantile([], 0.5) is None


def test_cell_summary_scores_both_rules_and_the_causes_of_every_failure():
    sc = load_scenario("paper", ["strategy=surge_cast"])
    rs = [_r("success", 100.0, 50.0, lcdp_near=20), _r("success", None, 60.0, lcdp_near=10),
          _r("spurious", None, None, downflow=30.0), _r("over_time", 300.0, 80.0, lcdp_near=25),
          _r("over_time", None, 90.0, lcdp_near=15), _r("over_time", None, None, no_contact=90.0)]
    s = bm.cell_summary("surge_cast", "paper", sc, rs, 0.0)
    assert (s["arrived"], s["arrival_rate"], s["never_arrived"]) == (2, 2 / 6, 4 / 6)
    assert s["t_arrive_median_s"] is None and s["arrival_radius_m"] == 2.0
    assert s["causes"] == {"spurious": 1, "never_near": 1, "near_undeclared": 2, "aborted": 0}
    assert s["mean_spurious_downflow_m"] == 30.0 and s["lcdp_near_median_undeclared"] == 20.0
    assert s["no_contact_share"] == pytest.approx(340.0 / 600.0)
    assert s["declared_by"] == "siz_t 6 m / 6" or s["declared_by"].startswith(("siz_t", "refined", "joe2005"))


def test_the_tables_show_both_rules_and_say_why_each_peer_below_the_paper_loses():
    paper = bm.cell_summary("paper", "paper", load_scenario("paper"), [_r("success", 50.0, 20.0)] * 4, 0.0)
    peer = bm.cell_summary("surge_spiral", "paper", load_scenario("paper", ["strategy=surge_spiral"]),
                           [_r("success", 50.0, 20.0)] + [_r("over_time", None, 90.0, lcdp_near=24)] * 3, 0.0)
    good = bm.cell_summary("surge_cast", "paper", load_scenario("paper", ["strategy=surge_cast"]),
                           [_r("success", 50.0, 20.0)] * 4, 0.0)
    text = bm.markdown_table([paper, peer, good])
    assert "arrived [95 % CI]" in text and "never arrived" in text and "median / 90th / 99th" in text
    why = text.split("Why a strategy below")[1]
    assert "| surge_spiral | 3 of 4 |" in why and "surge_cast |" not in why, "only the peers below the paper"
    sentence, fine = bm.why_sentences([paper, peer, good])
    assert fine == "**surge_cast** (4 of 4 successes against the paper's 4) is not below the paper's strategy here."
    assert sentence.startswith("**surge_spiral** (1 of 4 successes against the paper's 4)")
    assert "3 of its 3 failures came within 10 m of the source" in sentence and "median of 24 LCDPs" in sentence


def test_arrival_radius_is_the_references_radius_in_every_cell(tmp_path, capsys):
    out = tmp_path / "bm"
    assert cpt_main(["benchmark", "--strategies", "paper,surge_cast", "--runs", "1", "--seed", "5", "--workers", "1",
                     "--arrival-radius", "10", "--set", "t_max=200", "--out", str(out)]) == 0
    capsys.readouterr()
    doc = json.loads((out / "benchmark.json").read_text())
    assert [c["arrival_radius_m"] for c in doc["cells"]] == [10.0, 10.0] and doc["arrival_radius"] == [10.0]
    rows = list(csv.DictReader(open(out / "benchmark.csv")))
    for r in rows:  # within 10 m = the T_D start radius: arrival is the first time within the success radius
        assert r["t_arrive_s"] == r["t_within_s"]
