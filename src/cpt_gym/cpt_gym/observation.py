"""What an agent observes at a control tick, built in one place from what a layer sees.

The observation is a function of the tick's :class:`~cpt_ros.types.Sensing` (the sensor readings as
they cross the ROS wire, exactly what every layer of the runner and of the node graph steps on) and
of one piece of memory, the time of the last detection. :class:`Observer` holds that memory and is
the only code that builds an observation: ``cpt/PlumeTracing-v0`` calls it on every tick, and a
trained policy run as a layer (:mod:`cpt_gym.policy`, docs/environment.md) calls the same object on the
Sensing its node receives, so the policy sees on the vehicle what it saw in training.

Keys (frames REP-103 ENU: x east, y north, yaw counter-clockwise from +x; SI units):

============================ ======= =====================================================================
key                          shape   value
============================ ======= =====================================================================
``concentration``            (1,)    fluorometer reading, the detection threshold's unit (simulator: ≥ 0)
``current``                  (2,)    measured water velocity (u, v) at the vehicle, map frame, m/s
``pose``                     (3,)    navigation x, y (m) and yaw (rad, in [−π, π])
``time_since_detection``     (1,)    s since the last reading above ``behaviors.threshold``; before the
                                     first one, s since the episode's first observation
============================ ======= =====================================================================
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from cpt_behaviors.core.types import DetectionParams
from cpt_ros.types import Sensing

__all__ = ["KEYS", "Observer", "observation_space"]

#: the observation's keys and sizes, in the order of :func:`observation_space`
KEYS: dict[str, int] = {"concentration": 1, "current": 2, "pose": 3, "time_since_detection": 1}

_INF = math.inf


def observation_space() -> spaces.Dict:
    """The Dict space of :class:`Observer`'s observations (float64: the readings bit for bit).

    Unbounded but for yaw and the time: a vehicle may leave the area, a calibrated fluorometer's
    noise may read slightly negative, and the current has no hard limit."""
    f8 = np.float64
    return spaces.Dict({
        "concentration": spaces.Box(-_INF, _INF, shape=(1,), dtype=f8),
        "current": spaces.Box(-_INF, _INF, shape=(2,), dtype=f8),
        "pose": spaces.Box(np.array([-_INF, -_INF, -math.pi]), np.array([_INF, _INF, math.pi]), dtype=f8),
        "time_since_detection": spaces.Box(0.0, _INF, shape=(1,), dtype=f8),
    })


class Observer:
    """Sensing -> observation, remembering the last detection (``DetectionParams.detect``).

    Call :meth:`reset` at the start of every episode (or mission), then the object once per tick,
    in tick order."""

    def __init__(self, detection: DetectionParams):
        self.detect = detection.detect
        self.t_last: float | None = None  # ROS time of the last detection, or of the first tick

    def reset(self) -> None:
        self.t_last = None

    def __call__(self, s: Sensing) -> dict[str, np.ndarray]:
        if self.t_last is None or self.detect(s.concentration):
            self.t_last = s.t
        # one new array per tick, handed out as views: an agent may keep every observation
        a = np.array((s.concentration, s.flow_u, s.flow_v, s.x, s.y, s.yaw, s.t - self.t_last))
        return {"concentration": a[0:1], "current": a[1:3], "pose": a[3:6], "time_since_detection": a[6:7]}
