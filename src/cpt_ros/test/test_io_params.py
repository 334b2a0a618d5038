"""IoParams: the sensor adapters, the fluorometer's calibration and the per-input maximum ages."""

from __future__ import annotations

import math

import pytest

from cpt_ros.fields import FieldError
from cpt_ros.types import CURRENT_TYPES, FLUOROMETER_TYPES, NAV_TYPES, IoParams


def test_max_age_is_derived_from_the_rate_unless_given():
    io = IoParams(fluorometer_rate=1.0, current_rate=1.0, odom_rate=10.0)
    assert io.max_age("fluorometer") == pytest.approx(3.0)  # 2.5 periods + 0.5 s
    assert io.max_age("odom") == pytest.approx(0.75)
    # a 1 Hz sensor 0.3 s late is at most 1.3 s old (+ one 0.1 s tick): never stale
    assert io.max_age("current") > 1.0 + 0.3 + 0.1
    assert IoParams(current_max_age=0.4).max_age("current") == 0.4


def test_calibration_is_linear_and_the_identity_by_default():
    assert IoParams().calibrate(-0.25) == -0.25
    io = IoParams(fluorometer_offset=0.05, fluorometer_gain=1000.0)
    assert io.calibrate(0.05) == 0.0 and io.calibrate(0.049) == pytest.approx(-1.0)


@pytest.mark.parametrize("kw, field", [({"fluorometer_gain": 0.0}, "fluorometer_gain"),
                                       ({"fluorometer_type": "std_msgs/String"}, "fluorometer_type"),
                                       ({"current_type": "marine_acoustic_msgs/Dvl"}, "current_type"),
                                       ({"odom_max_age": 0.0}, "odom_max_age"),
                                       ({"current_rate": math.inf}, "current_rate")])
def test_bad_values_are_refused_naming_the_field(kw, field):
    with pytest.raises(FieldError) as e:
        IoParams(**kw)
    assert e.value.name == field


def test_every_listed_type_has_an_adapter():
    from cpt_ros.sensors import ADAPTERS

    assert tuple(ADAPTERS["fluorometer"]) == FLUOROMETER_TYPES
    assert tuple(ADAPTERS["current"]) == CURRENT_TYPES
    assert tuple(ADAPTERS["odom"]) == NAV_TYPES


def test_adapters_decode_values_stamps_and_refuse_unusable_messages():
    from geometry_msgs.msg import PoseStamped, TwistWithCovarianceStamped
    from std_msgs.msg import Float32

    from cpt_ros.sensors import ADAPTERS, UnusableSample
    from cpt_ros.wire import quaternion_from_yaw

    f = ADAPTERS["fluorometer"]["std_msgs/Float32"].decode(Float32(data=-0.5))
    assert f == (None, (-0.5,))  # no header: stamped on receipt
    t = TwistWithCovarianceStamped()
    t.header.stamp.sec = 7
    t.twist.twist.linear.x, t.twist.twist.linear.y = 1.5, -0.5
    assert ADAPTERS["current"]["geometry_msgs/TwistWithCovarianceStamped"].decode(t) == (7_000_000_000, (1.5, -0.5))
    t.twist.twist.linear.x = math.nan
    assert ADAPTERS["current"]["geometry_msgs/TwistWithCovarianceStamped"].decode(t) is None
    p = PoseStamped()
    p.header.stamp.sec = 3
    p.pose.position.x, p.pose.position.y = 10.0, -2.0
    q = p.pose.orientation
    q.x, q.y, q.z, q.w = quaternion_from_yaw(1.0)
    stamp, (x, y, yaw) = ADAPTERS["odom"]["geometry_msgs/PoseStamped"].decode(p)
    assert (stamp, x, y) == (3_000_000_000, 10.0, -2.0) and yaw == pytest.approx(1.0)
    q.x = q.y = q.z = q.w = 0.0  # unset orientation: would read as heading 0
    with pytest.raises(UnusableSample, match="unset orientation"):
        ADAPTERS["odom"]["geometry_msgs/PoseStamped"].decode(p)
