"""The behavior tests' fixtures: ``cpt_behaviors.testing``'s point vehicle (any turn rate) and flows."""

import pytest

from cpt_behaviors import testing


@pytest.fixture
def vehicle_cls():
    return testing.PointVehicle


@pytest.fixture
def flow():
    return testing.flow_at


@pytest.fixture
def upflow():
    return testing.upflow_of
