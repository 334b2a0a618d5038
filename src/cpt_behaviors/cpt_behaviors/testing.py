"""A point vehicle and uniform flows for closed-loop tests of any package's layers (like ``numpy.testing``).

ROS-free and pytest-free: each package's test/conftest.py hands these to its tests as fixtures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cpt_behaviors.core.geometry import wrap_angle
from cpt_behaviors.core.types import Command, Sensing


@dataclass
class PointVehicle:
    """Kinematic point vehicle: moves at the commanded speed over ground along its yaw, m, s, rad."""

    x: float
    y: float
    yaw: float = 0.0
    max_turn_rate: float = math.inf

    def apply(self, cmd: Command, dt: float) -> None:
        if cmd.active:
            # every closed-loop test also checks that no behavior ever bids a non-finite command
            assert math.isfinite(cmd.heading) and math.isfinite(cmd.speed) and cmd.speed >= 0.0, cmd
            err = wrap_angle(cmd.heading - self.yaw)
            lim = self.max_turn_rate * dt
            self.yaw = wrap_angle(self.yaw + max(-lim, min(lim, err)))
            self.x += cmd.speed * dt * math.cos(self.yaw)
            self.y += cmd.speed * dt * math.sin(self.yaw)

    def sense(self, t: float, flow: tuple[float, float], concentration: float = 0.0) -> Sensing:
        return Sensing(t, self.x, self.y, self.yaw, flow[0], flow[1], concentration)


def flow_at(angle_deg: float, speed: float = 2.0) -> tuple[float, float]:
    """Uniform flow of ``speed`` m/s towards ``angle_deg`` (ENU)."""
    a = math.radians(angle_deg)
    return speed * math.cos(a), speed * math.sin(a)


def upflow_of(angle_deg: float) -> float:
    """Up-flow heading (into the flow), rad."""
    return wrap_angle(math.radians(angle_deg) + math.pi)
