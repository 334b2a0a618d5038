"""The suite's two tiers, for every test under tests/ and src/*/test/.

A test that touches DDS is marked ``graph``: automatically when it uses one of the ROS fixtures
(``tests/conftest.py``), or by its module (``pytestmark``). ``make check`` runs the rest, the ROS-free
tier, and there a ROS context is an error (``cpt_ros.discovery.NO_DDS_VAR``, inherited by every child
process), so a test that starts DDS without saying so fails instead of slipping into the fast tier.
"""

from __future__ import annotations

import json
from pathlib import Path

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
    # longest first (LPT packing on the two workers), so the short tests fill both at the end: each
    # work unit (a graph module; any other test on its own) by its cost in DURATIONS, a unit not listed
    # there by its tier (graph modules, then `slow` tests, then the rest). A stable sort: a module's
    # tests keep their order. `make test` passes --no-loadscope-reorder so xdist keeps this order.
    cost = _durations()
    items.sort(key=lambda item: -_cost(item, cost))


#: seconds each work unit took in a full `make test` (a graph module, or a test of 1 s or more):
#: what the ordering above packs by; refresh with `pytest ... --write-durations` (CONTRIBUTING.md).
#: A stale entry only packs worse: nothing depends on it being right.
DURATIONS = Path(__file__).parent / "tests" / "durations.json"
#: a unit not in DURATIONS: a new graph module is assumed long, a new slow test medium
_UNLISTED = {"graph": 120.0, "slow": 20.0, "other": 0.0}


def _unit(item) -> str:
    """The xdist work unit an item belongs to: its group (a graph module), else the test itself."""
    m = item.get_closest_marker("xdist_group")
    return m.args[0] if m is not None and m.args else item.nodeid


def _durations() -> dict[str, float]:
    try:
        data = json.loads(DURATIONS.read_text())
        return {str(k): float(v) for k, v in data["seconds"].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


def _cost(item, cost: dict[str, float]) -> float:
    unit = _unit(item)
    if unit in cost:
        return cost[unit]
    tier = "graph" if item.get_closest_marker("graph") else "slow" if item.get_closest_marker("slow") else "other"
    return _UNLISTED[tier]


def pytest_addoption(parser):
    parser.addoption("--write-durations", action="store_true",
                     help=f"after the run, write each work unit's seconds to {DURATIONS.name} (the ordering's costs)")


_units: dict[str, str] = {}  # nodeid -> work unit, in the process that collected (a worker, or a plain run)
_seconds: dict[str, float] = {}


def pytest_collection_finish(session):
    for item in session.items:
        _units[item.nodeid] = _unit(item)


def pytest_runtest_logreport(report):
    """Sums setup + call + teardown per work unit where the test ran (the xdist controller collects
    nothing, so it only merges what its workers send: ``pytest_testnodedown``)."""
    unit = _units.get(report.nodeid)
    if unit is not None:
        _seconds[unit] = _seconds.get(unit, 0.0) + report.duration


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    for unit, sec in getattr(node, "workeroutput", {}).get("cpt_durations", {}).items():
        _seconds[unit] = _seconds.get(unit, 0.0) + sec


def pytest_sessionfinish(session, exitstatus):
    config = session.config
    if not config.getoption("--write-durations"):
        return
    if hasattr(config, "workerinput"):  # an xdist worker: to the controller
        config.workeroutput["cpt_durations"] = dict(_seconds)
        return
    kept = {k: round(v, 1) for k, v in sorted(_seconds.items(), key=lambda kv: -kv[1]) if v >= 1.0}
    DURATIONS.write_text(json.dumps({"about": "seconds per work unit of a full make test; conftest.py orders by it",
                                     "seconds": kept}, indent=1) + "\n")


@pytest.fixture(autouse=True)
def _ros_free_tier(request, monkeypatch):
    """A test not marked ``graph`` may not make a ROS context, in this process or a child."""
    if request.node.get_closest_marker("graph") is None:
        monkeypatch.setenv(NO_DDS_VAR, "1")
