"""Simulated sensors: fluorometer, current meter, navigation (sampled in
:func:`cpt_sim.core.kernels.sample_sensors`).

Each sensor samples every ``round(1 / (rate · dt))`` steps of mission time (t = 0 included) and
holds its value until the next sample; the reading carries the sample's stamp.

- fluorometer: C at the vehicle + N(0, std²), clipped ≥ 0. No threshold: the binary detector of
  the paper (Sec. III-A) belongs to the consumers.
- current meter: water velocity (u, v) at the vehicle, map frame, + white N(0, std²) per axis.
- navigation: x, y, yaw and ground velocity (vx, vy), each + optional N(0, std²).

Noise comes from a stream separate from the plume's, and every sample consumes the same
number of normals whatever the stds, so changing a sensor's noise never changes the plume.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cpt_sim.core import kernels as kn
from cpt_sim.core.params import SensorParams


class Readings(NamedTuple):
    """Latest sensor samples at mission time ``t`` (s). Units: m, rad (ENU yaw), m/s; stamps in s.

    A NamedTuple (as VehicleState): one is made every tick, straight from the kernel's slots."""

    t: float
    x: float
    y: float
    yaw: float
    vx: float
    vy: float
    nav_stamp: float
    concentration: float
    conc_stamp: float
    flow_u: float
    flow_v: float
    flow_stamp: float


def fill_params(s: SensorParams, dt: float, P: np.ndarray, IP: np.ndarray) -> None:
    P[kn.P_CONC_STD] = s.fluorometer_noise_std
    P[kn.P_CUR_STD] = s.current_noise_std
    P[kn.P_NAV_STD] = s.nav_noise_std
    P[kn.P_YAW_STD] = s.nav_yaw_noise_std
    P[kn.P_VEL_STD] = s.nav_velocity_noise_std
    IP[kn.IP_CONC_EVERY] = max(1, int(round(1.0 / (s.fluorometer_rate * dt))))
    IP[kn.IP_CUR_EVERY] = max(1, int(round(1.0 / (s.current_rate * dt))))
    IP[kn.IP_NAV_EVERY] = max(1, int(round(1.0 / (s.nav_rate * dt))))


_MAKE = Readings._make


def readings_from(FS: np.ndarray) -> Readings:
    """Readings from the kernel's slots (t, then the 11 readings), in the fields' order."""
    return _MAKE(FS[kn.F_T: kn.F_RD + 11].tolist())
