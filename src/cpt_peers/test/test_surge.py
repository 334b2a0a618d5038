"""Surge-cast and surge-spiral against the moves of their reference (MAPIRlab GasSourceLocalization's
``PlumeTracking``, ``SurgeCast``, ``SurgeSpiral``), one test per documented behaviour, on synthetic
plumes where the right move is known."""

from __future__ import annotations

import math

import pytest

from cpt_behaviors.core.geometry import wrap_angle
from cpt_peers.core.surge import DeclareRule
from cpt_peers.core.surge_cast import CAST_OFFSETS, SurgeCast, SurgeCastParams
from cpt_peers.core.surge_spiral import SurgeSpiral, SurgeSpiralParams, spiral_legs
from cpt_ros.fields import FieldError

HIT, MISS = 1e9, 0.0
DT = 0.1
FLOW = (2.0, 0.0)  # +x: up-flow is -x (pi), the cross direction c (up-flow rotated +90 deg) is -y


@pytest.mark.parametrize("core_cls", [SurgeCast, SurgeSpiral])
@pytest.mark.parametrize("flow_deg", [0.0, 90.0, -135.0])
def test_in_odor_it_surges_straight_up_flow_and_keeps_surging_lambda_after_the_last_hit(core_cls, flow_deg,
                                                                                         vehicle_cls):
    """GSL PlumeTracking::setSurgeGoal: gas (and wind) -> a goal up-wind; no offset angle."""
    flow = (2.0 * math.cos(math.radians(flow_deg)), 2.0 * math.sin(math.radians(flow_deg)))
    core, v = core_cls(), vehicle_cls(50.0, 0.0, yaw=0.3)
    assert not core.step(v.sense(0.0, flow, MISS)).active, "active before any detection: Find-Plume's turn"
    cmd = core.step(v.sense(0.1, flow, HIT))
    assert cmd.active and cmd.speed == core.params.surge_speed
    assert abs(wrap_angle(cmd.heading - math.radians(flow_deg + 180.0))) < 1e-9
    cmd = core.step(v.sense(0.1 + 0.9 * core.params.detection.lambda_s, flow, MISS))
    assert cmd.active and abs(wrap_angle(cmd.heading - math.radians(flow_deg + 180.0))) < 1e-9
    assert core.pop_lcdp() is None


def _lose_contact(core, v, flow=FLOW):
    """A contact at (v.x, v.y) from t=0 to 1 s (surging), then no odor until the layer searches:
    returns the first search tick's time and the one LCDP of the contact."""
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


def _fly(core, v, t, flow=FLOW, t_end=400.0):
    """Fly the manoeuvre without odor until the layer hands back; the track with each tick's phase."""
    track = []
    while True:
        cmd = core.step(v.sense(t, flow, MISS))
        if not cmd.active:
            return t, track
        v.apply(cmd, DT)
        track.append((core.phase, v.x, v.y))
        t += DT
        assert t < t_end, "the manoeuvre never ended"


def test_cast_is_gsl_s_then_2s_back_twice_across_the_flow_frozen_at_the_loss_then_hands_back(vehicle_cls):
    """GSL SurgeCast::setCastGoal: the wind direction locked when the cast begins, a first move of
    ``step`` to wind+90 deg, then two moves of 2 x step the other way, then "plume completely lost"
    (exploration: Find-Plume here)."""
    p = SurgeCastParams(cast_step=4.0, accept_radius=0.5, explore_duration=0.0)
    core, v = SurgeCast(p), vehicle_cls(60.0, 0.0, yaw=math.pi, max_turn_rate=20.0)  # agile: the legs' ends show
    t, _ = _lose_contact(core, v)
    ox, oy = core.origin
    # the waypoints: across the flow only (c = -y here), at +s, -s, -3s from the loss point
    assert [(round(leg.x - ox, 9), round(leg.y - oy, 9)) for leg in core.legs] == \
        [(0.0, -k * p.cast_step) for k in CAST_OFFSETS] == [(0.0, -4.0), (0.0, 4.0), (0.0, 12.0)]
    # the flow turns by 90 deg during the cast: the cast keeps the frame of the loss
    turned = (0.0, 2.0)
    t, track = _fly(core, v, t, flow=turned)
    legs = {}
    for phase, _, y in track:
        legs.setdefault(phase, []).append(-(y - oy))  # the cross-flow coordinate along c
    assert list(legs) == ["cast_0", "cast_1", "cast_2"], "three casts, then the layer hands back"
    s, acc = p.cast_step, p.accept_radius
    assert max(legs["cast_0"]) >= s - acc - 1e-9 and max(legs["cast_0"]) <= s + 1.0
    assert min(legs["cast_1"]) <= -s + acc + 1e-9 and min(legs["cast_1"]) >= -s - 1.0
    assert min(legs["cast_2"]) <= -3 * s + acc + 1e-9 and min(legs["cast_2"]) >= -3 * s - 1.0
    assert max(abs(x - ox) for _, x, _ in track) < 2.0, "no along-flow component (GSL casts straight across)"
    assert core.phase == "idle" and not core.step(v.sense(t, FLOW, MISS)).active


