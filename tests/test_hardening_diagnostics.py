"""/diagnostics stays the same size under any input: counters are keyed by reason, values are counts."""

from __future__ import annotations

import math

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy import create_node
from rclpy.serialization import serialize_message

from cpt_interfaces.msg import Concentration
from cpt_ros.diagnostics import MAX_KEYS, Diagnostics
from cpt_ros.sensors import SensorInput, adapter
from cpt_ros.types import IoParams
from cpt_ros.wire import ns_to_stamp

S = 1_000_000_000


def _flood(sensors: SensorInput, io: IoParams, now_ns: int, k: int) -> None:
    """One of every kind of bad message, each with values no earlier message had."""
    def stamp(msg, ns):
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns_to_stamp(ns)
        return msg

    fl, cu, od = adapter("fluorometer", io), adapter("current", io), adapter("odom", io)
    sensors._on_msg("fluorometer", fl, stamp(Concentration(concentration=math.nan, variance=float(k)), now_ns))
    sensors._on_msg("fluorometer", fl, stamp(Concentration(concentration=-math.inf), now_ns + k))
    sensors._on_msg("fluorometer", fl, stamp(Concentration(concentration=1e308), now_ns + k))  # calibrated: inf
    sensors._on_msg("fluorometer", fl, stamp(Concentration(concentration=0.1 * k), now_ns + (k + 10) * S))  # future
    o = stamp(Odometry(), now_ns - k - 1)  # behind the last accepted one
    o.pose.pose.orientation.w = 1.0
    sensors._on_msg("odom", od, o)
    o = stamp(Odometry(), now_ns)
    o.pose.pose.orientation.z = o.pose.pose.orientation.w = 1e200 * (k + 1)  # not a rotation
    sensors._on_msg("odom", od, o)
    o = stamp(Odometry(), now_ns)
    o.pose.pose.position.x = math.nan
    sensors._on_msg("odom", od, o)
    sensors._on_msg("current", cu, stamp(TwistStamped(), now_ns + (k + 2) * S))
    sensors._on_msg("current", cu, object())  # a message of another shape


def test_diagnostics_size_is_constant_under_a_flood_of_distinct_bad_values(ros_context):
    node = create_node("diag_size_probe", context=ros_context)
    try:
        io = IoParams(fluorometer_gain=10.0)
        diag = Diagnostics(node)
        sensors = SensorInput(node, diag, lambda s, ns: None, io)
        now = node.get_clock().now().nanoseconds
        o = Odometry()
        o.header.stamp.sec, o.header.stamp.nanosec = ns_to_stamp(now)
        o.pose.pose.orientation.w = 1.0
        sensors._on_msg("odom", adapter("odom", io), o)  # one good sample: "went backwards" has a reference
        for k in range(30):  # every reason once (a re-sync after 20 backward stamps in a row, too)
            _flood(sensors, io, now, k)
        first = serialize_message(diag.array())
        keys = set(diag.counts)
        for k in range(30, 3000):
            _flood(sensors, io, now, k)
        last = serialize_message(diag.array())
        assert set(diag.counts) == keys, set(diag.counts) ^ keys  # the same reasons, whatever the values
        assert len(keys) <= MAX_KEYS and not any(ch.isdigit() for key in keys for ch in key), keys
        assert all(n >= 2800 for key, n in diag.counts.items() if key.startswith("rejected")), diag.counts
        # only the counts' digits grew (30 -> 6000: at most 2 more characters per key, which CDR's
        # 4-byte string alignment can round up to 4 more bytes)
        assert len(first) <= len(last) <= len(first) + 4 * len(keys), (len(first), len(last))
        assert {"rejected nav/odom: orientation not a unit quaternion", "rejected nav/odom: stamp went backwards",
                "rejected sensors/fluorometer: stamp ahead of the clock",
                "rejected sensors/current: stamp ahead of the clock"} <= keys, keys
    finally:
        node.destroy_node()


def test_a_key_past_the_limit_is_counted_under_one_overflow_key(ros_context):
    node = create_node("diag_overflow_probe", context=ros_context)
    try:
        diag = Diagnostics(node)
        for k in range(MAX_KEYS * 3):
            diag.count(f"reason {k}")
        assert len(diag.counts) == MAX_KEYS + 1 and sum(diag.counts.values()) == MAX_KEYS * 3
    finally:
        node.destroy_node()
