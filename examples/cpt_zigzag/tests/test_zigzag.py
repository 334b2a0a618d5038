"""The zig-zag core's documented behaviour, ROS-free (``pytest examples/cpt_zigzag/tests``).

The flow runs to +x at 2 m/s in every test, so up-flow is π (towards -x); a detection is a
concentration above the default threshold 1.0.
"""

from __future__ import annotations

import math

import pytest
from cpt_zigzag.core import Zigzag, ZigzagParams

from cpt_behaviors.core.types import Sensing

HIT, MISS = 10.0, 0.0


def _at(t: float, concentration: float, x: float = 50.0, y: float = 0.0) -> Sensing:
    return Sensing(t=t, x=x, y=y, yaw=math.pi, flow_u=2.0, flow_v=0.0, concentration=concentration)


def _off_upflow(heading: float) -> float:
    """The command's signed angle from up-flow (π), rad."""
    return math.remainder(heading - math.pi, 2.0 * math.pi)


def _run(core: Zigzag, hits: set[float], t_end: float, dt: float = 0.1) -> list:
    out = []
    for k in range(round(t_end / dt) + 1):
        t = round(k * dt, 6)
        out.append((t, core.step(_at(t, HIT if t in hits else MISS))))
    return out


def test_inactive_until_the_first_detection_so_find_plume_sweeps():
    core = Zigzag()
    assert not any(cmd.active for _, cmd in _run(core, set(), 20.0))
    assert core.phase == "idle"


def test_after_a_detection_heads_upflow_offset_by_the_zig_angle():
    core = Zigzag(ZigzagParams(zig_angle=0.4, speed=1.5))
    cmd = core.step(_at(0.0, HIT))
    assert cmd.active and cmd.behavior == "zigzag" and cmd.speed == 1.5
    assert _off_upflow(cmd.heading) == pytest.approx(0.4)
    assert core.phase == "zig"


def test_counter_turns_after_switch_delay_then_every_two_switch_delays_without_a_hit():
    p = ZigzagParams(switch_delay=1.0, patience=10.0)
    core = Zigzag(p)
    run = _run(core, {0.0}, 9.0)
    sides = [(t, math.copysign(1.0, _off_upflow(cmd.heading))) for t, cmd in run]
    turns = [t for (t0, s0), (t, s) in zip(sides, sides[1:], strict=False) if s != s0]
    assert turns == pytest.approx([1.0, 3.0, 5.0, 7.0, 9.0])


def test_a_detection_restarts_the_counter_turn_clock_on_the_same_side():
    core = Zigzag(ZigzagParams(switch_delay=1.0))
    run = _run(core, {0.0, 0.8}, 1.7)
    assert all(_off_upflow(cmd.heading) > 0 for _, cmd in run)  # the hit at 0.8 s: no turn at 1.0 s


def test_one_lcdp_at_the_last_detection_lambda_seconds_after_it():
    core = Zigzag()  # λ = 2 s (DetectionParams)
    core.step(_at(0.0, HIT, x=60.0, y=1.0))
    core.step(_at(0.5, HIT, x=59.0, y=1.5))
    for t in (1.0, 1.5, 2.5):
        core.step(_at(t, MISS))
        assert core.pop_lcdp() is None, t
    core.step(_at(2.6, MISS))
    lcdp = core.pop_lcdp()
    assert (lcdp.t_last, lcdp.x, lcdp.y, lcdp.t_first) == (0.5, 59.0, 1.5, 0.0)
    assert (lcdp.flow_u, lcdp.flow_v) == pytest.approx((2.0, 0.0))
    core.step(_at(2.7, MISS))
    assert core.pop_lcdp() is None  # one per contact, however long the gap


def test_casts_after_patience_with_legs_one_cast_leg_longer_each():
    p = ZigzagParams(patience=5.0, cast_leg=2.0, cast_angle=2.0, cast_duration=100.0)
    core = Zigzag(p)
    run = _run(core, {0.0}, 5.0 + 2.0 + 4.0 + 6.0 + 0.5)
    casting = [(t, cmd) for t, cmd in run if t > 5.0]
    assert all(abs(_off_upflow(cmd.heading)) == pytest.approx(2.0) for _, cmd in casting)
    sides = [math.copysign(1.0, _off_upflow(cmd.heading)) for _, cmd in casting]
    turns = [t for (t, _), s0, s in zip(casting[1:], sides, sides[1:], strict=False) if s != s0]
    assert turns == pytest.approx([5.1 + 2.0, 5.1 + 6.0, 5.1 + 12.0])
    assert core.phase == "cast_4"


def test_gives_up_after_cast_duration_and_zigzags_again_at_the_next_hit():
    p = ZigzagParams(patience=5.0, cast_duration=10.0)
    core = Zigzag(p)
    run = _run(core, {0.0}, 16.0)
    assert run[-1][1].active is False and core.phase == "idle"
    cmd = core.step(_at(16.1, HIT))
    assert cmd.active and abs(_off_upflow(cmd.heading)) == pytest.approx(p.zig_angle)


@pytest.mark.parametrize("field, value", [("zig_angle", 2.0), ("speed", 0.0), ("cast_leg", 0.0),
                                          ("switch_delay", -1.0)])
def test_params_refuse_values_out_of_their_bounds(field, value):
    with pytest.raises(ValueError, match=field):
        ZigzagParams(**{field: value})