def test_cast_legs_are_flown_by_a_vehicle_that_cannot_turn_on_the_spot(vehicle_cls):
    """With the paper's 1 rad/s yaw rate (2 m turn radius at 2 m/s) every leg still ends: a leg is
    done at its waypoint's line, which a turn circle cannot miss."""
    p = SurgeCastParams(explore_duration=0.0)
    core, v = SurgeCast(p), vehicle_cls(60.0, 0.0, yaw=math.pi)
    t, _ = _lose_contact(core, v)
    oy = core.origin[1]
    t, track = _fly(core, v, t)
    phases = list(dict.fromkeys(ph for ph, _, _ in track))
    assert phases == ["cast_0", "cast_1", "cast_2"]
    assert min(-(y - oy) for _, _, y in track) <= -3 * p.cast_step + p.accept_radius


def test_a_hit_during_the_cast_ends_it_with_a_surge(vehicle_cls):
    """GSL MovingStatePlumeTracking: gas found while recovering the plume -> stop, measure, surge."""
    core, v = SurgeCast(), vehicle_cls(60.0, 0.0, yaw=math.pi)
    t, _ = _lose_contact(core, v)
    for _ in range(10):
        v.apply(core.step(v.sense(t, FLOW, MISS)), DT)
        t += DT
    assert core.phase.startswith("cast_")
    cmd = core.step(v.sense(t, FLOW, HIT))
    assert core.phase == "surge" and abs(wrap_angle(cmd.heading - math.pi)) < 1e-9
    # ... and the next loss plans a new cast from the new loss point
    t += DT
    while core.phase == "surge":
        v.apply(core.step(v.sense(t, FLOW, MISS)), DT)
        t += DT
    assert core.phase == "cast_0" and core.legs[0].y == pytest.approx(core.origin[1] - core.params.cast_step)


def test_cast_is_abandoned_after_max_duration(vehicle_cls):
    core = SurgeCast(SurgeCastParams(max_duration=3.0, cast_step=50.0, explore_duration=0.0))
    v = vehicle_cls(60.0, 0.0, yaw=math.pi)
    t, _ = _lose_contact(core, v)
    t_start = t
    t, track = _fly(core, v, t)
    assert t - t_start == pytest.approx(3.0, abs=0.15) and core.phase == "idle"


def test_after_the_casts_it_explores_by_a_random_walk_where_it_lost_the_plume_then_hands_back(vehicle_cls):
    """GSL PlumeTracking::setExplorationGoal / Algorithm::getRandomPoseInMap: after the casts, random
    goals within +-explore_step of the robot, one after the other; a hit there surges. cpt hands back
    to Find-Plume after explore_duration."""
    p = SurgeCastParams(explore_duration=40.0)
    core, v = SurgeCast(p), vehicle_cls(60.0, 0.0, yaw=math.pi)
    t, _ = _lose_contact(core, v)
    t, track = _fly(core, v, t)
    explore = [(x, y) for ph, x, y in track if ph == "explore"]
    assert len(explore) == pytest.approx(40.0 / DT, abs=2), "explores for explore_duration, then hands back"
    x0, y0 = explore[0]
    # it stays where the plume was lost: within a few turn radii (2 m at 2 m/s), not a sweep
    assert max(math.hypot(x - x0, y - y0) for x, y in explore) < 12.0
    goals = set()
    core2, v2 = SurgeCast(p), vehicle_cls(60.0, 0.0, yaw=math.pi)
    t2, _ = _lose_contact(core2, v2)
    for _ in range(400):
        v2.apply(core2.step(v2.sense(t2, FLOW, MISS)), DT)
        t2 += DT
        if core2.phase == "explore":
            goals.add((core2._goal.x, core2._goal.y))
    assert len(goals) >= 5, "a random walk: a new goal each time one is reached"
    assert core2.phase == "explore" and core2.step(v2.sense(t2, FLOW, HIT)).active and core2.phase == "surge"
    # the same params give the same walk (runner and node: the layer's own seeded generator)
    core3, v3 = SurgeCast(p), vehicle_cls(60.0, 0.0, yaw=math.pi)
    t3, _ = _lose_contact(core3, v3)
    assert _fly(core3, v3, t3)[1] == track


