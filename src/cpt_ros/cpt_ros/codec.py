"""Message <-> core type conversions, one function pair per message, for every node and bag reader.

Everything a cpt node publishes or reads goes through here, so a value crosses the wire the same
way in the simulator, the behaviors, Declare-Source, the launcher and the bag tools. Stamps are
integer nanoseconds (``cpt_ros.wire``); poses are REP-103 ENU in frame ``map`` with the body frame
``base_link`` (REP-105); yaw travels as a z-rotation quaternion.

Decoders are duck-typed on purpose: a bag recorded with an older definition (e.g. an Lcdp without
``first_detection``) decodes with its own schema into an object that lacks the new fields, and
still converts (the missing field takes its "unknown" value).
"""

from __future__ import annotations

import math

from geometry_msgs.msg import Point, PointStamped, PoseStamped, TwistStamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Header

from cpt_interfaces.msg import Concentration, GuidanceCommand, SourceIdentificationZone, SourceVerification
from cpt_interfaces.msg import Lcdp as LcdpMsg
from cpt_ros.types import Command, Lcdp
from cpt_ros.wire import from_ns, ns_to_stamp, quaternion_from_yaw, stamp_to_ns, to_ns, yaw_from_orientation

MAP = "map"
BASE_LINK = "base_link"


def time_ns(t) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return stamp_to_ns(t.sec, t.nanosec)


def msg_ns(msg) -> int:
    """Integer nanoseconds of a message's header stamp."""
    return time_ns(msg.header.stamp)


def set_stamp(t, ns: int) -> None:
    """Write integer nanoseconds into a builtin_interfaces/Time in place."""
    t.sec, t.nanosec = ns_to_stamp(ns)


def header(stamp_ns: int, frame_id: str = MAP) -> Header:
    h = Header(frame_id=frame_id)
    set_stamp(h.stamp, stamp_ns)
    return h


# -- cpt_interfaces/GuidanceCommand <-> Command ----------------------------------------------------
def command_to_msg(cmd: Command, stamp_ns: int, frame_id: str = MAP) -> GuidanceCommand:
    return GuidanceCommand(header=header(stamp_ns, frame_id), behavior=cmd.behavior, active=bool(cmd.active),
                           heading=float(cmd.heading), speed=float(cmd.speed))


def command_from_msg(msg: GuidanceCommand, name: str | None = None) -> Command:
    """The Command of a message; ``name`` (the topic's layer) wins over the message's own field."""
    return Command(name or msg.behavior, bool(msg.active), float(msg.heading), float(msg.speed))


# -- cpt_interfaces/Lcdp <-> Lcdp --------------------------------------------------------------------
def lcdp_to_msg(lcdp: Lcdp, emitted_ns: int) -> LcdpMsg:
    """header.stamp = T_last, ``emitted`` = the tick at which contact had been lost for λ s,
    ``first_detection`` = T_first (0 = unknown)."""
    msg = LcdpMsg(header=header(to_ns(lcdp.t_last)))
    msg.point.x, msg.point.y = float(lcdp.x), float(lcdp.y)
    msg.flow.x = float(lcdp.flow_u) if math.isfinite(lcdp.flow_u) else math.nan
    msg.flow.y = float(lcdp.flow_v) if math.isfinite(lcdp.flow_v) else math.nan
    set_stamp(msg.emitted, emitted_ns)
    if math.isfinite(lcdp.t_first):
        set_stamp(msg.first_detection, to_ns(lcdp.t_first))
    return msg


def lcdp_from_msg(msg, receipt_ns: int | None = None) -> tuple[int, Lcdp]:
    """(emitted ns, Lcdp). ``emitted`` 0 or absent (an older definition) -> ``receipt_ns`` or T_last;
    ``first_detection`` 0, absent or after T_last -> NaN (unknown); an absent ``flow`` -> NaN."""
    t_last_ns = msg_ns(msg)
    emitted = time_ns(msg.emitted) if hasattr(msg, "emitted") else 0
    emitted = emitted or (receipt_ns if receipt_ns is not None else t_last_ns)
    first_ns = time_ns(msg.first_detection) if hasattr(msg, "first_detection") else 0
    t_first = from_ns(first_ns) if 0 < first_ns <= t_last_ns else math.nan
    flow = (float(msg.flow.x), float(msg.flow.y)) if hasattr(msg, "flow") else (math.nan, math.nan)
    return emitted, Lcdp(from_ns(t_last_ns), float(msg.point.x), float(msg.point.y), *flow, t_first)


