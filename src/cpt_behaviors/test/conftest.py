"""The behavior tests' fixtures: ``cpt_behaviors.testing``'s point vehicle (any turn rate) and flows."""

import math

import pytest

from cpt_behaviors import testing


@pytest.fixture
def vehicle_cls():
    return testing.PointVehicle


@pytest.fixture
def flow():
    u, v = testing.flow_at(90.0)
    assert abs(u) < 1e-12 and math.isclose(v, 2.0), "flow_at(angle) flows towards the angle, ENU (90 = north)"
    return testing.flow_at


@pytest.fixture
def upflow():
    u, v = testing.flow_at(30.0)
    h = testing.upflow_of(30.0)
    assert math.cos(h) * u + math.sin(h) * v < 0.0, "upflow_of must head into the flow"
    return testing.upflow_of
