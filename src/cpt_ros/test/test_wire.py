"""Wire conversions: what the in-process runner and the nodes both apply."""

import math

import pytest

from cpt_ros import wire


@pytest.mark.parametrize("yaw", [0.0, 0.3, -1.2, math.pi - 1e-9, -math.pi + 1e-9, 2.5])
def test_yaw_survives_the_quaternion_round_trip(yaw):
    assert wire.yaw_from_quaternion(*wire.quaternion_from_yaw(yaw)) == pytest.approx(yaw, abs=1e-12)


def test_stamps_are_integer_nanoseconds():
    ns = wire.to_ns(123.4)
    assert ns == 123_400_000_000
    assert wire.ns_to_stamp(ns) == (123, 400_000_000)
    assert wire.stamp_to_ns(*wire.ns_to_stamp(ns)) == ns
    assert wire.from_ns(ns) == 123.4


