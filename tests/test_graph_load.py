"""A lockstep mission on a loaded machine: a layer that is alive but behind is waited for (DDS
liveliness), so load slows the mission down and never changes it."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from cpt_bringup import graph as G

pytestmark = pytest.mark.graph


def _stall(run: Path, key: str, stop: threading.Event, stalls: list[float]) -> None:
    """Once the mission runs, stop ``key`` for 1.2 s at a time, 0.3 s running in between (a process that
    gets the CPU now and then): alive all along, since no pause outlasts the 2 s liveliness lease."""
    sim = run / "logs" / "sim.log"
    while not stop.is_set() and not (sim.exists() and "mission started" in sim.read_text(errors="replace")):
        time.sleep(0.05)
    if stop.is_set():
        return
    pid = json.loads((run / "pids.json").read_text())[key]
    time.sleep(0.5)
    for _ in range(5):
        if stop.is_set():
            break
        try:
            os.kill(pid, signal.SIGSTOP)
            time.sleep(1.2)
            os.kill(pid, signal.SIGCONT)
        except ProcessLookupError:  # the mission ended, and the layer with it, before the stalls did
            break
        stalls.append(1.2)
        time.sleep(0.3)


def _run(tmp: Path, domain: int, monkeypatch, alive_wait: float | None,
         sets: tuple[str, ...] = ()) -> tuple[dict, Path, list[float]]:
    from cpt_mission.scenario import load_scenario

    params = G.node_parameters

    def arbiter_guard(*a, **kw):  # the arbiter gives up on a silent input after 0.3 s of wall time
        out = params(*a, **kw)
        out["arbiter"]["lockstep_guard"] = 0.3
        if alive_wait is not None:
            out["arbiter"]["lockstep_alive_wait"] = alive_wait
        return out

    monkeypatch.setattr(G, "node_parameters", arbiter_guard)
    run, stop, stalls = tmp / "run", threading.Event(), []
    t = threading.Thread(target=_stall, args=(run, "find_plume", stop, stalls), daemon=True)
    t.start()
    try:
        result, _ = G.run_graph(load_scenario("paper", list(sets)), 2, domain=domain, run_dir=run, log=lambda m: None,
                                mission_timeout=300, viz=False, composed=False)  # a process to stop
    finally:
        stop.set()
        t.join(10)
    return result, run, stalls


def test_a_layer_that_is_alive_but_behind_is_waited_for_and_the_mission_is_unchanged(ros_domain, tmp_path,
                                                                                      monkeypatch):
    """Find-Plume stalls for 1.2 s, five times, against an arbiter that masks a silent input after 0.3 s.
    Alive (its liveliness never lapses), it is waited for: no tick is degraded and the mission equals
    the runner's. The same stalls with the liveliness wait off (``lockstep_alive_wait`` 0) mask it:
    degraded ticks, the check that the stalls do reach the arbiter."""
    mission = subprocess.run([sys.executable, "-m", "cpt_bringup.cli.main", "mission", "--seed", "2", "--json"],
                             capture_output=True, text=True, timeout=120)
    a = json.loads(mission.stdout)
    b, run, stalls = _run(tmp_path / "alive", ros_domain, monkeypatch, None)
    assert len(stalls) == 5, "the mission ended before the stalls"
    assert b.get("degraded_ticks", 0) == 0, (run / "logs" / "arbiter.log").read_text()[-2000:]
    assert a["outcome"] == b["outcome"] and math.dist(a["declared"], b["declared"]) <= 1e-9
    for key in ("t_declare_s", "t_d_s", "t_mission_s", "lcdp_count"):
        assert a[key] == b[key], key
    assert "alive, behind" in (run / "logs" / "arbiter.log").read_text()
    # masked ticks change the mission, so only its start is of use: it ends at T_max = 300 s (the
    # stalls begin 0.5 s of wall time after its start, long before that even at 100x real time)
    c, run, stalls = _run(tmp_path / "off", ros_domain, monkeypatch, 0.0, ("t_max=300",))
    assert stalls  # it may end before the fifth stall
    assert c.get("degraded_ticks", 0) > 0 and "masking" in (run / "logs" / "arbiter.log").read_text()
