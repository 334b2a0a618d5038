"""Infotaxis: the detection models, Bayes' update with "not found here" and tempering, the move is the
brute-force entropy minimiser over moves without "stay", the declaration rule, and in the world of
its own model it finds the source, declares it and goes home."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import k0

from cpt_behaviors.core.declare_source import DeclareSourceParams
from cpt_peers.core.encounter import EncounterParams, detection_probability, model_constants
from cpt_peers.core.infotaxis import Infotaxis, InfotaxisParams
from cpt_peers.core.infotaxis_core import InfotaxisCore
from cpt_peers.core.kernels import log_k0

FLOW = (2.0, 0.0)
VERGASSOLA = EncounterParams(model="vergassola")


def _vergassola_h(p: EncounterParams, x, y, sx, sy, u, v, dt):
    """h(r | r0) straight from the paper's formula with scipy's K0 (no log space, no kernels)."""
    speed = math.hypot(u, v)
    lam = math.sqrt(p.diffusivity * p.lifetime / (1 + speed**2 * p.lifetime / (4 * p.diffusivity)))
    rho = np.maximum(np.hypot(x - sx, y - sy), p.searcher_size)
    down = ((x - sx) * u + (y - sy) * v) / speed
    rate = p.rate / math.log(lam / p.searcher_size) * np.exp(speed * down / (2 * p.diffusivity)) * k0(rho / lam)
    return p.p_false + (1 - p.p_false) * (1 - np.exp(-rate * dt))


def _calibrated_h(p: EncounterParams, x, y, sx, sy, u, v, spread=0.0):
    """The calibrated model written out: np.interp of the profiles, the Gaussian across the flow."""
    speed = math.hypot(u, v)
    a = ((x - sx) * u + (y - sy) * v) / speed
    c = ((y - sy) * u - (x - sx) * v) / speed
    peak = np.interp(a, p.hit_along, p.hit_peak)
    sig = np.interp(a, p.hit_along, p.hit_width)
    s2 = p.source_spread**2 + spread**2
    se2 = sig**2 + s2
    edge = np.where(a < 0, np.exp(-a**2 / (2 * (p.hit_upflow**2 + s2))), 1.0)
    return p.p_false + (1 - p.p_false) * edge * peak * np.sqrt(sig**2 / se2) * np.exp(-c**2 / (2 * se2))


def _entropy(q):
    q = q[q > 0]
    return float(-(q * np.log(q)).sum())


def test_log_k0_matches_scipy():
    x = np.concatenate([np.geomspace(1e-3, 2.0, 300), np.linspace(2.0, 80.0, 300)])
    ours = np.array([math.exp(log_k0(v)) for v in x])
    assert np.max(np.abs(ours / k0(x) - 1.0)) < 2e-6


def test_the_vergassola_option_is_vergassolas_formula():
    sx, sy = np.meshgrid(np.linspace(0, 100, 41), np.linspace(-50, 50, 41))
    ours = detection_probability(VERGASSOLA, 60.0, 3.0, sx.ravel(), sy.ravel(), *FLOW, 0.8)
    ref = _vergassola_h(VERGASSOLA, 60.0, 3.0, sx.ravel(), sy.ravel(), *FLOW, 0.8)
    assert np.allclose(ours, ref, rtol=1e-5, atol=1e-12)
    # down-flow of a source the searcher meets odor, up-flow hardly: the model's advection
    at = lambda dx: detection_probability(VERGASSOLA, 30.0 + dx, 0.0, np.array([30.0]), np.array([0.0]), *FLOW, 0.8)[0]  # noqa: E731
    assert at(5.0) > 10 * at(-5.0) and at(5.0) > at(20.0) > at(60.0) > VERGASSOLA.p_false


@pytest.mark.parametrize("flow", [(2.0, 0.0), (0.0, 2.0), (-1.2, 0.9)])
@pytest.mark.parametrize("spread", [0.0, 0.72])
def test_the_calibrated_model_is_its_profiles_in_the_flows_frame(flow, spread):
    p = EncounterParams()
    assert p.model == "calibrated"
    rng = np.random.default_rng(1)
    sx, sy = rng.uniform(-60, 60, 500), rng.uniform(-60, 60, 500)
    ours = detection_probability(p, 3.0, -2.0, sx, sy, *flow, 0.8, spread)
    assert np.allclose(ours, _calibrated_h(p, 3.0, -2.0, sx, sy, *flow, spread), rtol=1e-12, atol=1e-15)


def test_the_calibrated_model_is_the_narrow_ribbon_the_simulator_measures():
    """The issue's numbers: near the source the simulator detects ~0.73 of the samples on the axis and
    none 2.5 m across or up-flow; the fitted Vergassola cone says 0.41 and 0.22 there
    (``src/cpt_experiments/test/test_peer_model.py`` measures the simulator itself)."""
    p = EncounterParams()
    h = lambda m, a, c: detection_probability(m, a, c, np.zeros(1), np.zeros(1), *FLOW, 0.8)[0]  # noqa: E731
    assert h(p, 0.5, 0.0) > 0.65 and h(p, 1.0, 0.0) > 0.5
    assert h(p, 0.0, 2.5) < 0.002 and h(p, 1.0, 2.5) < 0.002 and h(p, -2.5, 0.0) < 0.002
    assert h(p, 40.0, 0.0) == pytest.approx(0.13, abs=0.01)  # the far field, as the plume
    assert h(VERGASSOLA, 0.0, 0.0) < 0.45 and h(VERGASSOLA, 0.0, 2.5) > 0.2  # the cone the issue faults


def test_no_flow_measured_yet_gives_a_model_without_a_frame():
    for p in (EncounterParams(), VERGASSOLA):
        m = model_constants(p, math.nan, math.nan, 0.8)
        assert np.all(np.isfinite(m))
        h = detection_probability(p, 0.0, 0.0, np.array([3.0, 0.0, -3.0]), np.array([0.0, 3.0, 0.0]), math.nan,
                                  math.nan, 0.8)
        assert np.allclose(h, h[0]) and h[0] > p.p_false  # isotropic


def test_bayes_update_rules_out_the_searchers_cell_and_tempers_the_evidence():
    rng = np.random.default_rng(4)
    prior, lik = rng.uniform(0.1, 1.0, 50), rng.uniform(0.05, 0.95, 50)
    for w, pf in ((1.0, 1.0), (0.3, 1.0), (0.3, 0.25), (1.0, 0.0)):
        core = InfotaxisCore(prior, evidence_weight=w, p_find=pf)
        assert core.observe(lik, 7)
        ref = prior / prior.sum() * lik**w
        ref[7] *= 1.0 - pf
        assert np.allclose(core.p, ref / ref.sum(), rtol=1e-12)
    core = InfotaxisCore(prior)
    assert not core.observe(np.zeros(50), 3) and np.allclose(core.p, prior / prior.sum())  # impossible: unchanged


def _core(**kw) -> Infotaxis:
    core = Infotaxis(InfotaxisParams(x_min=0.0, x_max=60.0, y_min=-20.0, y_max=20.0, cell=2.0, **kw))
    core._flow.update(0.0, *FLOW)
    return core


def test_not_found_here_each_sample_rules_out_the_vehicles_cell():
    """OTTO's update: a sample at r says the source is not in r's cell (today's code never did)."""
    core = _core(find_probability=1.0)
    core.observe(41.3, 0.7, True)
    assert core.posterior.ravel()[core.cell_of(41.3, 0.7)] == 0.0
    assert core.posterior.ravel()[core.cell_of(37.0, 0.7)] > 0.0
    soft = _core(find_probability=0.25, evidence_weight=1.0)
    before = soft.core.p.copy()
    soft.observe(41.3, 0.7, False)
    i, j = soft.cell_of(41.3, 0.7), soft.cell_of(5.0, 15.0)
    h = detection_probability(soft.params.encounter, 41.3, 0.7, soft.cx, soft.cy, *FLOW, soft.params.sample_period,
                              soft._spread)
    assert soft.core.p[i] / soft.core.p[j] == pytest.approx(0.75 * before[i] * (1 - h[i]) / (before[j] * (1 - h[j])))


def _brute_force_delta_s(core: Infotaxis, cands):
    """Vergassola's ΔS by explicit (tempered) Bayes updates of the whole posterior for each outcome."""
    P = core.posterior.ravel().copy()
    S, w, pf = _entropy(P), core.params.evidence_weight, core.params.find_probability
    out = []
    for cx, cy in cands:
        h = detection_probability(core.params.encounter, cx, cy, core.cx, core.cy, *FLOW, core.params.sample_period,
                                  core._spread)
        if core.params.encounter.model == "vergassola":
            assert np.allclose(h, _vergassola_h(core.params.encounter, cx, cy, core.cx, core.cy, *FLOW,
                                                core.params.sample_period), rtol=1e-5)
        else:
            assert np.allclose(h, _calibrated_h(core.params.encounter, cx, cy, core.cx, core.cy, *FLOW, core._spread))
        j = core.cell_of(cx, cy)
        pj = pf * P[j] if j >= 0 else 0.0
        q = P.copy()
        if j >= 0:
            q[j] *= 1 - pf
        q /= q.sum()
        expected = 0.0
        for lik in (h, 1 - h):
            rho = float((q * lik).sum())
            post = q * lik**w
            expected += rho * _entropy(post / post.sum())
        out.append((1 - pj) * expected - S)
    return np.array(out)


@pytest.mark.parametrize("history", [
    [((40.0, 0.0), True)],
    [((40.0, 0.0), True), ((42.0, 2.0), False), ((44.0, 0.0), False), ((40.0, -2.0), True)],
    [((20.0, 10.0), False), ((22.0, 10.0), False), ((24.0, 8.0), False)],
])
@pytest.mark.parametrize("kw", [{}, {"find_probability": 1.0, "evidence_weight": 1.0}, {"encounter": VERGASSOLA},
                                {"evidence_weight": 0.3, "find_probability": 0.5}])
def test_the_chosen_move_is_the_brute_force_entropy_minimiser_and_never_stay(history, kw):
    core = _core(**kw)
    for (x, y), hit in history:
        core.observe(x, y, hit)
    x, y = history[-1][0][0] + 0.7, history[-1][0][1] + 0.3
    cands = core.candidates(x, y)
    assert len(cands) == 8 and all(math.hypot(cx - x, cy - y) == pytest.approx(2.0) for cx, cy in cands)
    brute = _brute_force_delta_s(core, cands)
    assert np.allclose(core.entropy_changes(cands), brute, rtol=1e-4, atol=1e-9)
    assert core.choose(x, y) == cands[int(np.argmin(brute))]


def test_the_vehicle_never_stays_put_while_searching(vehicle_cls):
    """Neither Vergassola's nor OTTO's searcher has a "stay" move (today's code stayed in 27 % of
    its decisions): every search command moves at the search speed."""
    core = _core(declare_samples=100000)
    v = vehicle_cls(40.0, 0.0)
    rng = np.random.default_rng(0)
    for k in range(3000):
        cmd = core.step(v.sense(0.1 * k, FLOW, 1e9 if rng.uniform() < 0.3 else 0.0))
        assert core.phase == "search" and cmd.active and cmd.speed == core.params.speed, (k, cmd)
        v.apply(cmd, 0.1)


def test_after_a_hit_the_searcher_moves_up_flow_or_across_never_down_flow():
    """Vergassola's searcher, after a hit, goes against the wind (the source must be up-flow)."""
    for kw in ({}, {"encounter": VERGASSOLA}):
        core = _core(**kw)
        core.observe(40.0, 0.0, True)
        gx, gy = core.choose(40.0, 0.0)
        assert gx - 40.0 <= 1e-9, (kw, gx, gy)


def test_declares_the_posterior_mean_once_its_spread_held_for_declare_samples(vehicle_cls):
    """GrGSL's rule: sqrt(Σ P |r - r̄|²) <= declare_std for declare_samples samples in a row, then the
    posterior mean is declared (and never before)."""
    core = _core(declare_std=3.0, declare_samples=4)
    v = vehicle_cls(40.0, 0.0)
    run, seen = 0, []
    for k in range(3000):
        n0 = core.n_observations
        cmd = core.step(v.sense(0.1 * k, FLOW, 1e9))  # a hit every sample: the posterior narrows
        if core.n_observations > n0:
            x, y, s = core.estimate()
            seen.append(s)
            run = run + 1 if s <= 3.0 else 0
            d = core.pop_declaration()
            if run >= 4:
                assert d is not None and (d.x, d.y) == pytest.approx((x, y)) and d.n_used == core.n_detections
                break
            assert d is None, (run, seen[-5:])
        v.apply(cmd, 0.1)
    else:
        pytest.fail(f"no declaration; spreads {seen[-5:]}")
    assert max(seen) > 3.0  # it did start wide


def test_in_its_models_world_infotaxis_finds_the_source_declares_and_goes_home(vehicle_cls):
    """Hits drawn from the detection model itself, source at (20, 0): the posterior concentrates
    there, the declaration is within 3 m and the vehicle returns home and reports it."""
    rng = np.random.default_rng(3)
    home = DeclareSourceParams(home_x=50.0, home_y=-10.0)
    core = _core(home=home)
    enc, dt = core.params.encounter, core.params.sample_period
    v = vehicle_cls(50.0, -10.0, yaw=math.pi / 2)
    t, held, decl, complete = 0.0, -math.inf, None, None
    while t < 1500.0:
        if t - held >= dt - 1e-9:  # a new fluorometer sample, held in between (as the simulator's)
            held = t
            h = detection_probability(enc, v.x, v.y, np.array([20.0]), np.array([0.0]), *FLOW, dt)[0]
            conc = 1e9 if rng.uniform() < h else 0.0
        cmd = core.step(v.sense(t, FLOW, conc))
        assert cmd.active and cmd.behavior == "infotaxis"
        decl = decl or core.pop_declaration()
        if (c := core.pop_mission_complete()) is not None:
            complete = c
            break
        v.apply(cmd, 0.1)
        t += 0.1
    assert decl is not None, "no declaration within 1500 s"
    assert math.hypot(decl.x - 20.0, decl.y) < 3.0, decl
    assert decl.method == "infotaxis" and decl.t < complete
    assert math.hypot(v.x - home.home_x, v.y - home.home_y) <= home.home_radius


@pytest.mark.parametrize("cls", ["infotaxis", "particle_filter"])
def test_model_strategy_params_refuse_an_empty_area_and_a_foreign_part(cls):
    """Both model-based strategies check their params alike (``encounter.check_model_params``)."""
    from cpt_peers.core.infotaxis import InfotaxisParams
    from cpt_peers.core.particle_filter import ParticleFilterParams
    from cpt_ros.fields import FieldError

    P = InfotaxisParams if cls == "infotaxis" else ParticleFilterParams
    with pytest.raises(FieldError, match="x_max"):
        P(x_min=10.0, x_max=10.0)
    with pytest.raises(FieldError, match="encounter"):
        P(encounter=object())
    with pytest.raises(FieldError, match="speed"):
        P(speed=-1.0)
    P()


def test_calibrated_profiles_are_checked():
    from cpt_ros.fields import FieldError

    with pytest.raises(FieldError, match="hit_peak"):
        EncounterParams(hit_peak=(0.5, 0.4))
    with pytest.raises(FieldError, match="hit_along"):
        EncounterParams(hit_along=(0.0, 2.0, 1.0), hit_peak=(0.5, 0.4, 0.3), hit_width=(0.1, 0.2, 0.3))
    with pytest.raises(FieldError, match="model"):
        EncounterParams(model="gaussian")
    with pytest.raises(FieldError, match="evidence_weight"):
        InfotaxisParams(evidence_weight=0.0)
