"""Relative topic names: two namespaced graphs share one ROS domain without seeing each other."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from cpt_bringup import procs

pytestmark = pytest.mark.graph
CPT = [sys.executable, "-m", "cpt_bringup.cli.main"]


def test_two_namespaced_graphs_on_one_domain_each_equal_their_own_runner(ros_domain, tmp_path):
    """auv1 (seed 2) and auv2 (seed 5) run at once on the SAME domain; each launcher's JSON equals
    `cpt mission` for its seed (bit-identical declared point), and each graph's topics live only
    under its namespace (the run folders' params carry the namespace-free relative names)."""
    env = procs.ros_env(ros_domain)
    runs = {}
    for ns, seed in (("auv1", 2), ("auv2", 5)):
        runs[ns] = (seed, subprocess.Popen(
            CPT + ["launch", "--seed", str(seed), "--json", "--domain", str(ros_domain), "--namespace", ns,
                   "--run-dir", str(tmp_path / ns), "--timeout", "300"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env))
    out = {}
    for ns, (_, p) in runs.items():
        stdout, stderr = p.communicate(timeout=400)
        assert p.returncode == 0, stderr[-2000:]
        assert f"in namespace /{ns}" in stderr
        out[ns] = json.loads(stdout)
    for ns, (seed, _) in runs.items():
        ref = subprocess.run(CPT + ["mission", "--seed", str(seed), "--json"], capture_output=True, text=True,
                             timeout=120, env=env)
        assert ref.returncode == 0, ref.stderr
        a, b = json.loads(ref.stdout), out[ns]
        assert a["outcome"] == b["outcome"] and a["seed"] == b["seed"] == seed
        assert math.dist(a["declared"], b["declared"]) <= 1e-9
        for key in ("t_declare_s", "t_d_s", "t_mission_s", "lcdp_count"):
            assert a[key] == b[key], (ns, key)
    assert out["auv1"]["declared"] != out["auv2"]["declared"]  # different seeds, different missions


def test_namespaced_node_publishes_under_its_namespace_only(ros_domain, ros_context):
    """A node started by hand with -r __ns:=/auv7 publishes /auv7/cpt/cmd/find_plume, not /cpt/cmd/..."""
    from rclpy import create_node

    from cpt_ros.waits import wait_until

    p = subprocess.Popen([procs.executable("cpt_find_plume_node"), "--ros-args", "-r", "__ns:=/auv7"],
                         env=procs.ros_env(ros_domain), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    node = create_node("ns_probe", context=ros_context)
    try:
        wanted = {"/auv7/cpt/cmd/find_plume", "/auv7/nav/odom", "/auv7/sensors/fluorometer"}

        def names() -> set[str]:
            return {n for n, _ in node.get_topic_names_and_types()}

        # discovery brings them one by one; once the node's are in, none of its topics is outside /auv7
        wait_until(lambda: wanted <= names(), "the node's namespaced topics", procs=[p], detail=names)
        assert not {"/cpt/cmd/find_plume", "/nav/odom"} & names()
    finally:
        node.destroy_node()
        procs.stop(p, procs.STOP_DEADLINES)
