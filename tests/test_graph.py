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
from cpt_bringup.graph import run_logs
from cpt_ros.waits import wait_until

pytestmark = pytest.mark.graph
CPT = [sys.executable, "-m", "cpt_bringup.cli.main"]


def _cpt(args, ros_domain, timeout=240, **kw):
    if args[0] == "launch" and "--domain" not in args:
        args = [*args, "--domain", str(ros_domain)]  # never the launcher's random 1..100 (isolation)
    return subprocess.run(CPT + args, capture_output=True, text=True, timeout=timeout,
                          env=procs.ros_env(ros_domain), **kw)


@pytest.mark.parametrize("seed, method, mode", [(2, "siz_t", "isolated"), (4, "siz_t", "composed"),
                                                (7, "refined", "composed")])
def test_launch_equals_in_process_mission_for_the_same_seed(seed, method, mode, ros_domain, tmp_path):
    """Lockstep makes the graph deterministic: outcome and declared point match to 1e-9 m (refined:
    its contact-duration test sees T_first through the Lcdp message exactly as in-process), composed
    (the default: one process, the events executor) and with every node its own process (--isolated).
    Two composed processes on the Python executor: test_graph_layers' obstacles run."""
    sets = ["--set", f"declare.method={method}"]
    mission = _cpt(["mission", "--seed", str(seed), "--json", *sets], ros_domain)
    assert mission.returncode == 0, mission.stderr
    launched = _cpt(["launch", "--seed", str(seed), "--json", "--run-dir", str(tmp_path / "run"),
                     "--timeout", "200", *sets, *(["--isolated"] if mode == "isolated" else [])], ros_domain)
    assert launched.returncode == 0, launched.stderr[-2000:]
    a, b = json.loads(mission.stdout), json.loads(launched.stdout)
    assert a["outcome"] == b["outcome"]
    assert (a["declared"] is None) == (b["declared"] is None)
    if a["declared"] is not None:
        assert math.dist(a["declared"], b["declared"]) <= 1e-9
    for key in ("t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "seed"):
        assert a[key] == b[key], key
    run = tmp_path / "run"
    # the declare node itself says which declarator it ran (the JSON's "method" is the scenario's)
    assert f"declarator {method} " in run_logs(run)
    nodes = {"sim", "find_plume", "maintain_plume", "reacquire_plume", "declare_source", "arbiter"}
    processes = {p.stem for p in (run / "logs").glob("*.log")}
    assert processes >= nodes if mode == "isolated" else (processes == {"composed", "viz"} and not nodes & processes)
    if mode == "composed":  # the default: every node of the mission in one process on the C++ events executor
        logs = (run / "logs" / "composed.log").read_text()
        for name in ("cpt_sim", "cpt_find_plume", "cpt_maintain_plume", "cpt_arbiter", "cpt_declare_source"):
            assert f"[{name}]" in logs, name
        assert "Traceback" not in logs and "Traceback" not in launched.stderr
        assert json.loads((run / "exit_codes.json").read_text())["composed"] == 0  # stopped cleanly by SIGINT
    pids = json.loads((run / "pids.json").read_text())
    for pid in pids.values():  # torn down: no process left behind
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    stopped = list(json.loads((run / "stop_seconds.json").read_text()))
    # consumers before producers: the views first, the simulator (composed: its process) last
    assert stopped[0] == "viz" and stopped[-1] == ("sim" if mode == "isolated" else "composed"), stopped
    if mode == "isolated":
        assert stopped.index("arbiter") < stopped.index("declare_source") < stopped.index("find_plume"), stopped


def test_killing_find_plume_mid_mission_is_masked_and_reported(ros_domain, tmp_path):
    run = tmp_path / "run"
    p = subprocess.Popen(CPT + ["launch", "--seed", "3", "--json", "--run-dir", str(run), "--set", "t_max=150",
                                "--timeout", "200", "--domain", str(ros_domain), "--isolated"],  # a process to kill
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=procs.ros_env(ros_domain))
    try:
        wait_until(lambda: "mission started" in _read(run / "logs" / "sim.log"), "the mission started",
                   lambda: time.sleep(0.05), procs=[p])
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
    # the mission ran to its end by the scorer (T_max), not by the simulator giving up on the graph
    assert "error" not in result, result
    assert "mission ended" in _read(run / "logs" / "sim.log")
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
    r = _cpt(["launch", "--isolated", "--processes", "2"], ros_domain, timeout=60)
    assert r.returncode == 2 and "--isolated" in r.stderr and "Traceback" not in r.stderr
    r = _cpt(["launch", "--isolated", "--composed"], ros_domain, timeout=60)
    assert r.returncode == 2 and "not allowed with argument" in r.stderr and "Traceback" not in r.stderr
    r = _cpt(["launch", "--processes", "0"], ros_domain, timeout=60)
    assert r.returncode == 2 and "--processes: 0 is out of range" in r.stderr


def test_verify_scenario_visits_the_point_and_the_graph_verifies_like_the_runner(ros_domain, tmp_path):
    """mission.visit_declared: the camera fires over the declared point, the verdict is in the JSON."""
    args = ["--scenario", "verify", "--seed", "5", "--json"]
    mission = _cpt(["mission", *args], ros_domain)
    launched = _cpt(["launch", *args, "--run-dir", str(tmp_path / "run"), "--timeout", "200"], ros_domain)
    assert mission.returncode == 0 and launched.returncode == 0, launched.stderr[-2000:]
    a, b = json.loads(mission.stdout), json.loads(launched.stdout)
    assert a["verified"] is True and b["verified"] is True  # seed 5 declares within 2 m: the source is in view
    assert a["t_mission_s"] == b["t_mission_s"] and a["declared"] == b["declared"]
    assert "camera fired" in run_logs(tmp_path / "run")


def test_a_lost_guidance_message_is_re_requested_and_the_result_is_unchanged(ros_domain, ros_context, tmp_path):
    """Lockstep survives a lost message: the arbiter's guidance goes through a relay (a node-scoped
    remap) that drops the answer to one tick; the simulator re-publishes that tick after 1 s, the
    arbiter answers the repeat with its last guidance, and the mission equals the runner's."""
    from rclpy import create_node
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from cpt_interfaces.msg import GuidanceCommand

    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    node = create_node("lossy_relay", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    from cpt_ros.qos import COMMANDS

    out = node.create_publisher(GuidanceCommand, "/cpt/guidance", COMMANDS)  # the simulator tracks its liveliness
    seen: dict[int, int] = {}

    def relay(msg):
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        seen[ns] = seen.get(ns, 0) + 1
        if len(seen) == 50 and seen[ns] == 1:
            return  # the 50th tick's first answer is lost
        out.publish(msg)

    node.create_subscription(GuidanceCommand, "/cpt/guidance_raw", relay, qos)
    p = subprocess.Popen(CPT + ["launch", "--seed", "2", "--json", "--domain", str(ros_domain), "--run-dir",
                                str(tmp_path / "run"), "--timeout", "200",
                                "--remap", "cpt_arbiter:/cpt/guidance:=/cpt/guidance_raw"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=procs.ros_env(ros_domain))
    try:
        while p.poll() is None:
            ex.spin_once(timeout_sec=0.01)
        stdout, stderr = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            procs.stop(p)
        node.destroy_node()
    assert p.returncode == 0, stderr[-2000:]
    assert sorted(seen.values())[-1] >= 2, "no tick was answered twice: nothing was re-requested"
    mission = _cpt(["mission", "--seed", "2", "--json"], ros_domain)
    a, b = json.loads(mission.stdout), json.loads(stdout)
    assert a["outcome"] == b["outcome"] and math.dist(a["declared"], b["declared"]) <= 1e-9
    for key in ("t_declare_s", "t_d_s", "t_mission_s", "lcdp_count"):
        assert a[key] == b[key], key
