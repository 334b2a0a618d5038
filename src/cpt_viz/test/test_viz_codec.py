"""The visualisation's messages: TF as odometry's pose, markers as the scene, the filament cloud."""

from __future__ import annotations

import math

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import Marker

from cpt_ros import codec, viz_codec
from cpt_viz.core.scene import Scene


def test_tf_is_the_odometry_pose_map_to_base_link():
    odom = codec.odom_to_msg(123_000_000_000, 10.0, -5.0, 2.0, 1.0, 0.0)
    tf = viz_codec.tf_to_msg(123_000_000_000, 10.0, -5.0, 2.0).transforms[0]
    assert (tf.header.frame_id, tf.child_frame_id) == (odom.header.frame_id, odom.child_frame_id)
    assert tf.header.stamp == odom.header.stamp
    assert (tf.transform.translation.x, tf.transform.translation.y) == (10.0, -5.0)
    assert tf.transform.rotation == odom.pose.pose.orientation
    reused = viz_codec.tf_to_msg(0, 0.0, 0.0, 0.0)
    assert viz_codec.tf_to_msg(123_000_000_000, 10.0, -5.0, 2.0, reused) is reused
    assert reused == viz_codec.tf_to_msg(123_000_000_000, 10.0, -5.0, 2.0)


def test_camera_optical_frame_looks_down_with_the_image_top_forward():
    x, y, z, w = viz_codec.camera_rotation(0.0)

    def rotate(v):  # q v q*
        q = np.array([w, x, y, z])
        p = np.array([0.0, *v])

        def mul(a, b):
            return np.array([a[0] * b[0] - a[1:] @ b[1:], *(a[0] * b[1:] + b[0] * a[1:] + np.cross(a[1:], b[1:]))])
        return mul(mul(q, p), q * [1, -1, -1, -1])[1:]

    np.testing.assert_allclose(rotate([0, 0, 1]), [0, 0, -1], atol=1e-12)  # optical z (out of the lens): down
    np.testing.assert_allclose(rotate([0, -1, 0]), [1, 0, 0], atol=1e-12)  # image up (-y): vehicle forward
    assert math.isclose(x * x + y * y + z * z + w * w, 1.0)


def test_marker_array_is_deleteall_then_the_whole_scene():
    s = Scene(home=(80.0, -30.0))
    s.add_lcdp(1.0, 30.0, 2.0)
    s.set_behavior("find_plume")
    arr = viz_codec.marker_array_to_msg(s.shapes(), 5)
    assert arr.markers[0].action == Marker.DELETEALL
    kinds = {(m.ns, m.type) for m in arr.markers[1:]}
    assert {("lcdp", Marker.SPHERE_LIST), ("home", Marker.CUBE), ("behavior", Marker.TEXT_VIEW_FACING),
            ("vehicle", Marker.ARROW)} <= kinds
    assert len(arr.markers) == 1 + len(s.shapes())


def test_filament_cloud_round_trips_with_a_concentration_field():
    x, y, c = np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.array([5e3, 6e-2])
    msg = deserialize_message(serialize_message(viz_codec.cloud_to_msg(7, x, y, c)), PointCloud2)
    assert [f.name for f in msg.fields] == ["x", "y", "z", "concentration"]
    assert (msg.width, msg.height, msg.point_step, msg.header.frame_id) == (2, 1, 16, "map")
    pts = np.frombuffer(bytes(msg.data), dtype=np.float32).reshape(-1, 4)
    np.testing.assert_allclose(pts[:, 3], c.astype(np.float32))
    np.testing.assert_allclose(pts[:, 0], x)


def test_flow_arrows_are_one_line_list_of_shafts_and_barbs():
    arr = viz_codec.flow_arrows_to_msg(0, [0.0, 10.0], [0.0, 0.0], [1.0, 0.0], [0.0, 2.0], seconds=2.0)
    (m,) = arr.markers
    assert m.type == Marker.LINE_LIST and len(m.points) == 2 * 6
    assert (m.points[1].x, m.points[1].y) == (2.0, 0.0) and (m.points[7].x, m.points[7].y) == (10.0, 4.0)
