"""Kinematic vehicle: constant-heading motion in both speed modes, turn-rate, speed and accel limits."""

import math

import numpy as np
import pytest

from cpt_sim.core.params import FlowParams, PlumeParams, VehicleParams, WorldParams
from cpt_sim.core.world import World


def _world(vehicle=None, flow=None, start_yaw=0.0, start=(50.0, 0.0)):
    p = WorldParams(vehicle=vehicle or VehicleParams(), flow=flow or FlowParams(meander="none"), start=start, start_yaw=start_yaw,
                    plume=PlumeParams(release_rate=0.0))
    return World(p, np.random.default_rng(0))


def test_ground_mode_constant_heading_moves_at_commanded_speed_over_ground():
    w = _world(start_yaw=0.3)
    w.set_command(0.3, 1.5)
    w.advance(10.0)
    s = w.vehicle_state()
    assert s.x == pytest.approx(50.0 + 15.0 * math.cos(0.3), abs=1e-9)
    assert s.y == pytest.approx(15.0 * math.sin(0.3), abs=1e-9)
    assert (s.vx, s.vy) == pytest.approx((1.5 * math.cos(0.3), 1.5 * math.sin(0.3)))


def test_ground_mode_makes_way_up_flow_against_2_m_per_s():
    w = _world(start_yaw=math.pi, flow=FlowParams(mean=(2.0, 0.0)))  # with the large meander
    w.set_command(math.pi, 2.0)
    w.advance(20.0)
    assert w.vehicle_state().x == pytest.approx(50.0 - 40.0, abs=1e-9)


def test_water_mode_adds_the_current_drift():
    w = _world(vehicle=VehicleParams(speed_mode="water"), start_yaw=math.pi, flow=FlowParams(mean=(2.0, 0.5),
                                                                                             meander="none"))
    w.set_command(math.pi, 1.5)
    w.advance(10.0)
    s = w.vehicle_state()
    assert (s.x, s.y) == pytest.approx((50.0 + (2.0 - 1.5) * 10.0, 0.5 * 10.0), abs=1e-9)
    assert (s.vx, s.vy) == pytest.approx((0.5, 0.5))


def test_heading_is_enu_yaw_ccw_from_east():
    w = _world(start_yaw=math.pi / 2)
    w.set_command(math.pi / 2, 1.0)
    w.advance(5.0)
    s = w.vehicle_state()
    assert (s.x, s.y) == pytest.approx((50.0, 5.0), abs=1e-9)


def test_turn_rate_limit_slews_yaw_the_short_way():
    w = _world(vehicle=VehicleParams(max_turn_rate=0.5))
    w.set_command(math.pi / 2, 1.0)
    w.advance(1.0)
    assert w.vehicle_state().yaw == pytest.approx(0.5, abs=1e-9)
    w.advance(3.0)
    assert w.vehicle_state().yaw == pytest.approx(math.pi / 2, abs=1e-12)
    # from +π/2 to −2.9 rad: the short way is through ±π (counter-clockwise, +1.81 rad)
    w.set_command(-2.9, 1.0)
    w.advance(1.0)
    assert w.vehicle_state().yaw == pytest.approx(math.pi / 2 + 0.5, abs=1e-9)
    w.advance(10.0)
    assert w.vehicle_state().yaw == pytest.approx(-2.9, abs=1e-9)


def test_speed_is_clipped_and_slew_limited():
    w = _world(vehicle=VehicleParams(max_speed=3.0, max_accel=0.5))
    w.set_command(0.0, 10.0)
    w.advance(2.0)
    assert math.hypot(*w.vehicle_state()[3:5]) == pytest.approx(1.0, abs=1e-9)
    w.advance(10.0)
    assert w.vehicle_state().vx == pytest.approx(3.0)
    w.set_command(0.0, -1.0)  # no reverse: clipped to 0
    w.advance(10.0)
    assert w.vehicle_state().vx == pytest.approx(0.0, abs=1e-12)


def test_spin_up_keeps_the_vehicle_at_its_start_pose():
    p = WorldParams(spin_up_s=5.0)
    w = World(p, np.random.default_rng(1))
    w.set_command(1.0, 2.0)
    w.spin_up()
    assert tuple(w.vehicle_state())[:3] == (80.0, -30.0, 0.0)
    assert w.t == 0.0
    with pytest.raises(RuntimeError):
        w.spin_up()
    assert np.all(np.isfinite(w.flow_at(np.array([-500.0, 500.0]), np.array([0.0, 0.0]))))
