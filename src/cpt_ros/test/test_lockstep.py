"""The generic lockstep gate steps each tick in the runner's order, whatever order messages arrive in."""

from __future__ import annotations

import pytest

from cpt_ros.lockstep import LockstepGate
from cpt_ros.types import Input

AVOID = (Input("sensing"), Input("scan"), Input("wanted", -1), Input("command", -1))


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _gate(inputs=AVOID, wait=1.0):
    log: list = []
    clock = Clock()
    gate = LockstepGate(inputs, lambda k, now, prev: log.append(("step", k, dict(now), dict(prev))),
                        lambda n, ns, v: log.append(("apply", n, ns, v)), wait=wait,
                        on_masked=lambda k, names: log.append(("masked", k, names)), clock=clock)
    return gate, log, clock


def test_tick_waits_for_every_offset_0_input_of_its_stamp():
    gate, log, _ = _gate()
    gate.put("scan", 10, "scan10")
    assert log == []
    gate.put("sensing", 10, "s10")
    assert log == [("step", 10, {"scan": "scan10", "sensing": "s10"}, {})]  # first tick: no k-1 inputs


def test_tick_k_waits_for_the_previous_ticks_guidance_and_wish_and_gets_them_as_prev():
    gate, log, _ = _gate()
    gate.put("sensing", 10, "s10")
    gate.put("scan", 10, "scan10")
    log.clear()
    gate.put("sensing", 20, "s20")
    gate.put("scan", 20, "scan20")
    gate.put("command", 10, "g10")
    assert log == []  # the wish of tick 10 is still missing
    gate.put("wanted", 10, "w10")
    assert log == [("step", 20, {"sensing": "s20", "scan": "scan20"}, {"wanted": "w10", "command": "g10"})]


def test_inputs_of_the_previous_tick_may_arrive_before_the_tick_itself_was_stepped():
    gate, log, _ = _gate()
    gate.put("wanted", 10, "w10")  # a lower layer answered tick 10 before our sensors of tick 10 came
    gate.put("sensing", 10, "s10")
    gate.put("scan", 10, "scan10")
    gate.put("command", 10, "g10")
    gate.put("sensing", 20, "s20")
    gate.put("scan", 20, "scan20")
    assert [e[1] for e in log if e[0] == "step"] == [10, 20]
    assert log[-1][3] == {"wanted": "w10", "command": "g10"}


def test_late_and_repeated_messages_are_refused():
    gate, log, _ = _gate((Input("sensing"),))
    assert gate.put("sensing", 10, "a")
    assert not gate.put("sensing", 10, "again")  # a re-published tick
    assert not gate.put("sensing", 5, "old")
    assert [e[1] for e in log] == [10]


def test_an_event_is_applied_after_the_step_of_the_tick_that_made_it():
    gate, log, _ = _gate((Input("sensing"), Input("lcdp", -1, every_tick=False)))
    gate.put("lcdp", 10, "L10")  # arrives before this node stepped tick 10
    assert log == []
    gate.put("sensing", 10, "s10")
    assert [e[0] for e in log] == ["step", "apply"] and log[1] == ("apply", "lcdp", 10, "L10")
    gate.put("lcdp", 10, "L10b")  # after the step: at once, never waited for
    assert log[-1] == ("apply", "lcdp", 10, "L10b")
    gate.put("sensing", 20, "s20")  # an event never gates a tick
    assert log[-1][:2] == ("step", 20)


def test_a_silent_input_is_masked_after_wait_and_not_waited_for_until_it_answers():
    gate, log, clock = _gate(wait=1.0)
    gate.put("sensing", 10, "s10")
    gate.put("scan", 10, "scan10")
    gate.put("sensing", 20, "s20")
    gate.put("scan", 20, "scan20")
    gate.put("command", 10, "g10")
    clock.t = 0.5
    gate.check()
    assert log[-1][0] == "step" and log[-1][1] == 10
    clock.t = 1.2
    gate.check()
    assert log[-2] == ("masked", 20, ["wanted"])
    assert log[-1] == ("step", 20, {"sensing": "s20", "scan": "scan20"}, {"command": "g10"})
    gate.put("sensing", 30, "s30")
    gate.put("scan", 30, "scan30")
    gate.put("command", 20, "g20")
    assert log[-1][1] == 30  # "wanted" is masked: not waited for
    gate.put("wanted", 30, "w30")  # it answers again: waited for from now on
    gate.put("sensing", 40, "s40")
    gate.put("scan", 40, "scan40")
    gate.put("command", 30, "g30")
    assert log[-1][1] == 40 and log[-1][3] == {"wanted": "w30", "command": "g30"}


@pytest.mark.parametrize("order", [("sensing", "scan", "command", "wanted"), ("wanted", "command", "scan", "sensing"),
                                   ("command", "sensing", "wanted", "scan")])
def test_any_arrival_order_gives_the_same_steps(order):
    steps = []
    for perm in (order, tuple(reversed(order))):
        gate, log, _ = _gate()
        for k in (10, 20, 30):
            values = {"sensing": (k, f"s{k}"), "scan": (k, f"c{k}"), "command": (k - 10, f"g{k - 10}"),
                      "wanted": (k - 10, f"w{k - 10}")}
            for name in perm:
                ns, v = values[name]
                if ns > 0:
                    gate.put(name, ns, v)
        steps.append([e for e in log if e[0] == "step"])
    assert steps[0] == steps[1] and [e[1] for e in steps[0]] == [10, 20, 30]


def test_an_input_whose_writer_is_alive_is_waited_for_up_to_alive_wait():
    """A loaded machine: the lower layer is alive (DDS liveliness) but behind. It is waited for past
    ``wait``, so the tick is stepped with its answer (as the runner would); only after ``alive_wait``
    is it masked. An input whose writer is gone is masked after ``wait`` while the live one is still
    waited for."""
    alive = {"wanted": True, "command": False}
    log: list = []
    clock = Clock()
    behind: list = []
    gate = LockstepGate(AVOID, lambda k, now, prev: log.append(("step", k, dict(prev))), wait=1.0,
                        on_masked=lambda k, names: log.append(("masked", k, names)), clock=clock,
                        alive=alive.__getitem__, alive_wait=30.0, on_behind=lambda k, n, s: behind.append((k, n)))
    gate.put("sensing", 10, "s10")
    gate.put("scan", 10, "scan10")  # the first tick has no prev inputs
    gate.put("sensing", 20, "s20")
    gate.put("scan", 20, "scan20")
    clock.t = 5.0
    gate.check()
    assert ("masked", 20, ["command"]) in log  # gone: masked after wait
    assert log[-1] == ("masked", 20, ["command"]) and behind[-1] == (20, ["wanted"])  # alive: still waited for
    gate.put("wanted", 10, "w10")  # the behind layer answers tick 10 after 5 s
    assert log[-1] == ("step", 20, {"wanted": "w10"})
    gate.put("sensing", 30, "s30")
    gate.put("scan", 30, "scan30")
    clock.t = 20.0
    n = len(log)
    gate.check()
    assert len(log) == n and behind[-1] == (30, ["wanted"])  # 15 s: still waited for, within alive_wait
    clock.t = 36.0
    gate.check()  # 31 s > alive_wait: a hung node (DDS threads alive, Python not) is masked
    assert log[-2] == ("masked", 30, ["wanted"]) and log[-1] == ("step", 30, {})
