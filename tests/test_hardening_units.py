"""Hardening, ROS-free: stamp sanity, orientation check, command validation (issue 19's failure modes)."""

from __future__ import annotations

import math

import pytest

from cpt_behaviors.core.arbiter import STOP, Arbiter, ArbiterParams
from cpt_behaviors.core.declare_source import DeclareSourceParams
from cpt_behaviors.core.find_plume import FindPlumeParams
from cpt_behaviors.core.maintain_plume import MaintainPlumeParams
from cpt_behaviors.core.reacquire_plume import ReacquirePlumeParams
from cpt_ros import wire
from cpt_ros.fields import field_spec
from cpt_ros.stamps import StampGuard, Verdict
from cpt_ros.types import MAX_SPEED, Command, command_fault

S = 1_000_000_000


def test_one_future_stamp_is_never_adopted_and_real_stamps_keep_flowing():
    """The issue's failure: a stamp 1000 s ahead used to become 'last', then every real one went 'backwards'."""
    g = StampGuard(max_ahead_ns=S, resync_after=20)
    now = 100 * S
    assert g.check(now, now) is Verdict.ACCEPT
    assert g.check(now + 1000 * S, now + S // 10) is Verdict.AHEAD
    verdicts = [g.check(now + k * S // 10, now + k * S // 10) for k in range(1, 50)]
    assert all(v is Verdict.ACCEPT for v in verdicts)


def test_backwards_compares_with_the_last_accepted_stamp_and_resyncs_after_n_in_a_row():
    g = StampGuard(max_ahead_ns=S, resync_after=5)
    assert g.check(500 * S, None) is Verdict.ACCEPT  # no reference yet: adopted
    # the source restarted its clock at 10 s: four rejections, the fifth re-synchronises
    got = [g.check((10 + k) * S, None) for k in range(6)]
    assert got[:4] == [Verdict.BACKWARDS] * 4 and got[4] is Verdict.RESYNC and got[5] is Verdict.ACCEPT
    assert g.last_ns == 15 * S
    # a backward stamp between good ones does not count towards a re-sync
    g2 = StampGuard(max_ahead_ns=S, resync_after=3)
    g2.check(10 * S, None)
    for k in range(10):
        assert g2.check((10 + k) * S - S // 2, None) is Verdict.BACKWARDS
        assert g2.check((11 + k) * S, None) is Verdict.ACCEPT
    assert g2.check(20 * S, None) is Verdict.REPEAT


@pytest.mark.parametrize("q", [(0.0, 0.0, 1e200, 1e200), (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.1, 0.1),
                               (0.0, 0.0, 3.0, 0.0), (math.nan, 0.0, 0.0, 1.0), (0.0, 0.0, math.inf, 1.0)])
def test_an_orientation_that_is_not_a_rotation_is_rejected(q):
    assert wire.yaw_from_orientation(*q) is None


def test_an_orientation_is_normalised_within_bounds_and_unit_ones_are_bit_identical():
    yaw = 0.7
    x, y, z, w = wire.quaternion_from_yaw(yaw)
    assert wire.yaw_from_orientation(1.9 * x, 1.9 * y, 1.9 * z, 1.9 * w) == pytest.approx(yaw, abs=1e-12)
    assert wire.yaw_from_orientation(0.6 * x, 0.6 * y, 0.6 * z, 0.6 * w) == pytest.approx(yaw, abs=1e-12)
    # unnormalised, the yaw formula would be wrong for a scaled quaternion: the check is what fixes it
    assert abs(wire.yaw_from_quaternion(1.9 * x, 1.9 * y, 1.9 * z, 1.9 * w) - yaw) > 0.1
    for a in (0.0, 0.3, -2.0, 3.1):
        assert wire.yaw_from_orientation(*wire.quaternion_from_yaw(a)) == wire.yaw_from_quaternion(
            *wire.quaternion_from_yaw(a))


@pytest.mark.parametrize(("cmd", "why"), [
    (Command("find_plume", True, 1.0, -5.0), "negative speed"),
    (Command("find_plume", True, 1.0, MAX_SPEED + 0.1), "speed above the maximum"),
    (Command("find_plume", True, math.nan, 1.0), "non-finite heading"),
    (Command("find_plume", True, 1.0, math.inf), "non-finite speed"),
])
def test_commands_outside_the_declared_ranges_are_faulty(cmd, why):
    assert command_fault(cmd) == why
    assert command_fault(Command("find_plume", False, math.nan, -5.0)) is None  # no bid: values unused


def test_max_speed_is_the_behaviors_declared_speed_bound():
    his = {field_spec(cls, "speed").hi for cls in (FindPlumeParams, MaintainPlumeParams, ReacquirePlumeParams,
                                                   DeclareSourceParams)}
    assert his == {MAX_SPEED}


def test_the_arbiter_rejects_and_counts_a_negative_speed_and_keeps_the_last_good_bid():
    """The issue: a finite negative speed (-5) from a behavior input reached cpt/guidance."""
    arb = Arbiter(ArbiterParams.from_order(["find_plume", "maintain_plume"]))
    assert arb.update(Command("find_plume", True, 0.5, 2.5), 1.0) is None
    assert arb.update(Command("maintain_plume", True, 1.0, -5.0), 1.0) == "negative speed"
    assert arb.update(Command("maintain_plume", True, math.nan, 2.0), 1.0) == "non-finite heading"
    res = arb.arbitrate(1.0, yaw=0.0)
    assert res.active_behavior == "find_plume" and res.command.speed == 2.5
    assert arb.rejected == {"negative speed": 1, "non-finite heading": 1}
    # nothing valid and fresh (the 1.0 s bid timed out, the 30 m/s one is rejected): a safe stop
    assert arb.update(Command("find_plume", True, 0.0, 30.0), 2.0) == "speed above the maximum"
    assert arb.arbitrate(2.0, yaw=0.2).command == Command(STOP, True, 0.2, 0.0)
