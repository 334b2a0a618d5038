"""What an agent commands at a control tick, checked in one place: (heading, speed).

``cpt/PlumeTracing-v0`` and a policy run as a layer (:mod:`cpt_gym.policy`) both turn an action
into the (heading, speed) the vehicle follows with :func:`command`, so an action the environment
refuses is refused on the vehicle too, in the same line, and one it accepts is followed as given
(no clipping: ``gymnasium.wrappers.ClipAction`` clips a policy's output where that is wanted).
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

__all__ = ["ENV_ID", "EnvInputError", "action_space", "command"]

ENV_ID = "cpt/PlumeTracing-v0"


class EnvInputError(ValueError):
    """Bad input to the environment (an action, a seed, an option): one line saying what is allowed."""

    def __init__(self, message: str):
        super().__init__(f"{ENV_ID}: {message}")


def action_space(max_speed: float) -> spaces.Box:
    """(heading rad ENU in [−π, π], speed m/s in [0, ``max_speed``], the scenario's ``vehicle.max_speed``)."""
    return spaces.Box(np.array([-math.pi, 0.0]), np.array([math.pi, max_speed]), dtype=np.float64)


def command(action, low: list[float], high: list[float]) -> tuple[float, float]:
    """(heading, speed) of an action inside the box [``low``, ``high``] (the action space's bounds as
    lists), or :class:`EnvInputError`, one line saying what is wrong."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise EnvInputError(f"action {action!r:.80}: expected [heading rad, speed m/s]") from None
    if a.shape != (2,):
        raise EnvInputError(f"action of shape {a.shape}: expected shape (2,), [heading rad, speed m/s]")
    h, v = a.tolist()
    if low[0] <= h <= high[0] and low[1] <= v <= high[1]:
        return h, v
    raise EnvInputError(f"action [{h!r}, {v!r}] is outside the action space: heading {low[0]:.4f} .. "
                        f"{high[0]:.4f} rad, speed {low[1]:g} .. {high[1]:g} m/s (NaN and inf are refused; "
                        "gymnasium.wrappers.ClipAction clips a policy's output)")
