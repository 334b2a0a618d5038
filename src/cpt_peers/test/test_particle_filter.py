"""Particle filter: GSL's documented behaviour (generation along the wind history, the start at the
first detection, the N/4 degeneracy test, resampling that spawns, keeps and regenerates, the rms
convergence test), the tempered likelihood, the posterior on a known source, the declaration rule
and the steering; determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cpt_behaviors.core.declare_source import DeclareSourceParams
from cpt_peers.core.encounter import detection_probability, spread
from cpt_peers.core.particle_filter import MIN_SPREAD, ParticleFilter, ParticleFilterParams, systematic_resample

FLOW = (2.0, 0.0)
SOURCE = (30.0, 5.0)


def _pf(history: int = 30, flow=FLOW, **kw) -> ParticleFilter:
    """A filter whose wind history holds ``history`` 1 s averages of ``flow`` (a callable of t or a pair)."""
    pf = ParticleFilter(ParticleFilterParams(**kw))
    f = flow if callable(flow) else (lambda t: flow)
    for k in range(10 * history + 1):
        pf.wind.update(0.1 * k, *f(0.1 * k))
    pf._flow.update(0.0, *FLOW)
    return pf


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


def test_gsl_generation_lies_along_the_wind_history_walked_back_up_flow():
    """GSL ``generateParticles``: from the vehicle, each older 1 s wind average steps back up-flow;
    a particle picks one of the points uniformly and is drawn around it, the spread growing with
    the stretch of history walked (the wind's deviations over it, normalised by the whole history)."""
    rng = np.random.default_rng(0)
    wobble = lambda t: (2.0, 0.6 * math.sin(2 * math.pi * t / 7.0) + 0.1 * rng.standard_normal())  # noqa: E731
    pf = _pf(flow=wobble, n_particles=20000)
    px, py, sx, sy = pf.wind.path(70.0, 0.0)
    assert px.shape[0] == 31 and (px[0], py[0], sx[0], sy[0]) == (70.0, 0.0, MIN_SPREAD, MIN_SPREAD)
    assert np.allclose(np.diff(px), -2.0, atol=0.05)  # ~2 m up-flow per 1 s average
    w = np.array(pf.wind.items)[::-1]
    dev = np.sqrt(np.cumsum((w - w.mean(axis=0)) ** 2, axis=0) / 30.0)
    assert np.allclose(sy[1:], np.maximum(dev[:, 1], MIN_SPREAD)) and np.all(np.diff(sy[1:]) >= 0)
    x, y = pf.generate(20000, 70.0, 0.0)
    k = np.rint((70.0 - x) / 2.0).astype(int)
    assert np.all((k >= 0) & (k <= 30))
    counts = np.bincount(k, minlength=31)
    assert counts.min() > 0.8 * 20000 / 31 and counts.max() < 1.2 * 20000 / 31  # uniform over the points
    far = k == 30
    assert np.std(y[far] - py[30]) == pytest.approx(sy[30], rel=0.15)


def test_the_filter_starts_at_the_first_detection_with_particles_along_the_wind_history():
    pf = _pf()
    pf.observe(60.0, 0.0, False)
    assert pf.w.size == 0 and pf.estimate()[2] == math.inf  # GSL waits for gas
    pf.observe(60.0, 0.0, True)
    assert pf.w.size == pf.params.n_particles and np.isclose(pf.w.sum(), 1.0)
    assert np.all(pf.x <= 60.0 + 1.0) and np.all(pf.x >= 0.0) and np.all(np.abs(pf.y) < 2.0)  # the up-flow line


def test_gsl_resamples_when_the_effective_sample_size_falls_below_a_quarter():
    pf = _pf(n_particles=1000)
    pf.observe(60.0, 0.0, True)
    n = pf.w.size
    for ess, resampled in ((0.3, False), (0.2, True)):
        pf.n_resamples = 0
        m = int(ess * n)  # m equal weights, the rest ~0: ESS = m
        pf.w = np.full(n, 1e-300)
        pf.w[:m] = 1.0
        pf.w /= pf.w.sum()
        pf.maybe_resample()
        assert (pf.n_resamples == 1) == resampled, ess


def test_gsl_resampling_spawns_heavy_particles_keeps_a_third_of_the_light_and_regenerates_the_rest():
    """GSL ``resample``: w > 1/N spawns min(5, ⌊wN⌋) children N(0, 1 m) around it, a lighter one
    survives with probability 1/3, and the wind history refills the set to N; equal weights.
    Today's filter only jittered copies."""
    n = 3000
    pf = _pf(n_particles=n, seed=3)
    pf._pos = (60.0, 0.0)
    pf.x = np.concatenate([np.full(10, 30.0), np.full(n - 10, 50.0)])
    pf.y = np.concatenate([np.full(10, 5.0), np.linspace(-40, 40, n - 10)])
    pf.w = np.concatenate([np.full(10, 0.05), np.full(n - 10, 0.5 / (n - 10))])  # 10 heavy: w N = 150
    pf.resample()
    assert pf.w.size >= n and np.allclose(pf.w, 1.0 / pf.w.size)
    near = np.hypot(pf.x - 30.0, pf.y - 5.0) < 4.0  # 1 m children, 4 sigma
    assert near.sum() == 10 * 5  # min(5, 150) each
    assert np.std(pf.x[near]) == pytest.approx(1.0, rel=0.3)
    light = np.isclose(pf.x, 50.0)
    assert light.sum() == pytest.approx((n - 10) / 3, rel=0.1)  # survivors, unmoved
    new = ~near & ~light
    assert new.sum() == pf.w.size - near.sum() - light.sum() and np.all(np.abs(pf.y[new]) < 2.0)
    assert np.all((pf.x[new] >= 0.0) & (pf.x[new] <= 61.0))  # along the wind history from (60, 0)


def test_jitter_resampling_is_the_systematic_option():
    pf = _pf(n_particles=500, resampling="jitter", jitter=0.0)
    pf.x, pf.y = np.arange(500.0) / 5, np.zeros(500)
    pf.w = np.zeros(500)
    pf.w[[3, 7]] = 0.5
    pf.resample()
    assert sorted(set(pf.x.tolist())) == [0.6, 1.4] and pf.x.size == 500


def test_gsl_convergence_is_the_rms_distance_from_the_mean():
    rng = np.random.default_rng(2)
    x, y = rng.normal(0, 3.0, 5000), rng.normal(0, 1.0, 5000)
    w = rng.uniform(0.5, 1.5, 5000)
    w /= w.sum()
    mx, my, rms, major = spread(w, x, y)
    assert rms == pytest.approx(math.sqrt(np.sum(w * ((x - mx) ** 2 + (y - my) ** 2))))
    assert major == pytest.approx(math.sqrt(np.sum(w * (x - mx) ** 2)), rel=0.02)
    for rule, value in (("gsl", rms), ("largest_axis", major)):
        pf = _pf(convergence=rule)
        pf.x, pf.y, pf.w = x, y, w
        assert pf.estimate() == pytest.approx((mx, my, value))


def test_each_sample_is_tempered_by_the_evidence_weight():
    for wt in (1.0, 0.3):
        pf = _pf(evidence_weight=wt)
        pf.observe(60.0, 0.0, True)
        w0, x, y = pf.w.copy(), pf.x.copy(), pf.y.copy()
        pf.observe(58.0, 0.5, False)
        h = detection_probability(pf.params.encounter, 58.0, 0.5, x, y, *FLOW, pf.params.sample_period)
        ref = w0 * (1 - h) ** wt
        assert pf.n_resamples == 0 and np.allclose(pf.w, ref / ref.sum(), rtol=1e-12)


def test_posterior_concentrates_on_the_known_source_from_synthetic_detections():
    rng = np.random.default_rng(1)
    pf = _pf()
    # a lawn-mower sweep down-flow of the source, then closer passes: the evidence a vehicle collects
    sweep = [(x, y) for x in np.arange(80.0, 14.0, -4.0) for y in np.arange(-15.0, 25.0, 2.0)]
    hits = _synthetic(pf, rng, sweep)
    assert hits > 20
    mx, my, rms = pf.estimate()
    assert math.hypot(mx - SOURCE[0], my - SOURCE[1]) < 2.0, (mx, my)
    assert rms < 3.5 and pf.n_resamples > 0


def test_misses_alone_never_make_a_declaration_and_the_filter_stays_out_of_the_way(vehicle_cls):
    pf = _pf()
    v = vehicle_cls(80.0, -30.0)
    for k in range(600):
        cmd = pf.step(v.sense(0.1 * k, FLOW, 0.0))
        assert not cmd.active, "active before the first detection: Find-Plume's turn"
    assert pf.pop_declaration() is None


def test_steers_to_the_estimate_declares_when_converged_and_goes_home(vehicle_cls):
    """Closed loop in the model's own world: hits drawn from the detection model (source at
    SOURCE); the layer heads for its estimate after the first hit, declares within 2 m once the
    convergence held ``declare_samples`` samples with ``min_detections`` hits, then drives home."""
    rng = np.random.default_rng(5)
    home = DeclareSourceParams(home_x=70.0, home_y=-10.0)
    pf = ParticleFilter(ParticleFilterParams(home=home, declare_samples=5, min_detections=10))
    p = pf.params
    v = vehicle_cls(60.0, 5.0, yaw=math.pi)  # in the plume, 30 m down-flow
    t, held, decl, complete, active, run = 0.0, -math.inf, None, None, 0, 0
    while t < 1500.0:
        if t - held >= p.sample_period - 1e-9:
            held = t
            h = detection_probability(p.encounter, v.x, v.y, np.array([SOURCE[0]]), np.array([SOURCE[1]]), *FLOW,
                                      p.sample_period)[0]
            conc = 1e9 if rng.uniform() < h else 0.0
        cmd = pf.step(v.sense(t, FLOW, conc))
        if pf._t_obs == t and not pf.home.declared:
            ok = pf.n_detections >= 10 and pf._estimate[2] <= p.declare_spread
            run = run + 1 if ok else 0
        if cmd.active and pf.phase == "to_estimate":
            mx, my, _ = pf._estimate
            assert cmd.heading == pytest.approx(math.atan2(my - v.y, mx - v.x)), "heads for the estimate"
            active += 1
        if (d := pf.pop_declaration()) is not None:
            decl = d
            assert run == 4  # the 5th sample in a row declares (its own was not counted above)
        if (c := pf.pop_mission_complete()) is not None:
            complete = c
            break
        if not cmd.active:  # Find-Plume's turn: a slow cross-flow sweep stands in for it
            cmd = type(cmd)("find_plume", True, math.pi / 2 if v.y < 15 else -math.pi / 2, 1.0)
        v.apply(cmd, 0.1)
        t += 0.1
    assert active > 0 and decl is not None, "no declaration within 1500 s"
    assert math.hypot(decl.x - SOURCE[0], decl.y - SOURCE[1]) < 2.0, decl
    assert decl.n_used >= p.min_detections and decl.method == "particle_filter"
    assert complete is not None and complete > decl.t
    assert math.hypot(v.x - home.home_x, v.y - home.home_y) <= home.home_radius


def test_systematic_resampling_draws_in_proportion_to_the_weights():
    w = np.array([0.5, 0.25, 0.0, 0.25])
    idx = systematic_resample(w, 0.3)
    assert np.bincount(idx, minlength=4).tolist() == [2, 1, 0, 1]


def test_same_seed_same_cloud_so_runner_and_node_agree():
    path = [(x, y) for x in np.arange(80.0, 14.0, -4.0) for y in np.arange(-15.0, 25.0, 2.0)]
    a, b, c = _pf(seed=7), _pf(seed=7), _pf(seed=8)
    for pf in (a, b, c):
        _synthetic(pf, np.random.default_rng(2), path)
    assert a.n_resamples > 0
    assert np.array_equal(a.x, b.x) and np.array_equal(a.w, b.w)
    assert not np.array_equal(a.x, c.x)
