"""Particle filter: the posterior concentrates on a known source from synthetic detections; the
declaration rule and the steering; resampling and determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cpt_behaviors.core.declare_source import DeclareSourceParams
from cpt_peers.core.encounter import detection_probability
from cpt_peers.core.particle_filter import ParticleFilter, ParticleFilterParams, systematic_resample

FLOW = (2.0, 0.0)
SOURCE = (30.0, 5.0)


def _synthetic(pf: ParticleFilter, rng, positions, repeats: int = 3) -> int:
    """Observe at each position ``repeats`` samples drawn from the model with the true SOURCE."""
    p = pf.params
    hits = 0
    for x, y in positions:
        h = detection_probability(p.encounter, x, y, np.array([SOURCE[0]]), np.array([SOURCE[1]]), *FLOW,
                                  p.sample_period)[0]
        for _ in range(repeats):
            hit = bool(rng.uniform() < h)
            hits += hit
            pf.observe(x, y, hit)
    return hits


def _pf(**kw) -> ParticleFilter:
    pf = ParticleFilter(ParticleFilterParams(**kw))
    pf._flow.update(0.0, *FLOW)
    return pf


def test_posterior_concentrates_on_the_known_source_from_synthetic_detections():
    rng = np.random.default_rng(1)
    pf = _pf()
    mx, my, spread0 = pf.estimate()
    assert spread0 > 25.0  # uniform over the area
    # a lawn-mower sweep down-flow of the source, then closer passes: the evidence a vehicle collects
    sweep = [(x, y) for x in np.arange(80.0, 14.0, -4.0) for y in np.arange(-15.0, 25.0, 2.0)]
    hits = _synthetic(pf, rng, sweep)
    assert hits > 20
    mx, my, spread = pf.estimate()
    assert math.hypot(mx - SOURCE[0], my - SOURCE[1]) < 3.0, (mx, my)  # the model's width scale is 3.1 m
    assert spread < 2.0 and pf.n_resamples > 0


def test_misses_alone_never_make_a_declaration_and_the_filter_stays_out_of_the_way(vehicle_cls):
    pf = _pf()
    v = vehicle_cls(80.0, -30.0)
    for k in range(600):
        cmd = pf.step(v.sense(0.1 * k, FLOW, 0.0))
        assert not cmd.active, "active before the first detection: Find-Plume's turn"
    assert pf.pop_declaration() is None


def test_steers_to_the_estimate_declares_when_the_spread_is_small_and_goes_home(vehicle_cls):
    """Closed loop in the model's own world: hits drawn from the encounter model (source at
    SOURCE); the layer heads for its estimate after the first hit, declares within 3 m once the
    cloud's spread is <= declare_spread, then drives home."""
    rng = np.random.default_rng(5)
    home = DeclareSourceParams(home_x=70.0, home_y=-10.0)
    pf = _pf(home=home)
    p = pf.params
    v = vehicle_cls(60.0, 5.0, yaw=math.pi)  # in the plume, 30 m down-flow
    t, held, decl, complete, active = 0.0, -math.inf, None, None, 0
    while t < 1500.0:
        if t - held >= p.sample_period - 1e-9:
            held = t
            h = detection_probability(p.encounter, v.x, v.y, np.array([SOURCE[0]]), np.array([SOURCE[1]]), *FLOW,
                                      p.sample_period)[0]
            conc = 1e9 if rng.uniform() < h else 0.0
        cmd = pf.step(v.sense(t, FLOW, conc))
        if cmd.active and pf.phase == "to_estimate":
            mx, my, _ = pf._estimate
            assert cmd.heading == pytest.approx(math.atan2(my - v.y, mx - v.x)), "heads for the estimate"
            active += 1
        decl = decl or pf.pop_declaration()
        if (c := pf.pop_mission_complete()) is not None:
            complete = c
            break
        if not cmd.active:  # Find-Plume's turn: a slow cross-flow sweep stands in for it
            cmd = type(cmd)("find_plume", True, math.pi / 2 if v.y < 15 else -math.pi / 2, 1.0)
        v.apply(cmd, 0.1)
        t += 0.1
    assert active > 0 and decl is not None, "no declaration within 1500 s"
    assert math.hypot(decl.x - SOURCE[0], decl.y - SOURCE[1]) < 3.0, decl
    assert decl.n_used >= p.min_detections and decl.method == "particle_filter"
    assert complete is not None and complete > decl.t
    assert math.hypot(v.x - home.home_x, v.y - home.home_y) <= home.home_radius


def test_systematic_resampling_draws_in_proportion_to_the_weights():
    w = np.array([0.5, 0.25, 0.0, 0.25])
    idx = systematic_resample(w, 0.3)
    assert np.bincount(idx, minlength=4).tolist() == [2, 1, 0, 1]


def test_same_seed_same_cloud_so_runner_and_node_agree():
    a, b = _pf(seed=7), _pf(seed=7)
    for pf in (a, b):
        _synthetic(pf, np.random.default_rng(2), [(50.0, 5.0), (48.0, 4.0), (46.0, 6.0)] * 10)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.w, b.w)
    c = _pf(seed=8)
    _synthetic(c, np.random.default_rng(2), [(50.0, 5.0), (48.0, 4.0), (46.0, 6.0)] * 10)
    assert not np.array_equal(a.x, c.x)
