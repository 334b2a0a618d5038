"""A free-running graph (`cpt launch --realtime R`): every node on the simulator's /clock, not wall time."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from cpt_bringup import procs

pytestmark = pytest.mark.graph
CPT = [sys.executable, "-m", "cpt_bringup.cli.main"]


def test_free_running_mission_runs_on_sim_time_and_finds_the_source(ros_domain, tmp_path):
    """At 10x real time the behaviors' timers, staleness limits and the arbiter's timeouts must follow
    /clock: on wall time they would tick 10x too slowly and see every sample as stale, and the
    mission would not declare. Free-running is not lockstep: the path differs from the runner's as soon
    as one sample lands a tick late (on a loaded machine often), so the check is the outcome: success,
    i.e. declared within the scenario's success radius (10 m). No tighter bound on the error: it is one
    draw from the declaration's spread, and the paper's own missions land 5-10 m off in 9.3 % of cases
    (91 of 980); five free runs of this seed on an idle machine gave 2.2-5.6 m."""
    seed = "2"
    mission = subprocess.run(CPT + ["mission", "--seed", seed, "--json"], capture_output=True, text=True, timeout=120)
    ref = json.loads(mission.stdout)
    p = subprocess.run(CPT + ["launch", "--seed", seed, "--realtime", "10", "--json", "--no-viz", "--domain",
                              str(ros_domain), "--run-dir", str(tmp_path / "run"), "--timeout", "240"],
                       capture_output=True, text=True, timeout=300, env=procs.ros_env(ros_domain))
    assert p.returncode == 0, p.stderr[-2000:]
    out = json.loads(p.stdout)
    assert ref["outcome"] == "success" and out["outcome"] == "success", out
    assert out["t_mission_s"] is not None
    # not asserted: how fast the clock ran (sim s per wall s), a timing figure that a loaded machine
    # changes (the simulator slips behind --realtime rather than burst); timing is `cpt bench`'s
