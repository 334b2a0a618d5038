"""When the simulated camera fires for Source-Verification, shared by the runner and the sim node.

With ``mission.visit_declared`` the vehicle visits the declared point after the declaration; the
camera takes one picture at the first control tick that is at least ``settle_s`` after the
declaration (so the runner and the graph, where the declaration travels over a topic, pick the
same tick) and at which the true vehicle is within ``trigger_radius`` of the declared point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpt_ros.fields import check, spec


@dataclass(frozen=True)
class CameraTriggerParams:
    """When the Source-Verification camera fires (scenario ``camera``, ``mission.visit_declared``).

    Attributes
    ----------
    enabled : take the picture at all (the paper scenario does not visit the declared point).
    trigger_radius : m, fire within this distance of the declared point. Default 1.5 (> the 1 m
        visit radius of behaviors.declare_source.declared_radius).
    settle_s : s after the declaration before the camera may fire (>= a few control ticks).
    turbidity : water turbidity of the rendered scene, >= 0 (0 clear, 1 murky).
    """

    enabled: bool = spec(False)
    trigger_radius: float = spec(1.5, lo=0.0, hi=100.0, unit="m")
    settle_s: float = spec(1.0, lo=0.0, hi=1e4, unit="s")
    turbidity: float = spec(0.2, lo=0.0, hi=10.0)

    def __post_init__(self):
        check(self)


class CameraTrigger:
    def __init__(self, params: CameraTriggerParams):
        self.p = params
        self.fired = False

    def check(self, t: float, x: float, y: float, declaration: tuple[float, float, float] | None) -> bool:
        """True once: at this tick (time t, true position x, y) the camera should fire."""
        if not self.p.enabled or self.fired or declaration is None:
            return False
        td, dx, dy = declaration
        if t < td + self.p.settle_s or math.hypot(x - dx, y - dy) > self.p.trigger_radius:
            return False
        self.fired = True
        return True


def take_picture(world, params: CameraTriggerParams, seed: int):
    """Render the camera frame now (camera noise from its own stream of the mission seed)."""
    from cpt_sim.core.camera import CameraParams, CameraScene, render_view

    return render_view(world, CameraParams(), CameraScene(turbidity=params.turbidity),
                       rng=np.random.default_rng([int(seed), 0xCA3E7A]))
