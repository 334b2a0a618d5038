"""World: determinism, RNG isolation, chunking, sensors (sample-and-hold, noise), spin-up."""

import math

import numpy as np
import pytest

from cpt_sim.core.params import SensorParams, WorldParams
from cpt_sim.core.world import Readings, World

SHORT = WorldParams(spin_up_s=60.0)


def _mission(w: World, ticks: int = 300) -> list[Readings]:
    out = []
    for k in range(ticks):
        w.set_command(math.pi + 0.5 * math.sin(0.05 * k), 2.0)
        w.advance(0.1)
        out.append(w.readings())
    return out


def _state_equal(a: World, b: World) -> bool:
    sa, sb = a.state_arrays(), b.state_arrays()
    return all(np.array_equal(sa[k], sb[k]) for k in sa)


def test_same_seed_gives_bit_identical_state_and_readings():
    a = World(SHORT, np.random.default_rng(123))
    b = World(SHORT, np.random.default_rng(123))
    a.spin_up()
    b.spin_up()
    assert _mission(a) == _mission(b)
    assert _state_equal(a, b)


def test_different_seeds_give_different_plumes():
    a = World(SHORT, np.random.default_rng(1))
    b = World(SHORT, np.random.default_rng(2))
    a.spin_up()
    b.spin_up()
    n = min(a.n_filaments, b.n_filaments)
    assert n > 100
    assert not np.array_equal(a.filaments()[1][:n], b.filaments()[1][:n])
    assert not np.array_equal(a.flow.G, b.flow.G)


def test_two_worlds_interleaved_match_the_same_worlds_run_separately():
    sep = []
    for seed in (5, 6):
        w = World(SHORT, np.random.default_rng(seed))
        w.spin_up()
        sep.append((_mission(w), w.state_arrays()))
    a = World(SHORT, np.random.default_rng(5))
    b = World(SHORT, np.random.default_rng(6))
    a.spin_up()
    b.spin_up()
    ra, rb = [], []
    for k in range(300):
        for w, r in ((a, ra), (b, rb)):
            w.set_command(math.pi + 0.5 * math.sin(0.05 * k), 2.0)
            w.advance(0.1)
            r.append(w.readings())
    assert ra == sep[0][0] and rb == sep[1][0]
    for w, (_, s) in ((a, sep[0]), (b, sep[1])):
        assert all(np.array_equal(w.state_arrays()[k], s[k]) for k in s)


def test_chunking_of_advance_does_not_change_the_result():
    a = World(SHORT, np.random.default_rng(8))
    b = World(SHORT, np.random.default_rng(8))
    a.spin_up()
    b.spin_up()
    a.set_command(1.0, 1.0)
    b.set_command(1.0, 1.0)
    a.advance(50.0)
    for _ in range(500):
        b.advance(0.1)
    assert a.t == b.t == pytest.approx(50.0)
    assert _state_equal(a, b)


def test_plume_does_not_depend_on_vehicle_path_or_sensor_noise():
    a = World(SHORT, np.random.default_rng(4))
    b = World(WorldParams(spin_up_s=60.0, sensors=SensorParams(current_noise_std=0.5, fluorometer_noise_std=1e3)),
              np.random.default_rng(4))
    a.spin_up()
    b.spin_up()
    a.set_command(0.0, 2.0)
    b.set_command(2.0, 1.0)
    a.advance(30.0)
    b.advance(30.0)
    assert np.array_equal(a.state_arrays()["F"], b.state_arrays()["F"])
    assert np.array_equal(a.flow.G, b.flow.G)


def test_sensors_sample_and_hold_at_their_rates_with_stamps():
    p = WorldParams(spin_up_s=10.0, sensors=SensorParams(fluorometer_rate=4.0, current_rate=2.0, nav_rate=10.0))
    w = World(p, np.random.default_rng(0))
    w.spin_up()
    r0 = w.readings()
    assert (r0.t, r0.nav_stamp, r0.conc_stamp, r0.flow_stamp) == (0.0, 0.0, 0.0, 0.0)
    w.set_command(0.5, 1.0)
    for _ in range(13):
        w.advance(0.1)
        r = w.readings()
        assert r.nav_stamp == pytest.approx(r.t)
        assert r.conc_stamp == pytest.approx(math.floor(r.t / 0.25 + 1e-9) * 0.25)
        assert r.flow_stamp == pytest.approx(math.floor(r.t / 0.5 + 1e-9) * 0.5)
    held = w.readings()
    w.advance(0.05)
    assert w.readings().flow_u == held.flow_u  # held between samples


def test_noise_free_fluorometer_reads_the_concentration_at_the_vehicle():
    # down-flow of the source, on the axis; a 10 Hz fluorometer samples at every 0.1 s step read here
    p = WorldParams(spin_up_s=60.0, start=(25.0, 0.0), sensors=SensorParams(fluorometer_rate=10.0))
    w = World(p, np.random.default_rng(3))
    w.spin_up()
    w.set_command(math.pi / 2, 0.2)
    seen = 0.0
    for _ in range(400):
        w.advance(0.1)
        r = w.readings()
        s = w.vehicle_state()
        assert r.concentration == w.concentration_at(np.array([s.x]), np.array([s.y]))[0]
        assert (r.x, r.y, r.yaw) == (s.x, s.y, s.yaw)
        seen = max(seen, r.concentration)
    assert seen > 0.0


def test_current_meter_noise_has_the_configured_std():
    p = WorldParams(spin_up_s=10.0, sensors=SensorParams(current_noise_std=0.3, fluorometer_noise_std=5.0))
    w = World(p, np.random.default_rng(9))
    w.spin_up()
    err, conc = [], []
    for _ in range(2000):
        w.advance(0.1)
        r = w.readings()
        u, v = w.flow_at(np.array([r.x]), np.array([r.y]))
        err += [r.flow_u - u[0], r.flow_v - v[0]]
        conc.append(r.concentration)
    assert np.std(err) == pytest.approx(0.3, rel=0.05)
    assert abs(np.mean(err)) < 0.02
    assert min(conc) >= 0.0 and max(conc) > 0.0  # noisy but clipped at 0


def test_spin_up_reaches_the_steady_filament_count():
    """Ensemble over 8 seeds (one plume's count wanders with the 50 s meander): the mean count at
    mission time 0 equals the mean count 100–200 s later within 10 %."""
    at0, later = [], []
    for seed in range(8):
        w = World(WorldParams(), np.random.default_rng(100 + seed))
        w.spin_up()
        at0.append(w.n_filaments)
        w.advance(100.0)
        for _ in range(10):
            w.advance(10.0)
            later.append(w.n_filaments)
    assert np.mean(at0) == pytest.approx(np.mean(later), rel=0.10)
    assert np.mean(later) > 300


def test_growing_the_filament_arrays_does_not_change_the_results():
    a = World(SHORT, np.random.default_rng(21))
    b = World(SHORT, np.random.default_rng(21))
    b.plume.F = np.zeros((b.plume.F.shape[0], 64))  # forces several doublings during spin-up
    b.plume.r2 = np.zeros(64)
    a.spin_up()
    b.spin_up()
    a.advance(20.0)
    b.advance(20.0)
    assert b.plume.capacity < a.plume.capacity
    assert _state_equal(a, b)
