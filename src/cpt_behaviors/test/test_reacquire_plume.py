import math

import numpy as np
import pytest

from cpt_behaviors.core.geometry import wrap_angle
from cpt_behaviors.core.reacquire_plume import ReacquirePlume, ReacquirePlumeParams, petal_waypoints
from cpt_behaviors.core.types import Sensing

FLOW_ANGLES = [0.0, 90.0, 210.0]


def _cast(vehicle_cls, flow, angle, t_end=120.0, dt=0.1, params=None, hit_at=None):
    """Detect at P = (30, 10) for 1 s while crossing the flow, then never again (unless hit_at)."""
    rp = ReacquirePlume(params)
    f = flow(angle)
    veh = vehicle_cls(30.0, 10.0, yaw=math.radians(angle) + math.pi / 2, max_turn_rate=1.0)
    log = []
    for k in range(int(t_end / dt)):
        t = k * dt
        hit = t < 1.0 or (hit_at is not None and abs(t - hit_at) < 1e-6)
        if t < 1.0:
            veh.x, veh.y = 30.0, 10.0  # hold at P while detecting
        s = Sensing(t, veh.x, veh.y, veh.yaw, f[0], f[1], 10.0 if hit else 0.0)
        cmd = rp.step(s)
        if t >= 1.0:  # after contact: Track-Out (straight on) until Reacquire bids
            veh.apply(cmd if cmd.active else type(cmd)("maintain_plume", True, veh.yaw, 2.0), dt)
        log.append((t, veh.x, veh.y, cmd.active, rp.phase))
    return rp, log


def test_inactive_while_detecting_and_within_lambda(vehicle_cls, flow):
    _, log = _cast(vehicle_cls, flow, 0.0, t_end=5.0)
    t_last = 0.9
    for t, _, _, active, _ in log:
        if abs(t - t_last - 2.0) > 1e-6:  # the exact boundary is floating-point noise
            assert active == (t - t_last > 2.0), t


@pytest.mark.parametrize("angle", FLOW_ANGLES)
def test_cloverleaf_loops_return_to_last_detection_point_oriented_with_flow(vehicle_cls, flow, upflow, angle):
    rp, log = _cast(vehicle_cls, flow, angle)
    p = rp.params
    up = upflow(angle)
    P = np.array([30.0, 10.0])
    act = [(t, x, y, ph) for t, x, y, a, ph in log if a]
    xy = np.array([(x, y) for _, x, y, _ in act])
    phases = [ph for *_, ph in act]
    assert phases[0] == "return"
    # each petal starts and ends at P, and its far point lies along its axis, 2r from P
    for k, ang in enumerate(p.leaf_angles):
        idx = [i for i, ph in enumerate(phases) if ph == f"petal_{k}"]
        assert idx, f"petal {k} never flown"
        pts = xy[idx]
        assert np.linalg.norm(pts[-1] - P) <= p.accept_radius + 0.5
        d = pts - P
        far = d[np.argmax(np.hypot(d[:, 0], d[:, 1]))]
        assert np.hypot(*far) == pytest.approx(2 * p.leaf_radius, abs=1.5)
        rel = wrap_angle(math.atan2(far[1], far[0]) - up)
        # the vehicle left P to the right of up-flow (yaw = up − π/2), so the petals are not
        # mirrored: the first one goes to the left, the side Track-Out did not search
        assert abs(wrap_angle(rel - ang)) < math.radians(20), (k, math.degrees(rel))
    # bounded: inactive after the cloverleaf, well within max_duration
    t_active = [t for t, *_ in act]
    assert t_active[-1] - t_active[0] <= p.max_duration
    assert not log[-1][3] and log[-1][4] == "done"


def test_casting_is_abandoned_after_max_duration(flow):
    rp = ReacquirePlume(ReacquirePlumeParams(max_duration=10.0))
    f = flow(0.0)
    rp.step(Sensing(0.0, 0.0, 0.0, 0.0, f[0], f[1], 10.0))
    active = []
    for k in range(1, 300):  # a vehicle that never moves never reaches its waypoints
        t = k * 0.1
        s = Sensing(t, 5.0, 5.0, 0.0, f[0], f[1], 0.0)
        active.append((t, rp.step(s).active))
    on = [t for t, a in active if a]
    assert on[0] == pytest.approx(2.1) and on[-1] <= 2.1 + 10.0 + 1e-9
    assert not active[-1][1]


def test_new_detection_ends_casting(vehicle_cls, flow):
    _, log = _cast(vehicle_cls, flow, 90.0, t_end=20.0, hit_at=10.0)
    by_t = {round(t, 1): a for t, _, _, a, _ in log}
    assert by_t[9.9] and not by_t[10.0]
    assert not any(a for t, _, _, a, _ in log if 10.0 <= t <= 12.0)  # within λ of the new hit


def test_petal_waypoints_close_on_p():
    pts = petal_waypoints(1.0, 2.0, 0.3, 5.0, 8, ccw=True)
    assert len(pts) == 8 and pts[-1] == (1.0, 2.0)
    far = max(pts, key=lambda q: math.hypot(q[0] - 1.0, q[1] - 2.0))
    assert math.hypot(far[0] - 1.0, far[1] - 2.0) == pytest.approx(10.0)


def test_planned_petals_are_the_waypoints_then_flown(vehicle_cls, flow):
    """With a steady flow the plan shown while returning to P is exactly every petal then flown,
    and it shrinks to the rest of the current leg as the cloverleaf goes on (display only)."""
    rp = ReacquirePlume()
    f = flow(0.0)
    veh = vehicle_cls(30.0, 10.0, yaw=math.pi / 2, max_turn_rate=1.0)
    plan0, flown, phases_seen = None, {}, []
    for k in range(1200):
        t = k * 0.1
        if t < 1.0:
            veh.x, veh.y = 30.0, 10.0
        cmd = rp.step(Sensing(t, veh.x, veh.y, veh.yaw, f[0], f[1], 10.0 if t < 1.0 else 0.0))
        plan = rp.planned_petals()
        if rp.phase == "return" and plan0 is None:
            plan0 = plan
        if rp.phase.startswith("petal_") and rp.phase not in flown:
            flown[rp.phase] = plan[0]  # the current petal, as the core steers along it
        phases_seen.append(rp.phase)
        if t >= 1.0:
            veh.apply(cmd if cmd.active else type(cmd)("maintain_plume", True, veh.yaw, 2.0), 0.1)
    assert plan0 is not None and len(plan0) == 1 + len(rp.params.leaf_angles)  # P, then each petal
    assert plan0[0] == [(30.0, 10.0)]
    for k in range(len(rp.params.leaf_angles)):
        assert np.allclose(plan0[1 + k], flown[f"petal_{k}"], atol=1e-9), k
    assert "done" in phases_seen and rp.planned_petals() == []
