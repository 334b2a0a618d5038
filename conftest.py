"""The suite's two tiers, for every test under tests/ and src/*/test/.

A test that touches DDS is marked ``graph``: automatically when it uses one of the ROS fixtures
(``tests/conftest.py``), or by its module (``pytestmark``). ``make check`` runs the rest, the ROS-free
tier, and there a ROS context is an error (``cpt_ros.discovery.NO_DDS_VAR``, inherited by every child
process), so a test that starts DDS without saying so fails instead of slipping into the fast tier.
"""

from __future__ import annotations

import pytest

from cpt_ros.discovery import NO_DDS_VAR

#: the fixtures that give a test a ROS domain (tests/conftest.py): using one marks the test ``graph``
DDS_FIXTURES = frozenset({"ros_domain", "ros_context", "spawn", "new_domain"})


def pytest_collection_modifyitems(items):
    for item in items:
        if DDS_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.graph)
        if item.get_closest_marker("graph") is not None and item.get_closest_marker("xdist_group") is None:
            # with pytest-xdist (`make test`: -n 2 --dist loadgroup) a graph module runs on one worker, so
            # its module-scoped graphs start once; two modules run side by side, each test on a ROS
            # domain of its own (tests/conftest.py), as two users' graphs on one machine
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::", 1)[0]))
    # longest first, so the short ROS-free tests fill both workers at the end: graph modules, then
    # the slow batches, then the rest (a stable sort: a module's tests keep their order)
    items.sort(key=lambda item: 0 if item.get_closest_marker("graph") else
               1 if item.get_closest_marker("slow") else 2)


@pytest.fixture(autouse=True)
def _ros_free_tier(request, monkeypatch):
    """A test not marked ``graph`` may not make a ROS context, in this process or a child."""
    if request.node.get_closest_marker("graph") is None:
        monkeypatch.setenv(NO_DDS_VAR, "1")
