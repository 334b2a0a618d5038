"""Filament plume: release/residence balance, direction, intermittency, dispersion, concentration."""

import math

import numpy as np
import pytest

from cpt_sim.core.params import FlowParams, PlumeParams, WorldParams
from cpt_sim.core.plume import concentration_brute
from cpt_sim.core.world import World


def _spun(params: WorldParams, seed: int) -> World:
    w = World(params, np.random.default_rng(seed))
    w.spin_up()
    return w


def _snapshots(w: World, seconds: float, every: float = 1.0):
    counts, xs, ys, r2s = [], [], [], []
    for _ in range(int(round(seconds / every))):
        w.advance(every)
        x, y, r2 = w.filaments()
        counts.append(x.size)
        xs.append(x.copy())
        ys.append(y.copy())
        r2s.append(r2.copy())
    return np.array(counts), np.concatenate(xs), np.concatenate(ys), np.concatenate(r2s)


def test_steady_filament_count_is_release_rate_times_mean_residence():
    w = _spun(WorldParams(), 1)
    before = w.stats()
    counts, *_ = _snapshots(w, 600.0)
    after = w.stats()
    residence = (after["mean_residence_s"] * after["removed"] - before["mean_residence_s"] * before["removed"]) / (
        after["removed"] - before["removed"])
    rate = WorldParams().plume.release_rate
    # Little's law on the mission window (±5 %: 600 s vs the ~40 s residence).
    assert counts.mean() == pytest.approx(rate * residence, rel=0.05)
    # Without meander the residence is the 80 m from the source to the down-flow edge at 2 m/s.
    w0 = _spun(WorldParams(flow=FlowParams(meander="none")), 2)
    counts0, *_ = _snapshots(w0, 300.0)
    assert counts0.mean() == pytest.approx(rate * 80.0 / 2.0, rel=0.05)


@pytest.mark.parametrize("mean,source", [((2.0, 0.0), (20.0, 0.0)), ((0.0, 2.0), (50.0, -30.0)),
                                         ((-1.5, -1.5), (85.0, 35.0))])
def test_mean_plume_position_follows_the_mean_flow_direction(mean, source):
    p = WorldParams(flow=FlowParams(mean=mean), plume=PlumeParams(source=source))
    _, xs, ys, _ = _snapshots(_spun(p, 7), 300.0)
    d = np.array([xs.mean() - source[0], ys.mean() - source[1]])
    m = np.array(mean)
    cosang = d @ m / (np.linalg.norm(d) * np.linalg.norm(m))
    assert math.degrees(math.acos(min(1.0, cosang))) < 15.0
    assert np.linalg.norm(d) > 15.0  # carried well away from the source


def test_intermittency_falls_with_crossflow_distance_and_is_low_on_the_axis():
    """Fraction of time C > 1e6 at probes 10–40 m down-flow of the source, sampled at 10 Hz."""
    w = _spun(WorldParams(), 4)
    offsets = np.array([0.0, 10.0, 20.0, 35.0])
    X, Y = np.meshgrid(np.arange(30.0, 61.0, 2.0), offsets)
    above = np.zeros(X.shape)
    n = 3000
    for _ in range(n):
        w.advance(0.1)
        above += w.concentration_at(X, Y) > 1e6
    frac = (above / n).mean(axis=1)
    assert frac[0] < 0.5                      # highly intermittent even on the axis (measured ~0.14)
    assert np.all(np.diff(frac) < 0)          # falls with cross-flow distance
    assert frac[-1] < 0.3 * frac[0]


def _spread_ratio(dt: float, dispersion_period: float, seed: int, rate: float = 50.0) -> float:
    """mean((y − y_s)² / age) / σ² over filaments in uniform flow: 1 for Brownian dispersion σ√t.

    At 50 filaments/s over 300 s ~15 000 independent paths: the ratio is known to ~1.2 % (1.8 % at 20/s)."""
    p = WorldParams(dt=dt, spin_up_s=60.0, flow=FlowParams(meander="none"),
                    plume=PlumeParams(release_rate=rate, dispersion_period=dispersion_period))
    _, _, ys, r2 = _snapshots(_spun(p, seed), 300.0, every=2.0)
    age = (r2 - p.plume.r0_sq) / p.plume.gamma
    ok = age > 2.0
    return float(np.mean((ys[ok] - p.plume.source[1]) ** 2 / age[ok]) / p.plume.sigma**2)


