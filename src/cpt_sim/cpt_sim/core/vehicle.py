"""Kinematic vehicle following the guidance's heading and speed commands (Li et al., Sec. II).

Per step (:func:`cpt_sim.core.kernels.vehicle_step`): the yaw ψ turns toward the commanded
heading along the shorter way at ≤ ``max_turn_rate``; the speed s moves toward the command,
clipped to [0, ``max_speed``], at ≤ ``max_accel``; then

    ground mode:  ṗ = s (cos ψ, sin ψ)
    water mode:   ṗ = s (cos ψ, sin ψ) + (u, v)(p)     (current drift)

Yaw is ENU (REP-103): 0 = +x east, counter-clockwise positive, wrapped to [−π, π).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cpt_sim.core import kernels as kn
from cpt_sim.core.params import VehicleParams


class VehicleState(NamedTuple):
    """True vehicle state: position (m), yaw (rad, ENU), ground velocity (m/s); a tuple (x, y, yaw, vx, vy)."""

    x: float
    y: float
    yaw: float
    vx: float
    vy: float


def fill_params(v: VehicleParams, P: np.ndarray, IP: np.ndarray) -> None:
    P[kn.P_VMAX] = v.max_speed
    P[kn.P_TURN] = v.max_turn_rate
    P[kn.P_ACCEL] = v.max_accel
    IP[kn.IP_WATER] = 1 if v.speed_mode == "water" else 0