# -- cpt_interfaces/Concentration ------------------------------------------------------------------
def concentration_to_msg(value: float, variance: float, stamp_ns: int, frame_id: str = BASE_LINK) -> Concentration:
    return Concentration(header=header(stamp_ns, frame_id), concentration=float(value), variance=float(variance))


def concentration_from_msg(msg: Concentration) -> tuple[int, float]:
    return msg_ns(msg), float(msg.concentration)


# -- cpt_interfaces/SourceIdentificationZone -------------------------------------------------------
def zone_to_msg(zone, stamp_ns: int) -> SourceIdentificationZone:
    """From a declarator's ``zone()`` (x/y bounds, diameter, eps_t, declared, lcdps, source)."""
    m = SourceIdentificationZone(header=header(stamp_ns), x_min=zone.x_min, x_max=zone.x_max, y_min=zone.y_min,
                                 y_max=zone.y_max, diameter=zone.diameter, eps_t=float(zone.eps_t),
                                 declared=bool(zone.declared))
    m.lcdps = [Point(x=p.x, y=p.y) for p in zone.lcdps]
    if zone.source is not None:
        m.source.x, m.source.y = zone.source
    return m


def zone_from_msg(msg: SourceIdentificationZone) -> dict:
    return {"t": from_ns(msg_ns(msg)), "x": (msg.x_min, msg.x_max), "y": (msg.y_min, msg.y_max),
            "diameter": msg.diameter, "eps_t": msg.eps_t, "declared": bool(msg.declared),
            "lcdps": [(p.x, p.y) for p in msg.lcdps], "source": (msg.source.x, msg.source.y)}


# -- cpt_interfaces/SourceVerification -------------------------------------------------------------
def verification_to_msg(verdict, pattern_rgb, blob_uv: tuple[float, float], hdr: Header) -> SourceVerification:
    """From a ``cpt_vision.core.verify.Verdict``; ``blob_uv`` = the blob centroid (NaN if none), px."""
    u, v = blob_uv
    return SourceVerification(header=hdr, verified=bool(verdict.verified), confidence=float(verdict.confidence),
                              matched_fraction=float(verdict.matched_fraction),
                              pattern_rgb=[int(c) for c in pattern_rgb], blob_area_px=int(verdict.blob_area_px),
                              blob_u=float(u), blob_v=float(v))


def verification_from_msg(msg: SourceVerification) -> dict:
    return {"verified": bool(msg.verified), "confidence": float(msg.confidence),
            "matched_fraction": float(msg.matched_fraction), "blob_area_px": int(msg.blob_area_px)}


# -- geometry_msgs/PointStamped: the declared source ------------------------------------------------
def path_to_msg(points, stamp_ns: int) -> Path:
    """A planned path (x, y) m in map as nav_msgs/Path; every pose stamped with the plan's tick."""
    msg = Path(header=header(stamp_ns))
    for x, y in points:
        pose = PoseStamped(header=msg.header)
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def path_from_msg(msg: Path) -> list[tuple[float, float]]:
    """The (x, y) of a nav_msgs/Path's poses; non-finite points are left out."""
    out = []
    for pose in msg.poses:
        x, y = pose.pose.position.x, pose.pose.position.y
        if math.isfinite(x) and math.isfinite(y):
            out.append((float(x), float(y)))
    return out


def point_to_msg(x: float, y: float, stamp_ns: int) -> PointStamped:
    msg = PointStamped(header=header(stamp_ns))
    msg.point.x, msg.point.y = float(x), float(y)
    return msg


def point_from_msg(msg: PointStamped) -> tuple[int, float, float]:
    return msg_ns(msg), float(msg.point.x), float(msg.point.y)


