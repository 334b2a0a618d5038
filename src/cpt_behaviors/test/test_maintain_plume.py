import math

import pytest

from cpt_behaviors.core.geometry import wrap_angle
from cpt_behaviors.core.maintain_plume import MaintainPlume, MaintainPlumeParams
from cpt_behaviors.core.types import DetectionParams, Sensing

FLOW_ANGLES = [0.0, 90.0, 210.0]
HIT, MISS = 10.0, 0.0


def _s(t, c, flow, x=0.0, y=0.0, yaw=0.0):
    return Sensing(t, x, y, yaw, flow[0], flow[1], c)


@pytest.mark.parametrize("angle", FLOW_ANGLES)
@pytest.mark.parametrize("side", [1, -1])
def test_track_in_heads_upflow_with_offset_for_rotated_flow(flow, upflow, angle, side):
    mp = MaintainPlume()
    up = upflow(angle)
    # the vehicle enters the plume crossing the flow towards `side` (left of up-flow = +1)
    cmd = mp.step(_s(0.0, HIT, flow(angle), yaw=up + side * math.pi / 2))
    assert cmd.active and mp.phase == "track_in"
    assert wrap_angle(cmd.heading - (up + side * mp.params.beta)) == pytest.approx(0.0, abs=1e-9)


def test_inactive_before_any_detection(flow):
    mp = MaintainPlume()
    for k in range(50):
        assert not mp.step(_s(k * 0.1, MISS, flow(0.0))).active
    assert mp.pop_lcdp() is None and mp.phase == "idle"


@pytest.mark.parametrize("angle", FLOW_ANGLES)
def test_track_out_counter_turns_across_the_flow_after_a_plume_exit(flow, upflow, angle):
    mp = MaintainPlume()
    up = upflow(angle)
    mp.step(_s(0.0, HIT, flow(angle), yaw=up + math.pi / 2))  # side +1
    assert mp.step(_s(0.2, MISS, flow(angle))).heading == pytest.approx(wrap_angle(up + mp.params.beta))
    cmd = mp.step(_s(0.5, MISS, flow(angle)))  # gap > counter_turn_delay: Track-Out
    assert cmd.active and mp.phase == "track_out"
    assert wrap_angle(cmd.heading - (up - mp.params.beta_out)) == pytest.approx(0.0, abs=1e-9)
    # re-contact keeps the new side: the vehicle keeps crossing back through the plume
    cmd = mp.step(_s(1.0, HIT, flow(angle)))
    assert wrap_angle(cmd.heading - (up - mp.params.beta)) == pytest.approx(0.0, abs=1e-9)


def test_active_while_within_lambda_of_last_detection_then_inactive(flow):
    mp = MaintainPlume(MaintainPlumeParams(detection=DetectionParams(lambda_s=2.0)))
    mp.step(_s(0.0, HIT, flow(0.0)))
    assert mp.step(_s(2.0, MISS, flow(0.0))).active  # t - T_last = λ: still Track-Out
    assert not mp.step(_s(2.1, MISS, flow(0.0))).active


def test_exactly_one_lcdp_per_contact_loss_at_the_last_detection_point(flow):
    mp = MaintainPlume()
    lcdps = []
    for k in range(200):  # detections for 3 s while moving along x, then none
        t = k * 0.1
        c = HIT if t < 3.0 else MISS
        mp.step(_s(t, c, flow(0.0), x=10.0 - 0.2 * k, y=1.0))
        if (lc := mp.pop_lcdp()) is not None:
            lcdps.append((t, lc))
    assert len(lcdps) == 1
    t_emit, lc = lcdps[0]
    assert lc.t_last == pytest.approx(2.9)
    assert (lc.x, lc.y) == pytest.approx((10.0 - 0.2 * 29, 1.0))
    assert t_emit - lc.t_last > mp.params.detection.lambda_s
    assert t_emit - lc.t_last <= mp.params.detection.lambda_s + 0.1 + 1e-9  # the first tick after λ
    assert (lc.flow_u, lc.flow_v) == pytest.approx(flow(0.0))
    assert lc.t_first == pytest.approx(0.0)  # the contact episode began with the first hit
    assert mp.lcdp_count == 1


def test_no_lcdp_while_detecting(flow):
    mp = MaintainPlume()
    for k in range(300):
        mp.step(_s(k * 0.1, HIT, flow(90.0)))
        assert mp.pop_lcdp() is None


def test_intermittent_hits_within_lambda_do_not_create_lcdps(flow):
    mp = MaintainPlume()  # λ = 2 s
    n = 0
    for k in range(300):  # a hit every 1.5 s for 30 s
        t = k * 0.1
        mp.step(_s(t, HIT if k % 15 == 0 else MISS, flow(210.0)))
        n += mp.pop_lcdp() is not None
    assert n == 0
    for k in range(300, 340):
        mp.step(_s(k * 0.1, MISS, flow(210.0)))
        if (lc := mp.pop_lcdp()) is not None:
            n += 1
            # one episode: T_first is its first hit, T_last its last (re-contacts within λ join it)
            assert (lc.t_first, lc.t_last) == pytest.approx((0.0, 28.5))
    assert n == 1
    # the next contact starts a new episode with its own T_first
    for k in range(340, 400):
        mp.step(_s(k * 0.1, HIT if k in (350, 351) else MISS, flow(210.0)))
        if (lc := mp.pop_lcdp()) is not None:
            assert (lc.t_first, lc.t_last) == pytest.approx((35.0, 35.1))


def test_each_separate_contact_loss_gives_its_own_lcdp(flow):
    mp = MaintainPlume()
    n = 0
    for k in range(600):  # 1 s of hits every 10 s
        t = k * 0.1
        mp.step(_s(t, HIT if (t % 10.0) < 1.0 else MISS, flow(0.0)))
        n += mp.pop_lcdp() is not None
    assert n == 6


def test_lambda_logic_uses_timestamps_not_tick_count(flow):
    mp = MaintainPlume()
    mp.step(_s(0.0, HIT, flow(0.0)))
    assert mp.step(_s(1.9, MISS, flow(0.0))).active  # one slow tick, still within λ
    assert mp.pop_lcdp() is None
    assert not mp.step(_s(2.05, MISS, flow(0.0))).active
    assert mp.pop_lcdp() is not None


def test_reset_forgets_contact(flow):
    mp = MaintainPlume()
    mp.step(_s(0.0, HIT, flow(0.0)))
    mp.reset()
    assert not mp.step(_s(0.1, MISS, flow(0.0))).active
    mp.step(_s(5.0, MISS, flow(0.0)))
    assert mp.pop_lcdp() is None


def test_maintain_and_reacquire_hand_over_on_the_same_tick(flow):
    from cpt_behaviors.core.reacquire_plume import ReacquirePlume

    mp, rp = MaintainPlume(), ReacquirePlume()
    f = flow(0.0)
    for k in range(100):
        t = k * 0.1
        s = _s(t, HIT if k % 37 < 5 else MISS, f, x=0.3 * k)
        a, b = mp.step(s).active, rp.step(s).active
        # after the first hit exactly one of them bids (casting is shorter than max_duration here)
        assert a != b, t
