"""The plume replica equals the simulator's world at the same ROS time, whatever the vehicle did."""

from __future__ import annotations

import numpy as np

from cpt_sim.core.pipeline import SimMission, SimParams
from cpt_viz.core.world_view import WorldView


def test_replica_filaments_and_flow_equal_the_simulated_mission():
    p = SimParams(seed=5)
    sim = SimMission(p)
    view = WorldView(p)
    for k in range(60):  # 6 s of a mission with a turning vehicle
        tick = sim.sense()
        sim.advance(0.3 * k, 2.0)
    t = sim.sense().t
    assert view.advance_to(t) and not view.advance_to(t)  # never backwards, never twice
    assert view.t_ros == t
    fx, fy, r2 = sim.world.filaments()
    vx, vy, peak = view.filaments()
    assert fx.size > 100
    np.testing.assert_array_equal(vx, fx)
    np.testing.assert_array_equal(vy, fy)
    q = p.world.plume.q
    np.testing.assert_allclose(peak, q / ((2 * np.pi) ** 1.5 * r2 ** 1.5))
    gx, gy, u, v = view.flow_grid(5)
    su, sv = sim.world.flow_at(gx, gy)
    np.testing.assert_array_equal(u, su)
    np.testing.assert_array_equal(v, sv)
    assert tick is not None
