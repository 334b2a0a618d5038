"""The peers' tests drive ``cpt_behaviors.testing``'s point vehicle turning at most 1 rad/s unless told."""

import functools

import pytest

from cpt_behaviors import testing


@pytest.fixture
def vehicle_cls():
    cls = functools.partial(testing.PointVehicle, max_turn_rate=1.0)
    assert cls(0.0, 0.0).max_turn_rate == 1.0 and cls(0.0, 0.0, max_turn_rate=2.0).max_turn_rate == 2.0
    return cls
