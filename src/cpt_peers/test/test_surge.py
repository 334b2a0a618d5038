"""Surge-cast and surge-spiral on synthetic plumes where the right move is known."""

from __future__ import annotations

import math

import pytest

from cpt_behaviors.core.geometry import wrap_angle
from cpt_peers.core.surge_cast import SurgeCast, SurgeCastParams
from cpt_peers.core.surge_spiral import SurgeSpiral, SurgeSpiralParams

HIT, MISS = 1e9, 0.0
DT = 0.1


@pytest.mark.parametrize("core_cls", [SurgeCast, SurgeSpiral])
@pytest.mark.parametrize("flow_deg", [0.0, 90.0, -135.0])
def test_a_hit_surges_straight_up_flow(core_cls, flow_deg, vehicle_cls):
    """After a detection the layer heads into the measured flow (no offset angle) at surge speed."""
    flow = (2.0 * math.cos(math.radians(flow_deg)), 2.0 * math.sin(math.radians(flow_deg)))
    core, v = core_cls(), vehicle_cls(50.0, 0.0, yaw=0.3)
    assert not core.step(v.sense(0.0, flow, MISS)).active, "active before any detection: Find-Plume's turn"
    cmd = core.step(v.sense(0.1, flow, HIT))
    assert cmd.active and cmd.speed == core.params.surge_speed
    assert abs(wrap_angle(cmd.heading - math.radians(flow_deg + 180.0))) < 1e-9
    # the surge persists for lambda after the last hit, still up-flow
    cmd = core.step(v.sense(0.1 + 0.9 * core.params.detection.lambda_s, flow, MISS))
    assert cmd.active and abs(wrap_angle(cmd.heading - math.radians(flow_deg + 180.0))) < 1e-9
    assert core.pop_lcdp() is None


def _lose_contact(core, v, flow):
    """A contact at (v.x, v.y) from t=0 to 1 s (surging), then no odor: returns the first search tick's time."""
    t = 0.0
    while t < 1.0:
        v.apply(core.step(v.sense(t, flow, HIT)), DT)
        t += DT
    x_last, y_last, t_last = core.x_last, core.y_last, core.t_last
    lcdps = []
    while core.phase == "surge":
        v.apply(core.step(v.sense(t, flow, MISS)), DT)
        if (lc := core.pop_lcdp()) is not None:
            lcdps.append(lc)
        t += DT
    assert len(lcdps) == 1, "exactly one LCDP per loss of contact"
    lc = lcdps[0]
    assert (lc.x, lc.y, lc.t_last) == (x_last, y_last, t_last) and lc.t_first == 0.0
    return t, lc


def test_cast_alternates_across_the_flow_with_growing_width_drifting_down_flow_then_gives_up(vehicle_cls):
    p = SurgeCastParams()
    core, v = SurgeCast(p), vehicle_cls(60.0, 0.0, yaw=math.pi)
    flow = (2.0, 0.0)  # +x: up-flow is -x, cross-flow is y
    t, lc = _lose_contact(core, v, flow)
    ox, oy = v.x, v.y
    legs, extremes, last = [], [], core.phase
    ys = []
    while True:
        cmd = core.step(v.sense(t, flow, MISS))
        if not cmd.active:
            break
        v.apply(cmd, DT)
        ys.append((v.x, v.y - oy))
        if core.phase != last:
            legs.append(core.phase)
            extremes.append(ys[-1])
            last = core.phase
        t += DT
        assert t < 200.0, "the cast never ended"
    n_legs = int((p.cast_max_width - p.cast_width) / p.cast_growth) + 1
    assert legs == [f"cast_{k}" for k in range(1, n_legs)]
    crosses = [c for _, c in extremes]
    # each leg ended within accept_radius of its half-width, alternately left and right
    for k, c in enumerate(crosses):
        w = p.cast_width + k * p.cast_growth
        assert abs(c) >= w - p.accept_radius - 1e-9, (k, c, w)
        if k:
            assert c * crosses[k - 1] < 0, "legs alternate sides of the loss line"
    assert [abs(c) for c in crosses] == sorted(abs(c) for c in crosses), "growing width"
    assert extremes[-1][0] > ox + 2.0, "the cast drifts down-flow (+x)"
    assert core.phase == "idle" and not core.step(v.sense(t, flow, MISS)).active


def test_cast_ends_at_a_new_hit_with_a_surge(vehicle_cls):
    core, v = SurgeCast(), vehicle_cls(60.0, 0.0, yaw=math.pi)
    flow = (2.0, 0.0)
    t, _ = _lose_contact(core, v, flow)
    for _ in range(30):
        v.apply(core.step(v.sense(t, flow, MISS)), DT)
        t += DT
    assert core.phase.startswith("cast_")
    cmd = core.step(v.sense(t, flow, HIT))
    assert core.phase == "surge" and abs(wrap_angle(cmd.heading - math.pi)) < 1e-9


def test_spiral_is_archimedean_about_the_loss_point_and_gives_up_at_its_radius(vehicle_cls):
    p = SurgeSpiralParams()
    core, v = SurgeSpiral(p), vehicle_cls(60.0, 0.0, yaw=math.pi)
    flow = (2.0, 0.0)
    t, _ = _lose_contact(core, v, flow)
    cx, cy = v.x, v.y
    radii, angle, prev = [], 0.0, None
    while True:
        cmd = core.step(v.sense(t, flow, MISS))
        if not cmd.active:
            break
        v.apply(cmd, DT)
        a = math.atan2(v.y - cy, v.x - cx)
        if prev is not None:
            angle += wrap_angle(a - prev)
        prev = a
        radii.append((angle, math.hypot(v.x - cx, v.y - cy)))
        t += DT
        assert t < 300.0, "the spiral never ended"
    # the vehicle (2 m turn radius) cannot fly the innermost turn; once on the spiral (after its first
    # quarter) it goes round counter-clockwise and one turn later the radius is one gap larger
    on = radii[len(radii) // 4:]
    assert on[-1][0] - on[0][0] > 2.0 * math.pi, "at least one full turn on the spiral"
    assert all(b[0] >= a[0] - 1e-6 for a, b in zip(on, on[1:], strict=False)), "always counter-clockwise"
    for a, r in on:
        later = next((r2 for a2, r2 in on if a2 >= a + 2.0 * math.pi), None)
        if later is not None:
            assert later - r == pytest.approx(p.spiral_gap, abs=0.5), (a, r, later)
    assert radii[-1][1] == pytest.approx(p.spiral_max_radius, abs=p.lookahead + 0.5)
    assert core.phase == "idle"
