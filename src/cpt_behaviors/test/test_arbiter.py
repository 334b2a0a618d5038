import math

import pytest

from cpt_behaviors.core.arbiter import STOP, Arbiter, ArbiterLock, ArbiterParams
from cpt_behaviors.core.types import Command

#: a full stack, low -> high (the registry's order is tested in cpt_bringup's test_layers)
DEFAULT_PRIORITY = ("find_plume", "maintain_plume", "reacquire_plume", "plume_map", "declare_source", "avoid_obstacle")


def _arbiter(**kw) -> Arbiter:
    return Arbiter(ArbiterParams.from_order(DEFAULT_PRIORITY, **kw))


def _all(active: set[str], heading_of=lambda i: float(i)):
    return [Command(n, n in active, heading_of(i), 1.0 + i) for i, n in enumerate(DEFAULT_PRIORITY)]


@pytest.mark.parametrize("k", range(len(DEFAULT_PRIORITY)))
def test_highest_active_layer_wins_and_suppresses_all_lower(k):
    arb = _arbiter()
    active = set(DEFAULT_PRIORITY[: k + 1])
    res = arb.step(0.0, _all(active))
    assert res.active_behavior == DEFAULT_PRIORITY[k]
    assert res.command.behavior == DEFAULT_PRIORITY[k] and res.command.speed == 1.0 + k


def test_inactive_higher_layer_does_not_suppress_lower():
    arb = _arbiter()
    res = arb.step(0.0, _all({"find_plume", "reacquire_plume"}))
    assert res.active_behavior == "reacquire_plume"


def test_no_active_input_gives_safe_stop_holding_current_heading():
    arb = _arbiter()
    res = arb.step(0.0, _all(set()), yaw=1.25)
    assert res.active_behavior == STOP and res.command.behavior == STOP
    assert res.command.speed == 0.0 and res.command.heading == 1.25


def test_safe_stop_without_yaw_holds_last_commanded_heading():
    arb = _arbiter()
    arb.step(0.0, _all({"maintain_plume"}))
    res = arb.step(0.1, _all(set()))
    assert res.active_behavior == STOP and res.command.heading == 1.0


def test_stale_input_counts_as_inactive():
    arb = _arbiter(timeout=0.5, timeouts={"avoid_obstacle": 0.2})
    arb.update(Command("find_plume", True, 0.0, 2.0), stamp=0.0)
    arb.update(Command("avoid_obstacle", True, 3.0, 1.0), stamp=0.0)
    assert arb.arbitrate(0.2).active_behavior == "avoid_obstacle"
    assert arb.arbitrate(0.25).active_behavior == "find_plume"  # avoid timed out at 0.2 s
    assert arb.arbitrate(0.6).active_behavior == STOP  # everything stale
    arb.update(Command("find_plume", True, 0.0, 2.0), stamp=0.6)
    assert arb.arbitrate(0.6).active_behavior == "find_plume"


def test_lock_masks_lower_priority_inputs_and_forces_stop():
    prio_declare = DEFAULT_PRIORITY.index("declare_source")
    arb = _arbiter(locks=(ArbiterLock("pause", prio_declare),))
    arb.set_lock("pause", True, 0.0)
    assert arb.step(0.0, _all({"find_plume", "maintain_plume"})).active_behavior == STOP
    assert arb.step(0.1, _all({"find_plume", "declare_source"})).active_behavior == "declare_source"
    arb.set_lock("pause", False, 0.2)
    assert arb.step(0.2, _all({"find_plume"})).active_behavior == "find_plume"


def test_heartbeat_lock_engages_when_its_publisher_goes_silent():
    arb = _arbiter(locks=(ArbiterLock("watchdog", 99, timeout=1.0, engage_on_timeout=True),))
    assert arb.step(0.0, _all({"find_plume"})).active_behavior == STOP  # never heard from
    arb.set_lock("watchdog", False, 0.0)
    assert arb.step(0.5, _all({"find_plume"})).active_behavior == "find_plume"
    assert arb.step(1.5, _all({"find_plume"})).active_behavior == STOP


def test_custom_order_from_data():
    arb = Arbiter(ArbiterParams.from_order(order=("maintain_plume", "find_plume")))
    res = arb.step(0.0, [Command("find_plume", True, 0.0, 1.0), Command("maintain_plume", True, 1.0, 1.0)])
    assert res.active_behavior == "find_plume"


def test_unknown_inputs_and_duplicate_priorities_are_errors():
    arb = _arbiter()
    with pytest.raises(ValueError, match="unknown arbiter input"):
        arb.update(Command("teleop", True), 0.0)
    with pytest.raises(ValueError, match="unknown arbiter lock"):
        arb.set_lock("nope", True, 0.0)
    with pytest.raises(ValueError, match="duplicate"):
        Arbiter(ArbiterParams.from_order(order=("find_plume", "find_plume")))


def test_stop_heading_is_finite_before_any_command():
    res = _arbiter().arbitrate(0.0)
    assert res.active_behavior == STOP and math.isfinite(res.command.heading)


def test_non_finite_command_counts_as_inactive():
    arb = _arbiter()
    res = arb.step(0.0, [Command("find_plume", True, 0.5, 2.0), Command("maintain_plume", True, math.nan, 2.0)])
    assert res.active_behavior == "find_plume"
