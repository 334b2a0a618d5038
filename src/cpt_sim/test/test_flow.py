"""Flow field (Farrell et al. 2002): corner noise statistics, mean flow, grid update interval."""

import math

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov

from cpt_sim.core.flow import noise_transition, run_flow_only, stationary_std
from cpt_sim.core.params import AreaParams, FlowParams

AREA = AreaParams()
CENTRE = (50.0, 0.0)


def test_large_meander_corner_std_is_the_reference_1_4_m_per_s():
    f = FlowParams(meander="large")
    assert f.corner_noise_std == pytest.approx(math.sqrt(2.0), rel=1e-12)  # G√dt_ref √(ω/4ζ) = 2·√0.5
    assert FlowParams(meander="small").corner_noise_std == pytest.approx(0.3 * math.sqrt(0.71 / (4 * 0.071)))


def test_authors_euler_update_at_dt_0_01_has_the_std_of_our_sde():
    """x += dt(Ax + Bn), B = (0, Gω²), G = 20, at dt = 0.01 (the authors' form): its exact stationary
    std (discrete Lyapunov) equals our SDE's with gain G·√0.01 to within the Euler bias (< 1 %)."""
    f = FlowParams(meander="large")
    w, z, G, dt = f.noise_bandwidth, f.noise_damping, f.noise_gain, 0.01
    A = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
    B = np.array([[0.0], [G * w * w]])
    P = solve_discrete_lyapunov(np.eye(2) + dt * A, dt**2 * (B @ B.T))
    assert math.sqrt(P[0, 0]) == pytest.approx(f.corner_noise_std, rel=0.01)


@pytest.mark.parametrize("h", [0.01, 0.1, 1.0])
def test_exact_noise_transition_keeps_the_stationary_law_for_any_step(h):
    f = FlowParams(meander="large")
    phi, chol = noise_transition(f, h)
    P = solve_discrete_lyapunov(phi, chol @ chol.T)
    s1, s2 = stationary_std(f)
    np.testing.assert_allclose(np.sqrt(np.diag(P)), [s1, s2], rtol=1e-6)
    assert abs(P[0, 1]) < 1e-6 * s1 * s2


def test_simulated_corner_noise_std_matches_filter_theory():
    # 8 channels × 20 000 s, correlation time 1/(ζω) = 50 s ⇒ ~3000 independent samples: ±3 %.
    _, _, noise = run_flow_only(AREA, FlowParams(), 0.01, np.random.default_rng(11), 200_000, CENTRE)
    assert noise.std() == pytest.approx(FlowParams().corner_noise_std, rel=0.06)
    assert abs(noise.mean()) < 0.15


@pytest.mark.parametrize("mean", [(2.0, 0.0), (0.0, -1.5), (-1.2, 1.2)])
def test_mean_flow_at_centre_matches_flow_mean(mean):
    """Direction within 3°, speed within 12 %: the −u·∇u term of Farrell's model lifts the
    interior mean speed by ~7 % under the large meander (no such bias without noise, below)."""
    u, v, _ = run_flow_only(AREA, FlowParams(mean=mean), 0.01, np.random.default_rng(3), 200_000, CENTRE)
    um, vm = u.mean(), v.mean()
    ang = math.degrees(math.atan2(um * mean[1] - vm * mean[0], um * mean[0] + vm * mean[1]))
    assert abs(ang) < 3.0
    assert math.hypot(um, vm) == pytest.approx(math.hypot(*mean), rel=0.12)
    assert u.std() > 0.2 or v.std() > 0.2  # it does meander


def test_flow_without_meander_is_exactly_the_mean_everywhere():
    u, v, _ = run_flow_only(AREA, FlowParams(mean=(0.7, -1.9), meander="none"), 0.01,
                            np.random.default_rng(0), 500, (13.0, 41.0))
    np.testing.assert_allclose(u, 0.7, atol=1e-12)
    np.testing.assert_allclose(v, -1.9, atol=1e-12)


def test_coarse_grid_update_leaves_the_flow_unchanged():
    """Same corner-noise path, interior stepped at 0.01 s (10 substeps) vs 0.1 s (1): the centre
    velocity series agree to < 5 % of their std (measured 3 %)."""
    f_fine = FlowParams(update_period=0.1, grid_substeps=10)
    f_coarse = FlowParams(update_period=0.1, grid_substeps=1)
    uf, vf, nf = run_flow_only(AREA, f_fine, 0.01, np.random.default_rng(5), 20_000, CENTRE)
    uc, vc, nc = run_flow_only(AREA, f_coarse, 0.01, np.random.default_rng(5), 20_000, CENTRE)
    np.testing.assert_array_equal(nf, nc)
    assert np.sqrt(np.mean((uf - uc) ** 2)) < 0.05 * uf.std()
    assert np.sqrt(np.mean((vf - vc) ** 2)) < 0.05 * vf.std()


def test_flow_update_every_step_has_the_same_statistics_as_every_0_1_s():
    stats = {}
    for period, n in ((0.01, 400_000), (0.1, 40_000)):
        us, vs = [], []
        for seed in range(3):
            u, v, _ = run_flow_only(AREA, FlowParams(update_period=period), 0.01, np.random.default_rng(seed), n,
                                    CENTRE)
            us.append(u)
            vs.append(v)
        stats[period] = (np.mean(us), np.std(us), np.std(vs))
    np.testing.assert_allclose(stats[0.01], stats[0.1], rtol=0.15)
