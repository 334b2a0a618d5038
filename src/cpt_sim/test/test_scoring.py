"""Scoring follows the paper's definitions (success <= 10 m, spurious > 10 m, over_time, T_D, T_T)."""

import pytest

from cpt_sim.core.scoring import Scorer, ScoringParams

P = ScoringParams(source=(20.0, 0.0), success_radius=10.0, t_max=1000.0, t_hard=2000.0, flow_mean=(2.0, 0.0))


def test_success_is_within_ten_metres_inclusive_and_spurious_beyond():
    s = Scorer(P)
    s.declare(100.0, 30.0, 0.0)  # exactly 10 m
    assert s.result(6, 1)["outcome"] == "success"
    s = Scorer(P)
    s.declare(100.0, 30.0001, 0.0)
    r = s.result(6, 1)
    assert r["outcome"] == "spurious" and r["error_m"] == pytest.approx(10.0001)


def test_no_declaration_by_t_max_is_over_time_and_late_declarations_do_not_count():
    s = Scorer(P, t0=120.0)
    assert not s.finished(120.0 + 999.9)
    assert s.finished(120.0 + 1000.0)
    s.declare(120.0 + 1000.1, 20.0, 0.0)
    assert s.result(3, 2)["outcome"] == "over_time"


def test_t_d_runs_from_first_within_ten_metres_to_declaration_and_t_t_to_home():
    s = Scorer(P, t0=120.0)
    s.observe(130.0, 50.0, 0.0)   # 30 m away
    s.observe(150.0, 29.0, 0.0)   # 9 m: first within
    s.observe(160.0, 21.0, 0.0)
    s.declare(300.0, 23.0, 0.5)
    assert not s.finished(310.0)  # declared, returning home
    s.complete(400.0)
    r = s.result(8, 3)
    assert r["t_declare_s"] == pytest.approx(180.0)
    assert r["t_d_s"] == pytest.approx(150.0)
    assert r["t_mission_s"] == pytest.approx(280.0)
    assert r["dx_m"] == pytest.approx(3.0) and r["downflow_m"] == pytest.approx(3.0)
    assert s.finished(400.0)


def test_downflow_error_uses_the_flow_direction():
    s = Scorer(ScoringParams(source=(0.0, 0.0), flow_mean=(0.0, 2.0)))
    s.declare(10.0, 1.0, 2.5)
    assert s.result(6, 0)["downflow_m"] == pytest.approx(2.5)


def test_declaration_without_ever_being_near_has_no_t_d():
    s = Scorer(P)
    s.declare(50.0, 45.0, 0.0)
    r = s.result(6, 0)
    assert r["outcome"] == "spurious" and r["t_d_s"] is None


def test_the_references_rule_is_the_first_time_within_the_arrival_radius_by_t_max():
    """GSL checkSourceFound / OTTO: the vehicle itself reached the source; no declaration needed."""
    s = Scorer(P, t0=120.0)
    s.observe(130.0, 25.0, 0.0)   # 5 m: within 10 m, not within 2 m
    s.observe(140.0, 21.5, 0.0)   # 1.5 m: arrived
    s.observe(150.0, 20.0, 0.1)   # closer still, later
    r = s.result(0, 1)
    assert r["outcome"] == "over_time" and r["t_arrive_s"] == pytest.approx(20.0)
    assert r["t_within_s"] == pytest.approx(10.0) and r["min_distance_m"] == pytest.approx(0.1)
    late = Scorer(P, t0=120.0)
    late.observe(130.0, 40.0, 0.0)
    late.observe(120.0 + 1000.5, 20.0, 0.0)  # after T_max: neither arrived nor closer
    r = late.result(0, 1)
    assert r["t_arrive_s"] is None and r["min_distance_m"] == pytest.approx(20.0)
    wide = Scorer(ScoringParams(**{**P.__dict__, "arrival_radius": 6.0}), t0=120.0)
    wide.observe(130.0, 25.0, 0.0)
    assert wide.result(0, 1)["t_arrive_s"] == pytest.approx(10.0)
