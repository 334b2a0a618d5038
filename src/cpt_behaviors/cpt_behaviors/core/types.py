"""Core data types shared by the behaviors, the arbiter and the mission runner.

All quantities are SI, in the ``map`` frame (REP-103 ENU: x east, y north, yaw 0 = +x, counter-clockwise
positive). The types are frozen so a tick's sensing or command can be shared without copies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["BEHAVIOR_NAMES", "Command", "DetectionParams", "Lcdp", "Sensing"]

#: Behavior names, in the default subsumption order low → high (see ``arbiter.DEFAULT_PRIORITY``).
BEHAVIOR_NAMES = (
    "find_plume",
    "maintain_plume",
    "reacquire_plume",
    "plume_map",
    "declare_source",
    "avoid_obstacle",
)


@dataclass(frozen=True)
class Sensing:
    """What a behavior sees at one control tick (all measured, never ground truth).

    Attributes
    ----------
    t : mission time, s.
    x, y : vehicle position from navigation, m.
    yaw : vehicle heading, rad, ENU.
    flow_u, flow_v : measured water velocity at the vehicle (current meter, noisy), m/s.
    concentration : fluorometer reading (>= 0), the simulator's concentration units.
    """

    t: float
    x: float
    y: float
    yaw: float
    flow_u: float
    flow_v: float
    concentration: float


@dataclass(frozen=True)
class Command:
    """A heading/speed command from one behavior (or the arbiter's output).

    ``active=False`` means the behavior does not bid this tick; heading and speed are then ignored.
    """

    behavior: str
    active: bool
    heading: float = 0.0
    speed: float = 0.0


@dataclass(frozen=True)
class Lcdp:
    """A last chemical detection point (LCDP, Li et al. Sec. III-B, Fig. 4).

    The point (x_last, y_last) where the vehicle last detected the plume, reported once contact has
    been lost for λ seconds.

    Attributes
    ----------
    t_last : T_last, time of the last detection, s.
    x, y : x_last, y_last, m.
    flow_u, flow_v : low-pass filtered measured flow at T_last, m/s (for up-flow-aware declarators).
    t_first : T_first, time of the first detection of this contact episode, s (NaN = unknown).
        T_last − T_first is how long the vehicle stayed in the plume: short near the source, where
        the plume is narrow, longer down-flow where it has spread (used by ``refined``).
    """

    t_last: float
    x: float
    y: float
    flow_u: float = math.nan
    flow_v: float = math.nan
    t_first: float = math.nan


@dataclass(frozen=True)
class DetectionParams:
    """The binary chemical detector and the contact-loss time shared by Maintain- and Reacquire-Plume.

    Attributes
    ----------
    threshold : detection when ``concentration > threshold`` (Sec. III-A "binary detector").
        Default 1.0: the concentration field (Q/((2π)^{3/2} R³), Q = 8.3e8 per filament) is many orders
        of magnitude above 1 inside a filament and falls off as a Gaussian outside, so the plume's
        extent is insensitive to the exact value; the scenario should set it to its sensor's threshold.
    lambda_s : λ, s, Track-Out duration after the last detection before contact counts as lost
        (an LCDP is emitted and Reacquire-Plume takes over). Default 2.0 s, the middle of the
        paper-family 1–3 s: shorter turns every intermittency gap inside the plume into an LCDP
        (LCDPs spread along the plume, slower declaration); longer carries the vehicle
        λ·speed = 4 m (at 2 m/s) past the plume's end before casting.
    """

    threshold: float = 1.0
    lambda_s: float = 2.0

    def detect(self, concentration: float) -> bool:
        """Binary detection (Sec. III-A): 1 if the concentration is above the threshold."""
        return concentration > self.threshold