@pytest.mark.parametrize("upflow_deg", [180.0, 90.0, -30.0])
def test_spiral_is_gsl_square_spiral_turning_right_legs_s0_then_growing_by_d_every_second_leg(upflow_deg):
    """GSL SurgeSpiral::nextGoalSpiral: each goal ``step`` to the right of the current heading, the
    heading then turned by -90 deg, the step grown by the increment on every even iteration."""
    h = math.radians(upflow_deg)
    s0, d = 3.0, 1.5
    legs = spiral_legs(10.0, -5.0, h, s0, d, 40.0)
    pts = [(10.0, -5.0)] + [(leg.x, leg.y) for leg in legs]
    lengths = [math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False)]
    assert lengths[:7] == pytest.approx([s0, s0 + d, s0 + d, s0 + 2 * d, s0 + 2 * d, s0 + 3 * d, s0 + 3 * d])
    dirs = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(pts, pts[1:], strict=False)]
    assert wrap_angle(dirs[0] - (h - math.pi / 2)) == pytest.approx(0.0, abs=1e-9), "first leg to the right of up-flow"
    for a, b in zip(dirs, dirs[1:], strict=False):
        assert wrap_angle(b - a) == pytest.approx(-math.pi / 2, abs=1e-9), "every leg turns 90 deg right"
    for k in range(len(legs) - 4):  # parallel legs of successive turns lie d apart
        a0, b0 = pts[k], pts[k + 4]
        ux, uy = math.cos(dirs[k]), math.sin(dirs[k])
        gap = abs((b0[0] - a0[0]) * -uy + (b0[1] - a0[1]) * ux)
        assert gap == pytest.approx(d, abs=1e-9), k
    assert all(math.dist(pts[0], q) <= 40.0 for q in pts)
    nxt = spiral_legs(10.0, -5.0, h, s0, d, 80.0)[len(legs)]
    assert math.dist(pts[0], (nxt.x, nxt.y)) > 40.0, "the spiral ends before the first waypoint beyond the radius"


def test_spiral_is_flown_clockwise_outwards_from_the_loss_point_then_hands_back(vehicle_cls):
    p = SurgeSpiralParams()
    core, v = SurgeSpiral(p), vehicle_cls(60.0, 0.0, yaw=math.pi)
    t, _ = _lose_contact(core, v)
    cx, cy = core.origin
    want = spiral_legs(cx, cy, math.pi, p.spiral_step, p.spiral_gap, p.spiral_max_radius)
    assert [c for leg in core.legs for c in (leg.x, leg.y)] == pytest.approx([c for leg in want for c in (leg.x, leg.y)])
    t, track = _fly(core, v, t)
    assert [ph for ph in dict.fromkeys(ph for ph, _, _ in track)] == [f"spiral_{k}" for k in range(len(core.legs))]
    angle, prev = 0.0, None
    for _, x, y in track:
        a = math.atan2(y - cy, x - cx)
        if prev is not None and math.hypot(x - cx, y - cy) > 1.0:
            angle += wrap_angle(a - prev)
        prev = a
    assert angle < -math.pi, "clockwise (GSL turns right at every goal)"
    assert max(math.hypot(x - cx, y - cy) for _, x, y in track) <= p.spiral_max_radius + 3.0
    assert core.phase == "idle" and not core.step(v.sense(t, FLOW, MISS)).active


def test_a_hit_during_the_spiral_ends_it_with_a_surge(vehicle_cls):
    core, v = SurgeSpiral(), vehicle_cls(60.0, 0.0, yaw=math.pi)
    t, _ = _lose_contact(core, v)
    for _ in range(30):
        v.apply(core.step(v.sense(t, FLOW, MISS)), DT)
        t += DT
    assert core.phase.startswith("spiral_")
    cmd = core.step(v.sense(t, FLOW, HIT))
    assert core.phase == "surge" and abs(wrap_angle(cmd.heading - math.pi)) < 1e-9


def test_a_peer_declaration_rule_has_the_declarators_bounds():
    with pytest.raises(FieldError, match="method"):
        DeclareRule(method="nope")
    with pytest.raises(FieldError, match="n_dec"):
        DeclareRule(n_dec=0)
    with pytest.raises(FieldError, match="spiral_gap"):
        SurgeSpiralParams(spiral_gap=0.0)
