"""Every message conversion round-trips, and the runner's wire forms equal what the nodes decode."""

from __future__ import annotations

import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from cpt_ros import codec, wire
from cpt_ros.types import Command, Lcdp


def _wire(msg):
    """Through CDR, as a subscriber in another process receives it."""
    return deserialize_message(serialize_message(msg), type(msg))


def test_runner_sensing_equals_what_a_node_decodes_from_the_simulators_messages():
    t, x, y, yaw, u, v, c = 130.1, 12.5, -3.25, 2.9, 1.9, -0.2, 7.5
    ns = wire.to_ns(t)
    _, ox, oy, oyaw = codec.odom_from_msg(_wire(codec.odom_to_msg(ns, x, y, yaw, 2.0, 0.1)))
    _, cu, cv = codec.current_from_msg(_wire(codec.current_to_msg(ns, u, v)))
    cns, cc = codec.concentration_from_msg(_wire(codec.concentration_to_msg(c, 0.0, ns)))
    s = wire.sensing_over_wire(t, x, y, yaw, u, v, c)
    assert (s.t, s.x, s.y, s.yaw, s.flow_u, s.flow_v, s.concentration) == (
        wire.from_ns(cns), ox, oy, oyaw, cu, cv, cc)


def test_runner_scan_equals_what_the_avoid_node_decodes_from_the_laserscan():
    ranges = [math.inf, 12.3456789, 0.5, math.nan, 29.99]
    msg = _wire(codec.scan_to_msg(5, -1.5708, 0.05236, ranges, 0.5, 30.0, 0.1))
    fields, why, odd = codec.scan_from_msg(msg)
    assert why is None and odd == {"NaN (no return)": 1}
    a0, inc, r, rmax = wire.scan_over_wire(-1.5708, 0.05236, ranges, 30.0)
    assert fields[:2] == (a0, inc) and fields[3] == rmax
    assert all((p == q) or (math.isnan(p) and math.isnan(q)) for p, q in zip(fields[2], r, strict=True))


def test_lcdp_round_trip_keeps_t_first_emitted_and_flow():
    lc = Lcdp(t_last=140.25, x=21.5, y=0.75, flow_u=1.9, flow_v=0.05, t_first=139.5)
    emitted, back = codec.lcdp_from_msg(_wire(codec.lcdp_to_msg(lc, wire.to_ns(142.3))))
    assert emitted == wire.to_ns(142.3) and back == lc


def test_lcdp_of_an_older_definition_decodes_with_unknown_fields():
    class Old:  # a bag's own older schema: no flow, emitted or first_detection
        def __init__(self, msg):
            self.header, self.point = msg.header, msg.point

    emitted, back = codec.lcdp_from_msg(Old(codec.lcdp_to_msg(Lcdp(10.0, 1.0, 2.0), 0)), receipt_ns=12)
    assert emitted == 12 and (back.x, back.y, back.t_last) == (1.0, 2.0, 10.0)
    assert math.isnan(back.flow_u) and math.isnan(back.t_first)


def test_command_round_trip_and_the_topic_name_wins():
    cmd = Command("maintain_plume", True, -2.5, 2.0)
    m = _wire(codec.command_to_msg(cmd, 7))
    assert codec.msg_ns(m) == 7 and codec.command_from_msg(m) == cmd
    assert codec.command_from_msg(m, "find_plume").behavior == "find_plume"


def test_non_finite_pose_and_velocity_are_refused():
    odom = codec.odom_to_msg(0, 1.0, 2.0, 0.0, 0.0, 0.0)
    odom.pose.pose.position.x = math.nan
    assert codec.odom_from_msg(odom) is None
    cur = codec.current_to_msg(0, math.inf, 0.0)
    assert codec.current_from_msg(cur) is None


@pytest.mark.parametrize("bad", [dict(angle_increment=0.0), dict(angle_increment=math.nan), dict(range_max=-1.0)])
def test_unusable_scan_geometry_is_rejected_with_a_reason(bad):
    msg = codec.scan_to_msg(0, -1.0, 0.5, [1.0] * 5, 0.5, 30.0, 0.1)
    for k, v in bad.items():
        setattr(msg, k, v)
    fields, why, _ = codec.scan_from_msg(msg)
    assert fields is None and why


def test_point_and_zone_round_trip():
    ns, x, y = codec.point_from_msg(_wire(codec.point_to_msg(22.7, 0.28, 9)))
    assert (ns, x, y) == (9, 22.7, 0.28)


def test_a_plan_round_trips_as_a_path_and_non_finite_points_are_left_out():
    pts = [(20.0 + 5.0 * math.cos(a / 8 * math.pi), -3.0 + 5.0 * math.sin(a / 8 * math.pi)) for a in range(9)]
    msg = codec.path_to_msg(pts + [(math.nan, 1.0)], 7_000_000_000)
    assert msg.header.frame_id == "map" and codec.msg_ns(msg) == 7_000_000_000
    assert codec.path_from_msg(_wire(msg)) == [(float(x), float(y)) for x, y in pts]
