"""ROS-free algorithms of cpt_behaviors (numpy only; never imports rclpy).

Each behavior is a class built from a frozen params dataclass with ``step(Sensing) -> Command`` and
``reset()``; the arbiter core picks the winning command (subsumption, Li et al. Sec. II).
"""

from .arbiter import STOP, Arbiter, ArbiterInput, ArbiterLock, ArbiterParams, ArbiterResult
from .declare_source import DeclareSource, DeclareSourceParams
from .find_plume import FindPlume, FindPlumeParams
from .geometry import FlowFilter, wrap_angle
from .maintain_plume import MaintainPlume, MaintainPlumeParams
from .reacquire_plume import ReacquirePlume, ReacquirePlumeParams
from .types import Command, DetectionParams, Lcdp, Sensing

__all__ = [
    "STOP",
    "Arbiter",
    "ArbiterInput",
    "ArbiterLock",
    "ArbiterParams",
    "ArbiterResult",
    "Command",
    "DeclareSource",
    "DeclareSourceParams",
    "DetectionParams",
    "FindPlume",
    "FindPlumeParams",
    "FlowFilter",
    "Lcdp",
    "MaintainPlume",
    "MaintainPlumeParams",
    "ReacquirePlume",
    "ReacquirePlumeParams",
    "Sensing",
    "wrap_angle",
]
