"""Core data types shared by the behaviors, the arbiter and the mission runner.

All quantities are SI, in the ``map`` frame (REP-103 ENU: x east, y north, yaw 0 = +x, counter-clockwise
positive). The types are frozen so a tick's sensing or command can be shared without copies.
"""

from __future__ import annotations

from dataclasses import dataclass

from cpt_ros.fields import check, spec

__all__ = ["Command", "DetectionParams", "Lcdp", "Sensing"]

# the data that crosses the wire is declared once, in the node kit (ROS-free module)
from cpt_ros.types import Command, Lcdp, Sensing  # noqa: E402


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

    threshold: float = spec(1.0, lo=0.0, hi=1e30)
    lambda_s: float = spec(2.0, lo=0.0, hi=1000.0, unit="s")

    def __post_init__(self):
        check(self)

    def detect(self, concentration: float) -> bool:
        """Binary detection (Sec. III-A): 1 if the concentration is above the threshold."""
        return concentration > self.threshold
