"""Messages of the visualisation: TF, markers, the filament cloud — beside ``codec``, for what cpt_viz publishes.

Kept out of ``codec`` so the nodes on a tick's critical path never import visualization_msgs or
tf2_msgs. Frames are REP-105: ``map`` (ENU, the odometry's frame) → ``base_link`` (the vehicle,
x forward, y left, z up) → the sensors' frames (``camera`` is an optical frame: z out of the lens,
x right, y down in the image). ``marker_array_to_msg`` takes any objects with the attributes of
``cpt_viz.core.scene.Shape``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np
from geometry_msgs.msg import Point, TransformStamped
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import ColorRGBA
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from cpt_ros.codec import BASE_LINK, MAP, header, set_stamp
from cpt_ros.wire import quaternion_from_yaw

__all__ = ["CAMERA", "cloud_to_msg", "flow_arrows_to_msg", "marker_array_to_msg", "quaternion_from_matrix",
           "tf_to_msg", "transform_to_msg"]

CAMERA = "camera"
_KIND = {"arrow": Marker.ARROW, "cube": Marker.CUBE, "sphere": Marker.SPHERE, "cylinder": Marker.CYLINDER,
         "line_strip": Marker.LINE_STRIP, "line_list": Marker.LINE_LIST, "spheres": Marker.SPHERE_LIST,
         "points": Marker.POINTS, "text": Marker.TEXT_VIEW_FACING}


def quaternion_from_matrix(r: Sequence[Sequence[float]]) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a proper rotation matrix (rows), Shepperd's method; w >= 0."""
    m = [[float(v) for v in row] for row in r]
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = ((m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s)
    elif m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = 2.0 * math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2])
        q = (0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s)
    elif m[1][1] > m[2][2]:
        s = 2.0 * math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2])
        q = ((m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1])
        q = ((m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s, (m[1][0] - m[0][1]) / s)
    return q if q[3] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


def camera_rotation(tilt: float) -> tuple[float, float, float, float]:
    """base_link → camera optical frame of cpt_sim's downward camera pitched forward by ``tilt`` rad:
    x_c = −y, y_c = (−cos t, 0, −sin t), z_c = (sin t, 0, −cos t) in base_link (``cpt_sim.core.camera``)."""
    st, ct = math.sin(tilt), math.cos(tilt)
    cols = ((0.0, -1.0, 0.0), (-ct, 0.0, -st), (st, 0.0, -ct))
    return quaternion_from_matrix([[cols[j][i] for j in range(3)] for i in range(3)])


def transform_to_msg(stamp_ns: int, parent: str, child: str, xyz: Sequence[float] = (0.0, 0.0, 0.0),
                     q: Sequence[float] = (0.0, 0.0, 0.0, 1.0)) -> TransformStamped:
    t = TransformStamped(header=header(stamp_ns, parent), child_frame_id=child)
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (float(v) for v in xyz)
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = (float(v) for v in q)
    return t


def tf_to_msg(stamp_ns: int, x: float, y: float, yaw: float, reuse: TFMessage | None = None) -> TFMessage:
    """``map → base_link`` at the odometry's pose (the same quaternion as ``codec.odom_to_msg``).

    ``reuse``: a message made by this function to refill in place (a node publishing every tick
    saves building four messages each time)."""
    if reuse is None:
        return TFMessage(transforms=[transform_to_msg(stamp_ns, MAP, BASE_LINK, (x, y, 0.0),
                                                      quaternion_from_yaw(yaw))])
    t = reuse.transforms[0]
    set_stamp(t.header.stamp, stamp_ns)
    t.transform.translation.x, t.transform.translation.y = float(x), float(y)
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = quaternion_from_yaw(yaw)
    return reuse


def _colour(c: Sequence[float]) -> ColorRGBA:
    return ColorRGBA(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3]))


def marker_to_msg(shape, stamp_ns: int) -> Marker:
    m = Marker(header=header(stamp_ns, shape.frame), ns=shape.ns, id=int(shape.id), type=_KIND[shape.kind],
               action=Marker.ADD, frame_locked=bool(shape.frame_locked), text=shape.text)
    p, q = m.pose.position, m.pose.orientation
    p.x, p.y, p.z = (float(v) for v in shape.position)
    q.x, q.y, q.z, q.w = quaternion_from_yaw(shape.yaw)
    m.scale.x, m.scale.y, m.scale.z = (float(v) for v in shape.scale)
    m.color = _colour(shape.color)
    m.points = [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in shape.points]
    m.colors = [_colour(c) for c in shape.colors]
    return m


def marker_array_to_msg(shapes: Iterable, stamp_ns: int) -> MarkerArray:
    """DELETEALL, then every shape: the array is the whole picture, so a late (transient_local) viewer
    and a bag reader at any point see exactly the current set, and a shape that went away is gone."""
    clear = Marker(header=header(stamp_ns), action=Marker.DELETEALL)
    return MarkerArray(markers=[clear, *(marker_to_msg(s, stamp_ns) for s in shapes)])


def flow_arrows_to_msg(stamp_ns: int, x, y, u, v, seconds: float = 2.0, colour=(0.6, 0.8, 1.0, 0.8)) -> MarkerArray:
    """The flow field as arrows, one LINE_LIST marker (ns ``flow``: a shaft and two barbs per grid
    point, so the whole field is one marker): each arrow shows where the water moves in ``seconds`` s."""
    x, y, u, v = (np.asarray(a, dtype=np.float64).ravel() for a in (x, y, u, v))
    ex, ey = x + seconds * u, y + seconds * v
    ang = np.arctan2(v, u)
    head = 0.25 * seconds * np.hypot(u, v)
    pts = []
    for k in range(x.size):
        tip = Point(x=float(ex[k]), y=float(ey[k]), z=-0.2)
        pts += [Point(x=float(x[k]), y=float(y[k]), z=-0.2), tip]
        for side in (2.6, -2.6):  # barbs at +-150 deg from the shaft
            pts += [tip, Point(x=float(ex[k] + head[k] * math.cos(ang[k] + side)),
                               y=float(ey[k] + head[k] * math.sin(ang[k] + side)), z=-0.2)]
    m = Marker(header=header(stamp_ns), ns="flow", id=0, type=Marker.LINE_LIST, action=Marker.ADD, points=pts)
    m.scale.x = 0.12
    m.color = _colour(colour)
    m.pose.orientation.w = 1.0
    return MarkerArray(markers=[m])


_CLOUD_FIELDS = [PointField(name=n, offset=4 * k, datatype=PointField.FLOAT32, count=1)
                 for k, n in enumerate(("x", "y", "z", "concentration"))]


def cloud_to_msg(stamp_ns: int, x, y, concentration, z: float = 0.0, frame_id: str = MAP) -> PointCloud2:
    """An unordered PointCloud2 (float32 x, y, z, concentration): the filaments, ready for a 3D panel
    to colour by the ``concentration`` field."""
    n = len(x)
    data = np.empty((n, 4), dtype=np.float32)
    data[:, 0], data[:, 1], data[:, 2], data[:, 3] = x, y, z, concentration
    return PointCloud2(header=header(stamp_ns, frame_id), height=1, width=n, fields=list(_CLOUD_FIELDS),
                       is_bigendian=False, point_step=16, row_step=16 * n, data=data.tobytes(), is_dense=True)
