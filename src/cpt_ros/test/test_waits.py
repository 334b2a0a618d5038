"""The tests' one way to wait (``cpt_ros.waits``): for a condition, failing by name. ROS-free."""

from __future__ import annotations

import subprocess
import sys
from types import SimpleNamespace

import pytest

from cpt_ros.matched import ReadyLog
from cpt_ros.waits import DiagnosticsLog, Lines, wait_until


def test_wait_until_returns_the_conditions_value_once_it_holds():
    calls = []
    assert wait_until(lambda: len(calls) >= 3 and "done", "three steps", step=lambda: calls.append(1)) == "done"
    assert len(calls) == 3


def test_wait_until_fails_naming_what_never_came_and_the_detail():
    with pytest.raises(AssertionError, match=r"the reply: not within 0\.05 s \(seen: 0\)"):
        wait_until(lambda: False, "the reply", deadline_s=0.05, detail=lambda: "seen: 0")


def test_wait_until_fails_at_once_when_a_process_it_depends_on_has_exited():
    p = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])
    p.wait()
    with pytest.raises(AssertionError, match="the node is up: never came, a process exited 3"):
        wait_until(lambda: False, "the node is up", procs=[p], deadline_s=600)


def _array(name: str, **values):
    return SimpleNamespace(status=[SimpleNamespace(name=name, values=[SimpleNamespace(key=k, value=str(v))
                                                                      for k, v in values.items()])])


def test_diagnostics_log_keeps_each_nodes_latest_counters_and_says_when_they_are_reached():
    log = DiagnosticsLog()
    assert log.of("cpt_arbiter") == {} and not log.reached("cpt_arbiter", {})
    log(_array("/cpt_arbiter", **{"rejected x": 1}))
    log(_array("/auv1/cpt_find_plume", ticks=4))
    log(_array("/cpt_arbiter", **{"rejected x": 3, "ticks": 9}))
    assert log.count("cpt_arbiter", "rejected x") == 3 and log.messages("cpt_arbiter") == 2
    assert log.reached("cpt_arbiter", {}) and log.reached("cpt_arbiter", {"rejected x": 3, "ticks": 9})
    assert not log.reached("cpt_arbiter", {"rejected x": 4})
    assert log.of("cpt_find_plume") == {"ticks": "4"} and log.count("cpt_find_plume", "stale") == 0
    assert not log.reached("find_plume", {})  # the last part of the name, not a substring
    with pytest.raises(AssertionError, match=r"cpt_arbiter's diagnostics counting \{'rejected x': 4\}"):
        log.wait("cpt_arbiter", {"rejected x": 4}, deadline_s=0.05)


def test_lines_are_read_as_they_come_and_all_of_them_once_the_stream_ends():
    p = subprocess.Popen([sys.executable, "-c", "import sys, time; print('up', flush=True); sys.stdin.read(); "
                          "print('bye')"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    out = Lines(p.stdout)
    wait_until(lambda: out.has("up"), "the first line", deadline_s=600)
    assert out.text == "up\n"
    p.stdin.close()
    p.wait()
    assert out.all() == "up\nbye\n"


def test_ready_log_says_a_node_is_ready_only_once_its_latest_report_is_empty():
    import json

    from cpt_ros.matched import EXPECT_PARAMETER, expect_argv, parse_table

    log = ReadyLog()

    def report(node, short):
        log(SimpleNamespace(data=json.dumps({"node": node, "short": short})))

    assert log.of("cpt_arbiter") is None and not log.ready("cpt_arbiter")
    report("/cpt_arbiter", ["/clock: 0/1 writers matched"])
    report("/auv1/cpt_find_plume", [])
    assert not log.ready("cpt_arbiter") and log.of("cpt_arbiter") == ["/clock: 0/1 writers matched"]
    assert log.ready("cpt_find_plume") and not log.ready("find_plume")  # the last part, not a substring
    with pytest.raises(AssertionError, match=r"cpt_arbiter's expected endpoints matched.*0/1 writers"):
        log.wait("cpt_arbiter", deadline_s=0.05)
    report("/cpt_arbiter", [])
    log.wait("cpt_arbiter", deadline_s=0.05)
    # what a node started by hand is given: the launcher's parameter, in --ros-args form
    flag, value = expect_argv({"nav/odom": (1, 0), "cpt/guidance": (0, 1)})
    name, _, entries = value.partition(":=")
    assert flag == "-p" and name == EXPECT_PARAMETER
    assert parse_table(json.loads(entries)) == {"nav/odom": (1, 0), "cpt/guidance": (0, 1)}
