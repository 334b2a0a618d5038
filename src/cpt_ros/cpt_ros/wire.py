"""How values cross the ROS wire, as pure functions both sides share.

The in-process runner passes every sensor value through these same conversions, so a behavior
sees bit-identical inputs whether it runs in one loop or as a node fed by topics (lockstep
equivalence, docs/architecture.md). Times on the wire are integer nanoseconds
(builtin_interfaces/Time); yaw travels as a z-rotation quaternion (nav_msgs/Odometry); sonar
angles and ranges are float32 (sensor_msgs/LaserScan).
"""

from __future__ import annotations

import math
from array import array

from cpt_ros.types import Sensing

NS_PER_S = 1_000_000_000


def to_ns(t: float) -> int:
    """Seconds -> integer nanoseconds (the stamp a publisher writes)."""
    return int(round(t * NS_PER_S))


def from_ns(ns: int) -> float:
    """Integer nanoseconds -> seconds (what a subscriber reads)."""
    return ns / NS_PER_S


def stamp_to_ns(sec: int, nanosec: int) -> int:
    return int(sec) * NS_PER_S + int(nanosec)


def ns_to_stamp(ns: int) -> tuple[int, int]:
    """Nanoseconds -> (sec, nanosec) of builtin_interfaces/Time (nanosec in [0, 1e9))."""
    return divmod(int(ns), NS_PER_S)


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` rad about +z (REP-103)."""
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rad, ENU, in (-pi, pi]) of a quaternion; roll/pitch are ignored (2-D problem)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


#: a received orientation is used if its quaternion's norm is within these bounds (then normalised): an
#: unset (all-zero) or garbage quaternion would otherwise read as some heading
QUATERNION_NORM = (0.5, 2.0)
#: closer to 1 than this, a norm is left as it is (the runner's and the nodes' yaw stay bit-identical)
_UNIT_TOL = 1e-9


def yaw_from_orientation(x: float, y: float, z: float, w: float) -> float | None:
    """Yaw (rad) of a received orientation, or None if it is not a rotation: non-finite, or its norm
    (computed scaled by the largest component, so 1e200 components do not overflow) outside
    ``QUATERNION_NORM``. Every node and the in-process runner read orientations through this."""
    # written out, no generators: every tick of the runner and of the environment reads its yaw here
    # (the same operations in the same order as a sum over (x, y, z, w): the same bits)
    x, y, z, w = float(x), float(y), float(z), float(w)
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z) and math.isfinite(w)):
        return None
    m = max(abs(x), abs(y), abs(z), abs(w))
    if m == 0.0:
        return None
    norm = m * math.sqrt((x / m) ** 2 + (y / m) ** 2 + (z / m) ** 2 + (w / m) ** 2)
    lo, hi = QUATERNION_NORM
    if not lo <= norm <= hi:
        return None
    if abs(norm - 1.0) > _UNIT_TOL:
        x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return yaw_from_quaternion(x, y, z, w)


def sensing_over_wire(t: float, x: float, y: float, yaw: float, flow_u: float, flow_v: float,
                      concentration: float) -> Sensing:
    """The Sensing a behavior node builds from messages carrying these values.

    Fills the frozen instance's dict directly, as ``cpt_sim.core.sensors.readings_from`` does: the
    dataclass __init__ (one object.__setattr__ a field) cost more than the conversions; Sensing has
    no __post_init__ to skip."""
    s = object.__new__(Sensing)
    s.__dict__.update(t=from_ns(to_ns(t)), x=x, y=y, yaw=yaw_from_orientation(*quaternion_from_yaw(yaw)),
                      flow_u=flow_u, flow_v=flow_v, concentration=concentration)
    return s


def scan_over_wire(angle_min: float, angle_increment: float, ranges, range_max: float
                   ) -> tuple[float, float, tuple[float, ...], float]:
    """(angle_min, angle_increment, ranges, range_max) as a sensor_msgs/LaserScan carries them:
    float32 fields (rclpy stores ``ranges`` as ``array('f')``), read back as Python floats — what
    Avoid-Obstacle's node builds its ``SonarScan`` from (+inf and NaN survive)."""
    a0, inc, rmax = array("f", (angle_min, angle_increment, range_max))
    return a0, inc, tuple(array("f", ranges)), rmax
