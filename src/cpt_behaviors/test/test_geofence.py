"""Geofence: inactive inside, turns back outside the fence, hands back inside the area, aborts when carried out;
through-water speed mode compensates with the measured current."""

from __future__ import annotations

import math

import pytest

from cpt_behaviors.core.declare_source import DeclareSource, DeclareSourceParams
from cpt_behaviors.core.geofence import Geofence, GeofenceParams
from cpt_behaviors.core.geometry import over_ground
from cpt_behaviors.core.types import Sensing
from cpt_ros.fields import FieldError


def _s(t, x, y, yaw=0.0, u=0.0, v=0.0):
    return Sensing(t, x, y, yaw, u, v, 0.0)


def test_inactive_inside_the_area_and_within_the_margin():
    g = Geofence()
    for k, (x, y) in enumerate([(50, 0), (0.5, 49.9), (-9.9, 0), (105, -55)]):
        assert not g.step(_s(0.1 * k, x, y)).active, (x, y)
    assert g.pop_abort() is None


def test_outside_the_fence_it_heads_back_and_hands_back_inside_the_area(vehicle_cls):
    g = Geofence(GeofenceParams(margin=10.0, speed=2.0))
    veh = vehicle_cls(120.0, 0.0, yaw=0.0, max_turn_rate=1.0)  # 20 m east of the area, heading out
    active_ticks = 0
    for k in range(400):
        cmd = g.step(veh.sense(0.1 * k, (0.0, 0.0)))
        if not cmd.active:
            break
        active_ticks += 1
        veh.apply(cmd, 0.1)
    assert 0 < active_ticks < 400 and g.phase == "inside"
    assert veh.x <= 100.0  # handed back only once inside the area, not at the fence
    assert g.pop_abort() is None


def test_return_heading_points_into_the_area_from_every_side():
    p = GeofenceParams()
    for x, y, want in [(150, 0, math.pi), (-30, 0, 0.0), (50, 80, -math.pi / 2), (50, -80, math.pi / 2)]:
        cmd = Geofence(p).step(_s(0.0, x, y))
        assert cmd.active and cmd.speed == p.speed
        assert abs(math.remainder(cmd.heading - want, 2 * math.pi)) < 1e-9, (x, y, cmd.heading)


def test_carried_out_longer_than_the_limit_aborts_once_with_a_reason_and_holds():
    g = Geofence(GeofenceParams(abort_after=30.0))
    x = 115.0
    reasons = []
    for k in range(400):
        cmd = g.step(_s(0.1 * k, x, 0.0, yaw=0.3))
        x += 0.3  # carried east faster than it returns
        if (r := g.pop_abort()) is not None:
            reasons.append((0.1 * k, r))
    assert len(reasons) == 1
    t_abort, reason = reasons[0]
    assert 30.0 < t_abort <= 30.2
    assert "outside the operating area for more than 30 s" in reason
    assert g.phase == "aborted" and cmd.active and cmd.speed == 0.0 and cmd.heading == 0.3


def test_coming_back_inside_the_fence_restarts_the_abort_clock():
    g = Geofence(GeofenceParams(abort_after=5.0))
    t = 0.0
    for _ in range(3):
        for _ in range(40):  # 4 s beyond the fence
            g.step(_s(t, 115.0, 0.0))
            t += 0.1
        g.step(_s(t, 105.0, 0.0))  # back inside the fence (not yet the area)
        t += 0.1
    assert g.phase == "returning" and g.pop_abort() is None


@pytest.mark.parametrize("current", [(2.0, 0.0), (-1.5, 1.0), (0.0, -2.5)])
def test_through_water_return_makes_way_over_ground_against_the_current(current):
    p = GeofenceParams(speed_over_ground=False, max_speed=4.0)
    cmd = Geofence(p).step(_s(0.0, 120.0, 0.0, u=current[0], v=current[1]))  # the way back is west
    gx = cmd.speed * math.cos(cmd.heading) + current[0]
    gy = cmd.speed * math.sin(cmd.heading) + current[1]
    assert gx == pytest.approx(-p.speed, abs=1e-9) and gy == pytest.approx(0.0, abs=1e-9)
    assert cmd.speed <= p.max_speed


def test_over_ground_is_bounded_by_the_vehicle_speed():
    # 3 m/s wanted west against a 2 m/s eastward current with a 4 m/s vehicle: 2 m/s over ground, still west
    h, s = over_ground(math.pi, 3.0, 2.0, 0.0, 4.0)
    assert s == pytest.approx(4.0) and s * math.cos(h) + 2.0 == pytest.approx(-2.0)
    # a cross-current stronger than the vehicle: full speed against the push, never a non-finite command
    h, s = over_ground(math.pi, 2.0, 0.0, 5.0, 4.0)
    assert s == pytest.approx(4.0) and math.isfinite(h) and math.sin(h) < 0
    # a dropped current sample leaves the command alone
    assert over_ground(1.0, 2.0, math.nan, 0.0, 4.0) == (1.0, 2.0)


def test_declare_source_goes_home_over_ground_in_through_water_mode(vehicle_cls):
    """A through-water vehicle (4 m/s at most) in a 3.5 m/s cross-current still reaches home: the transit is
    compensated; aiming at home through water (no compensation) the current wins."""
    current = (0.0, 3.5)

    def run(compensate: bool):
        ds = DeclareSource(DeclareSourceParams(home_x=80.0, home_y=-30.0, speed_over_ground=not compensate))
        ds.on_declared(20.0, 0.0)
        veh = vehicle_cls(20.0, 0.0, max_turn_rate=1.0)
        for k in range(1500):
            cmd = ds.step(veh.sense(0.1 * k, current))
            veh.apply(cmd, 0.1)
            veh.x += current[0] * 0.1  # through water: the current carries the vehicle
            veh.y += current[1] * 0.1
            if ds.mission_complete:
                return k * 0.1
        return None

    assert run(compensate=True) is not None
    assert run(compensate=False) is None


def test_bad_areas_and_values_are_refused_by_field():
    with pytest.raises(FieldError, match="x_max"):
        GeofenceParams(x_min=10.0, x_max=5.0)
    with pytest.raises(FieldError, match="abort_after"):
        GeofenceParams(abort_after=0.0)
    assert GeofenceParams(abort_after=math.inf).abort_after == math.inf
