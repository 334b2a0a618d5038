"""The node graph: same answer as in-process, faults masked and reported, nothing left behind."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cpt_bringup import procs

pytestmark = pytest.mark.graph
CPT = [sys.executable, "-m", "cpt_bringup.cli.main"]


def _cpt(args, ros_domain, timeout=240, **kw):
    return subprocess.run(CPT + args, capture_output=True, text=True, timeout=timeout,
                          env=procs.ros_env(ros_domain), **kw)


@pytest.mark.parametrize("seed, method", [(2, "siz_t"), (4, "siz_t"), (7, "refined")])
def test_launch_equals_in_process_mission_for_the_same_seed(seed, method, ros_domain, tmp_path):
    """Lockstep makes the graph deterministic: outcome and declared point match to 1e-9 m (refined:
    its contact-duration test sees T_first through the Lcdp message exactly as in-process)."""
    sets = ["--set", f"declare.method={method}"]
    mission = _cpt(["mission", "--seed", str(seed), "--json", *sets], ros_domain)
    assert mission.returncode == 0, mission.stderr
    launched = _cpt(["launch", "--seed", str(seed), "--json", "--run-dir", str(tmp_path / "run"),
                     "--timeout", "200", *sets], ros_domain)
    assert launched.returncode == 0, launched.stderr[-2000:]
    a, b = json.loads(mission.stdout), json.loads(launched.stdout)
    assert a["outcome"] == b["outcome"]
    assert (a["declared"] is None) == (b["declared"] is None)
    if a["declared"] is not None:
        assert math.dist(a["declared"], b["declared"]) <= 1e-9
    for key in ("t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "seed", "method"):
        assert a[key] == b[key], key
    logs = tmp_path / "run" / "logs"
    assert {p.stem for p in logs.glob("*.log")} >= {"sim", "find_plume", "maintain_plume", "reacquire_plume",
                                                   "declare_source", "arbiter"}
    pids = json.loads((tmp_path / "run" / "pids.json").read_text())
    for pid in pids.values():  # torn down: no process left behind
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_killing_find_plume_mid_mission_is_masked_and_reported(ros_domain, tmp_path):
    run = tmp_path / "run"
    p = subprocess.Popen(CPT + ["launch", "--seed", "3", "--json", "--run-dir", str(run), "--set", "t_max=150",
                                "--timeout", "200"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=procs.ros_env(ros_domain))
    try:
        t0 = time.monotonic()
        while "mission started" not in _read(run / "logs" / "sim.log"):
            assert time.monotonic() - t0 < 60 and p.poll() is None
            time.sleep(0.05)
        pid = json.loads((run / "pids.json").read_text())["find_plume"]
        os.kill(pid, signal.SIGKILL)
        out, err = p.communicate(timeout=200)
    finally:
        if p.poll() is None:
            procs.stop(p)
    assert p.returncode == 1, err
    assert "find_plume" in err and "died" in err
    arbiter_log = (run / "logs" / "arbiter.log").read_text()
    assert "find_plume" in arbiter_log and "masking" in arbiter_log
    result = json.loads(out)
    assert result["outcome"] in ("success", "spurious", "over_time")
    assert result["dead_nodes"] and "find_plume" in result["dead_nodes"][0]


def _read(log: Path) -> str:
    return log.read_text() if log.exists() else ""


def test_launch_reports_missing_graph_with_names(ros_domain, tmp_path):
    """A graph that cannot complete names what is missing instead of hanging."""
    # the guidance moved to another name in every node: /cpt/guidance can never be matched
    r = _cpt(["launch", "--seed", "1", "--run-dir", str(tmp_path / "r"), "--discovery-timeout", "3",
              "--remap", "/cpt/guidance:=/nowhere"], ros_domain)
    assert r.returncode == 1
    assert "missing" in r.stderr and "/cpt/guidance" in r.stderr and "Traceback" not in r.stderr


def test_launch_rejects_bad_arguments_in_one_line(ros_domain):
    r = _cpt(["launch", "--domain", "999"], ros_domain, timeout=60)
    assert r.returncode == 2 and "--domain" in r.stderr and "Traceback" not in r.stderr
    r = _cpt(["launch", "--set", "declare.eps_tt=3"], ros_domain, timeout=60)
    assert r.returncode == 2 and "declare.eps_t" in r.stderr


def test_verify_scenario_visits_the_point_and_the_graph_verifies_like_the_runner(ros_domain, tmp_path):
    """mission.visit_declared: the camera fires over the declared point, the verdict is in the JSON."""
    args = ["--scenario", "verify", "--seed", "5", "--json"]
    mission = _cpt(["mission", *args], ros_domain)
    launched = _cpt(["launch", *args, "--run-dir", str(tmp_path / "run"), "--timeout", "200"], ros_domain)
    assert mission.returncode == 0 and launched.returncode == 0, launched.stderr[-2000:]
    a, b = json.loads(mission.stdout), json.loads(launched.stdout)
    assert a["verified"] is True and b["verified"] is True  # seed 5 declares within 2 m: the source is in view
    assert a["t_mission_s"] == b["t_mission_s"] and a["declared"] == b["declared"]
    assert "camera fired" in (tmp_path / "run" / "logs" / "sim.log").read_text()