# -- nav_msgs/Odometry (map -> base_link) ----------------------------------------------------------
def odom_to_msg(stamp_ns: int, x: float, y: float, yaw: float, vx: float, vy: float) -> Odometry:
    """Pose in ``map``; the twist in the child frame ``base_link`` (REP-105), from the ground velocity."""
    odom = Odometry(header=header(stamp_ns), child_frame_id=BASE_LINK)
    pos, q = odom.pose.pose.position, odom.pose.pose.orientation
    pos.x, pos.y = float(x), float(y)
    q.x, q.y, q.z, q.w = quaternion_from_yaw(yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    odom.twist.twist.linear.x = c * vx + s * vy
    odom.twist.twist.linear.y = -s * vx + c * vy
    return odom


def odom_from_msg(msg: Odometry) -> tuple[int, float, float, float] | None:
    """(stamp ns, x, y, yaw) or None for a non-finite pose or an orientation that is not a rotation
    (``wire.yaw_from_orientation``)."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    yaw = yaw_from_orientation(q.x, q.y, q.z, q.w)
    if yaw is None or not (math.isfinite(p.x) and math.isfinite(p.y)):
        return None
    return msg_ns(msg), p.x, p.y, yaw


# -- geometry_msgs/TwistStamped: the measured current (water velocity in map) ----------------------
def current_to_msg(stamp_ns: int, u: float, v: float) -> TwistStamped:
    msg = TwistStamped(header=header(stamp_ns))
    msg.twist.linear.x, msg.twist.linear.y = float(u), float(v)
    return msg


def current_from_msg(msg: TwistStamped) -> tuple[int, float, float] | None:
    """(stamp ns, u, v) or None for a non-finite velocity."""
    u, v = msg.twist.linear.x, msg.twist.linear.y
    if not (math.isfinite(u) and math.isfinite(v)):
        return None
    return msg_ns(msg), u, v


# -- sensor_msgs/LaserScan: the sonar ----------------------------------------------------------------
def scan_to_msg(stamp_ns: int, angle_min: float, angle_increment: float, ranges, range_min: float,
                range_max: float, scan_time: float) -> LaserScan:
    """A forward sonar scan in ``base_link``; ranges from the vehicle, +inf = no return (REP-117)."""
    ranges = list(ranges)
    msg = LaserScan(header=header(stamp_ns, BASE_LINK))
    msg.angle_min = float(angle_min)
    msg.angle_increment = float(angle_increment)
    msg.angle_max = float(angle_min + (len(ranges) - 1) * angle_increment)  # the last beam
    msg.scan_time = float(scan_time)
    msg.range_min, msg.range_max = float(range_min), float(range_max)
    msg.ranges = [float(r) for r in ranges]  # float32 on the wire
    return msg


def scan_from_msg(msg: LaserScan):
    """LaserScan -> (``SonarScan`` fields (angle_min, increment, ranges, range_max) or None, why it was
    rejected, per-kind counts of odd beams).

    REP-117: +inf = no return; NaN = no return (an erroneous beam, counted); -inf = closer than
    range_min (used as range_min, counted); a negative finite range is an invalid beam (NaN, counted).
    Unusable geometry (non-finite angles or range_max, increment <= 0, range_max <= 0, a ranges
    length that does not match angle_min..angle_max by more than one beam, no beams) is rejected.
    """
    a0, a1, inc, rmin, rmax = msg.angle_min, msg.angle_max, msg.angle_increment, msg.range_min, msg.range_max
    if not all(math.isfinite(v) for v in (a0, a1, inc, rmax)):
        return None, "non-finite angle_min/angle_max/angle_increment/range_max", {}
    if inc <= 0.0:
        return None, f"angle_increment {inc:g} <= 0", {}
    if rmax <= 0.0:
        return None, f"range_max {rmax:g} <= 0", {}
    n = len(msg.ranges)
    expected = (a1 - a0) / inc + 1.0
    if n == 0 or abs(n - expected) > 1.0 + 1e-6:
        return None, f"{n} ranges for {expected:.0f} beams (angle_min..angle_max)", {}
    rmin = rmin if math.isfinite(rmin) and 0.0 <= rmin <= rmax else 0.0
    odd = {"NaN (no return)": 0, "-inf (too close, as range_min)": 0, "negative (ignored)": 0}
    ranges = []
    for r in msg.ranges:
        r = float(r)
        if math.isnan(r):
            odd["NaN (no return)"] += 1
        elif r == -math.inf:
            odd["-inf (too close, as range_min)"] += 1
            r = rmin
        elif r < 0.0:
            odd["negative (ignored)"] += 1
            r = math.nan
        ranges.append(r)
    return (float(a0), float(inc), tuple(ranges), float(rmax)), None, {k: v for k, v in odd.items() if v}
