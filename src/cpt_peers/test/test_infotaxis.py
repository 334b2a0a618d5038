"""Infotaxis: its move is the brute-force entropy minimiser, and in the world of its own model it
finds the source, declares it and goes home."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import k0

from cpt_behaviors.core.declare_source import DeclareSourceParams
from cpt_peers.core.encounter import EncounterParams, detection_probability
from cpt_peers.core.infotaxis import Infotaxis, InfotaxisParams
from cpt_peers.core.kernels import log_k0

FLOW = (2.0, 0.0)


def _vergassola_h(p: EncounterParams, x, y, sx, sy, u, v, dt):
    """h(r | r0) straight from the paper's formula with scipy's K0 (no log space, no kernels)."""
    speed = math.hypot(u, v)
    lam = math.sqrt(p.diffusivity * p.lifetime / (1 + speed**2 * p.lifetime / (4 * p.diffusivity)))
    rho = np.maximum(np.hypot(x - sx, y - sy), p.searcher_size)
    down = ((x - sx) * u + (y - sy) * v) / speed
    rate = p.rate / math.log(lam / p.searcher_size) * np.exp(speed * down / (2 * p.diffusivity)) * k0(rho / lam)
    return p.p_false + (1 - p.p_false) * (1 - np.exp(-rate * dt))


def _entropy(q):
    q = q[q > 0]
    return float(-(q * np.log(q)).sum())


def _brute_force_delta_s(core: Infotaxis, cands):
    """Vergassola's ΔS by explicit Bayes updates of the whole posterior for each outcome."""
    P = core.posterior.ravel().copy()
    S = _entropy(P)
    out = []
    for cx, cy in cands:
        h = _vergassola_h(core.params.encounter, cx, cy, core.cx, core.cy, *core._flow_uv(), core.params.sample_period)
        j = core.cell_of(cx, cy)
        pj = P[j] if j >= 0 else 0.0
        q = P.copy()
        if j >= 0:
            q[j] = 0.0
        q /= q.sum()
        rho1 = float((q * h).sum())
        post1, post0 = q * h / rho1, q * (1 - h) / (1 - rho1)
        out.append(pj * (-S) + (1 - pj) * ((1 - rho1) * (_entropy(post0) - S) + rho1 * (_entropy(post1) - S)))
    return np.array(out)


def test_log_k0_matches_scipy():
    x = np.concatenate([np.geomspace(1e-3, 2.0, 300), np.linspace(2.0, 80.0, 300)])
    ours = np.array([math.exp(log_k0(v)) for v in x])
    assert np.max(np.abs(ours / k0(x) - 1.0)) < 2e-6


def test_detection_probability_is_vergassolas_formula():
    p = EncounterParams()
    sx, sy = np.meshgrid(np.linspace(0, 100, 41), np.linspace(-50, 50, 41))
    ours = detection_probability(p, 60.0, 3.0, sx.ravel(), sy.ravel(), *FLOW, 0.8)
    ref = _vergassola_h(p, 60.0, 3.0, sx.ravel(), sy.ravel(), *FLOW, 0.8)
    assert np.allclose(ours, ref, rtol=1e-5, atol=1e-12)
    # down-flow of a source the searcher meets odor, up-flow hardly: the model's advection
    at = lambda dx: detection_probability(p, 30.0 + dx, 0.0, np.array([30.0]), np.array([0.0]), *FLOW, 0.8)[0]  # noqa: E731
    assert at(5.0) > 10 * at(-5.0) and at(5.0) > at(20.0) > at(60.0) > p.p_false


def _core(**kw) -> Infotaxis:
    core = Infotaxis(InfotaxisParams(x_min=0.0, x_max=60.0, y_min=-20.0, y_max=20.0, cell=2.0, **kw))
    core._flow.update(0.0, *FLOW)
    core._flow_uv = lambda: (core._flow.u, core._flow.v)
    return core


@pytest.mark.parametrize("history", [
    [((40.0, 0.0), True)],
    [((40.0, 0.0), True), ((42.0, 2.0), False), ((44.0, 0.0), False), ((40.0, -2.0), True)],
    [((20.0, 10.0), False), ((22.0, 10.0), False), ((24.0, 8.0), False)],
])
def test_the_chosen_move_is_the_brute_force_entropy_minimiser(history):
    core = _core()
    for (x, y), hit in history:
        core.observe(x, y, hit)
    x, y = history[-1][0][0] + 0.7, history[-1][0][1] + 0.3
    cands = core.candidates(x, y)
    assert len(cands) == 9  # 8 neighbours and staying
    brute = _brute_force_delta_s(core, cands)
    assert np.allclose(core.entropy_changes(cands), brute, rtol=1e-4, atol=1e-9)
    assert core.choose(x, y) == cands[int(np.argmin(brute))]


def test_after_a_hit_the_searcher_moves_up_flow_or_across_never_down_flow():
    """Vergassola's searcher, after a hit, goes against the wind (the source must be up-flow)."""
    core = _core()
    core.observe(40.0, 0.0, True)
    gx, gy = core.choose(40.0, 0.0)
    assert gx - 40.0 <= 1e-9, (gx, gy)


def test_in_its_models_world_infotaxis_finds_the_source_declares_and_goes_home(vehicle_cls):
    """Hits drawn from the encounter model itself, source at (20, 0): the posterior concentrates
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
