"""A replica of the simulated plume and flow, for pictures: the simulator's tick never pays for them.

The world's flow and filaments depend only on the world parameters and the mission seed — not on the
vehicle's path or how time is chunked (``cpt_sim.core.world``; tested there) — so a second
``World`` built like ``SimMission`` builds its own, advanced to the ROS time of each tick, has
bit-identical filaments and flow (tested). The visualisation node runs it in its own process, off
the lockstep's critical path, instead of asking the simulator to publish its state.
"""

from __future__ import annotations

import math

import numpy as np

from cpt_sim.core.pipeline import SimParams
from cpt_sim.core.world import World

__all__ = ["WorldView"]

_INV_2PI_32 = 1.0 / (2.0 * math.pi) ** 1.5


class WorldView:
    """The plume and flow of a mission's world at any ROS time (s, the simulator's clock)."""

    def __init__(self, params: SimParams):
        self.params = params
        self.world = World(params.world, np.random.default_rng(params.seed))  # as SimMission
        self.t0 = params.world.spin_up_s
        self._spun = False

    def advance_to(self, t_ros: float) -> bool:
        """Step the replica to ROS time ``t_ros`` (never backwards); True if it moved."""
        if not self._spun:
            self._spun = True
            self.world.spin_up()
        steps = int(round((t_ros - self.t0 - self.world.t) / self.world.dt))
        if steps <= 0:
            return False
        self.world.advance(steps * self.world.dt)
        return True

    @property
    def t_ros(self) -> float:
        return self.t0 + self.world.t

    def filaments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of the live filaments: x, y (m) and each one's peak concentration Q/((2π)^{3/2} R³)."""
        fx, fy, r2 = self.world.filaments()
        peak = self.params.world.plume.q * _INV_2PI_32 / (r2 * np.sqrt(r2))
        return fx.copy(), fy.copy(), peak

    def flow_grid(self, n: int = 11) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, u, v) of the true water velocity on an n × n grid over the area (m, m/s)."""
        a = self.params.world.area
        gx, gy = np.meshgrid(np.linspace(a.x[0], a.x[1], n), np.linspace(a.y[0], a.y[1], n))
        u, v = self.world.flow_at(gx, gy)
        return gx.ravel(), gy.ravel(), np.asarray(u).ravel(), np.asarray(v).ravel()
