"""Shared fixtures: a point vehicle that follows heading/speed commands (turn-rate limited)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from cpt_behaviors.core.geometry import wrap_angle
from cpt_behaviors.core.types import Command, Sensing


@dataclass
class PointVehicle:
    """Kinematic point vehicle: moves at the commanded speed over ground along its yaw (m, s, rad)."""

    x: float
    y: float
    yaw: float = 0.0
    max_turn_rate: float = 1.0

    def apply(self, cmd: Command, dt: float) -> None:
        if cmd.active:
            assert math.isfinite(cmd.heading) and math.isfinite(cmd.speed) and cmd.speed >= 0.0, cmd
            err = wrap_angle(cmd.heading - self.yaw)
            lim = self.max_turn_rate * dt
            self.yaw = wrap_angle(self.yaw + max(-lim, min(lim, err)))
            self.x += cmd.speed * dt * math.cos(self.yaw)
            self.y += cmd.speed * dt * math.sin(self.yaw)

    def sense(self, t: float, flow: tuple[float, float], concentration: float = 0.0) -> Sensing:
        return Sensing(t, self.x, self.y, self.yaw, flow[0], flow[1], concentration)


@pytest.fixture
def vehicle_cls():
    return PointVehicle
