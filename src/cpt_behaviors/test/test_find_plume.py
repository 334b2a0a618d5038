import math

import numpy as np
import pytest

from cpt_behaviors.core.find_plume import FindPlume, FindPlumeParams
from cpt_behaviors.core.geometry import wrap_angle

FLOW_ANGLES = [0.0, 90.0, 210.0]


def _sweep(vehicle_cls, flow, angle_deg, t_end=600.0, dt=0.1, start=(80.0, -30.0), seed=0):
    rng = np.random.default_rng(seed)
    fp = FindPlume()
    veh = vehicle_cls(*start, max_turn_rate=1.0)
    u, v = flow(angle_deg)
    path = []
    for k in range(int(t_end / dt)):
        t = k * dt
        # noisy current meter (0.1 m/s white noise, as the paper scenario)
        s = veh.sense(t, (u + rng.normal(0, 0.1), v + rng.normal(0, 0.1)))
        cmd = fp.step(s)
        assert cmd.active and cmd.behavior == "find_plume"
        veh.apply(cmd, dt)
        path.append((veh.x, veh.y))
    return np.array(path)


@pytest.mark.parametrize("angle", FLOW_ANGLES)
def test_find_plume_stays_inside_area_and_visits_all_cross_flow_positions(vehicle_cls, flow, angle):
    path = _sweep(vehicle_cls, flow, angle)
    p = FindPlumeParams()
    assert path[:, 0].min() >= p.x_min and path[:, 0].max() <= p.x_max
    assert path[:, 1].min() >= p.y_min and path[:, 1].max() <= p.y_max
    # cross-flow coordinate c of every point; a plume (a line along the flow) at any c in the
    # area's interior must be cut by the path
    a = math.radians(angle)
    cross = (-math.sin(a), math.cos(a))
    m = p.margin
    corners = np.array(
        [[p.x_min + m, p.y_min + m], [p.x_min + m, p.y_max - m], [p.x_max - m, p.y_min + m], [p.x_max - m, p.y_max - m]]
    )
    c_corner = corners @ cross  # the swept area is the area shrunk by the reversal margin
    c_path = path @ cross
    edges = np.arange(c_corner.min() + 5.0, c_corner.max() - 5.0, 2.0)
    visited = [np.any(np.abs(c_path - c) < 1.0) for c in edges]
    assert all(visited), f"cross-flow positions never visited: {edges[~np.array(visited)]}"


@pytest.mark.parametrize("angle", FLOW_ANGLES)
def test_find_plume_progresses_upflow_to_the_edge_then_back_downflow(vehicle_cls, flow, angle):
    path = _sweep(vehicle_cls, flow, angle)
    p = FindPlumeParams()
    a = math.radians(angle)
    up = np.array([-math.cos(a), -math.sin(a)])
    corners = np.array([[p.x_min, p.y_min], [p.x_min, p.y_max], [p.x_max, p.y_min], [p.x_max, p.y_max]])
    s = path @ up
    s_hi, s_lo = (corners @ up).max(), (corners @ up).min()
    k_top = int(np.argmax(s >= s_hi - 15.0))
    assert s[k_top] >= s_hi - 15.0, "never reached the up-flow edge"
    assert s[k_top:].min() <= s_lo + 15.0, "never swept back down-flow"


@pytest.mark.parametrize("angle", FLOW_ANGLES)
def test_find_plume_legs_are_cross_flow_tilted_upflow_for_rotated_flow(vehicle_cls, flow, upflow, angle):
    fp = FindPlume()
    veh = vehicle_cls(50.0, 0.0)
    cmd = fp.step(veh.sense(0.0, flow(angle)))
    rel = abs(math.degrees(wrap_angle(cmd.heading - upflow(angle))))
    assert rel == pytest.approx(90.0 - math.degrees(fp.params.sweep_angle), abs=1e-6)  # 0.2618 rad = 15°
    assert fp.params.sweep_angle == pytest.approx(math.radians(15.0), abs=1e-4)


def test_find_plume_uses_filtered_flow_not_a_single_noisy_sample(vehicle_cls, flow, upflow):
    fp = FindPlume()
    veh = vehicle_cls(50.0, 0.0)
    for k in range(100):
        fp.step(veh.sense(k * 0.1, flow(0.0)))
    # one wildly wrong sample (flow reversed) barely moves the heading
    cmd = fp.step(veh.sense(10.0, flow(180.0)))
    rel = abs(math.degrees(wrap_angle(cmd.heading - upflow(0.0))))
    assert rel == pytest.approx(75.0, abs=5.0)