def test_halving_dt_leaves_the_crossflow_spread_unchanged():
    # increments every step in both runs (the strictest case); 20 filaments/s keeps it quick
    a = _spread_ratio(0.01, 0.01, 21, rate=20.0)
    b = _spread_ratio(0.005, 0.005, 22, rate=20.0)
    assert a == pytest.approx(1.0, abs=0.04)
    assert b == pytest.approx(a, rel=0.05)  # a √dt mistake would move it by 41 %


def test_coarse_dispersion_interval_leaves_the_spread_unchanged():
    a = _spread_ratio(0.01, 0.01, 31, rate=20.0)
    b = _spread_ratio(0.01, 0.1, 32)
    c = _spread_ratio(0.01, 1.0, 33)
    assert b == pytest.approx(a, rel=0.05)
    assert c == pytest.approx(a, rel=0.05)


@pytest.mark.parametrize("form", ["normalised", "original"])
def test_concentration_matches_the_brute_force_sum(form):
    p = WorldParams(plume=PlumeParams(concentration_form=form))
    w = _spun(p, 9)
    w.advance(5.0)
    fx, fy, r2 = (a.copy() for a in w.filaments())
    rng = np.random.default_rng(0)
    pick = rng.integers(0, fx.size, 300)
    near_x = fx[pick] + rng.normal(0, 0.3, 300)
    near_y = fy[pick] + rng.normal(0, 0.3, 300)
    gx, gy = np.meshgrid(np.linspace(0, 100, 41), np.linspace(-50, 50, 41))
    xs = np.concatenate([near_x, gx.ravel(), [fx[0]]])
    ys = np.concatenate([near_y, gy.ravel(), [fy[0]]])
    got = w.concentration_at(xs, ys)
    ref = concentration_brute(xs, ys, fx, fy, r2, p.plume.q, p.plume.exponent_scale)
    assert np.count_nonzero(ref) > 300
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=0.0)
    # the peak of a fresh filament is Q/((2π)^{3/2} R³)
    assert got[-1] >= p.plume.q / ((2 * np.pi) ** 1.5 * r2[0] ** 1.5)


def test_no_release_means_no_plume():
    w = _spun(WorldParams(plume=PlumeParams(release_rate=0.0), spin_up_s=10.0), 0)
    assert w.n_filaments == 0
    assert w.concentration_at([20.0], [0.0])[0] == 0.0


def test_velocity_reinterpolated_at_flow_updates_matches_every_step_interpolation():
    """Default (re-interpolate each filament's velocity when the grid changes, every 0.1 s) vs every
    step, same flow realisation: plume centroid, spread and count agree (residual = the two runs'
    independent Brownian parts, ~1 m)."""
    def series(advection_period):
        w = _spun(WorldParams(plume=PlumeParams(advection_period=advection_period)), 3)
        out = []
        for _ in range(300):
            w.advance(1.0)
            x, y, _ = w.filaments()
            out.append((x.mean(), y.mean(), y.std(), x.size))
        return np.array(out)
    a, b = series(0.01), series(None)
    rms = np.sqrt(np.mean((a - b) ** 2, axis=0))
    assert rms[0] < 2.5 and rms[1] < 2.5                      # centroid, m (measured 1.6, 0.8)
    assert abs(np.mean(a[:, 1] - b[:, 1])) < 0.6
    assert np.mean(b[:, 2]) == pytest.approx(np.mean(a[:, 2]), rel=0.05)
    assert np.mean(b[:, 3]) == pytest.approx(np.mean(a[:, 3]), rel=0.05)
    assert np.std(a[:, 1]) > 3.0                              # the shared meander moves the plume
