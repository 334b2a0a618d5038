"""Train here, run on the vehicle (issue 26, item 4): a policy of ``cpt/PlumeTracing-v0`` run as a layer
(``cpt_gym.policy.policy_layer``) flies the mission the environment flies with it, tick for tick, in the
in-process runner and in the node graph.

The policy is examples/cpt_policy_example's scripted ``upflow_cast``, installed as test_plugins.py
installs its example: into a folder of this test's own that only the processes started here see
(``PYTHONPATH``), so the other tests keep cpt's own registry.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "cpt_policy_example"
CPT = [sys.executable, "-m", "cpt_bringup.cli.main"]
#: a seed on which upflow_cast arrives (183 s), declares (344 s) and is home (369 s) by the paper's rule
SEED = 5

#: run in a process that sees the plugin: the environment driven by the policy, then the runner with
#: the policy as the layer of the strategy upflow_cast, its policy calls recorded; both as JSON
_BOTH = r"""
import json, sys
import gymnasium as gym
import cpt_gym  # noqa: F401
from cpt_mission.mission import Mission
from cpt_mission.scenario import load_scenario
from cpt_policy_example.policy import upflow_cast

seed, sets = int(sys.argv[1]), sys.argv[2:]
obs_list = lambda o: {k: v.tolist() for k, v in o.items()}

env = gym.make("cpt/PlumeTracing-v0", sets=sets)
obs, _ = env.reset(seed=seed)
sim = env.unwrapped.sim
e = {"obs": [obs_list(obs)], "actions": [], "xy": [list(sim.world.vehicle_state())[:2]]}
while True:
    a = upflow_cast(obs)
    e["actions"].append([float(a[0]), float(a[1])])
    obs, _, terminated, truncated, info = env.step(a)
    e["obs"].append(obs_list(obs))
    e["xy"].append(list(sim.world.vehicle_state())[:2])
    if terminated or truncated:
        e["end"] = [terminated, truncated, info["mission"]["t_arrive_s"]]
        break

m = Mission(load_scenario("paper", [*sets, "strategy=upflow_cast"]), seed, trace=True)
core = m.cores["upflow_cast"]
r = {"obs": [], "actions": []}
policy = core.policy

def recorded(o):
    r["obs"].append(obs_list(o))
    a = policy(o)
    r["actions"].append([float(a[0]), float(a[1])])
    return a

core.policy = recorded
result = m.run()
r["xy"] = [list(p) for p in zip(m.trace.x, m.trace.y)]
r["active"] = list(m.trace.active)
r["result"] = result
print(json.dumps({"env": e, "runner": r}))
"""


def _with_path(env: dict, folder: Path) -> dict:
    return {**env, "PYTHONPATH": os.pathsep.join(p for p in (str(folder), env.get("PYTHONPATH")) if p)}


@pytest.fixture(scope="module")
def site(install_example) -> Path:
    """A folder holding the installed example (its package and its dist-info with the entry points)."""
    target = install_example(EXAMPLE)
    return target


def _cpt(args: list[str], env: dict, timeout: float = 600) -> dict:
    done = subprocess.run(CPT + args, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr[-2000:]
    return json.loads(done.stdout)


def test_the_examples_own_tests_pass_installed(site):
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(EXAMPLE / "tests")],
                          capture_output=True, text=True, timeout=300, env=_with_path(os.environ, site), cwd=ROOT)
    assert done.returncode == 0, done.stdout[-3000:]
    assert " passed" in done.stdout


def test_cpt_montecarlo_and_benchmark_run_the_policy(site, tmp_path):
    env = _with_path(os.environ, site)
    short = ["--set", "t_max=150", "--workers", "1", "--seed", "3"]
    mc = _cpt(["montecarlo", "--runs", "2", "--set", "strategy=upflow_cast", *short, "--out", str(tmp_path / "mc"),
               "--json"], env)
    assert mc["runs"] == 2 and mc["active_share"] == {"upflow_cast": 1.0}, mc
    bm = _cpt(["benchmark", "--strategies", "paper,upflow_cast", "--runs", "1", *short, "--out", str(tmp_path / "bm"),
               "--json"], env)
    assert [c["strategy"] for c in bm["cells"]] == ["paper", "upflow_cast"]


def test_the_policy_in_the_env_equals_the_policy_layer_in_the_runner_tick_for_tick(site):
    """Until the environment's episode ends (the arrival), the layer's policy gets the environment's
    observation at every tick, answers the same action, the layer drives (nothing above it bids) and
    the vehicle's true track is the environment's."""
    done = subprocess.run([sys.executable, "-c", _BOTH, str(SEED)], capture_output=True, text=True, timeout=600,
                          env=_with_path(os.environ, site), cwd=ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout)
    e, r = out["env"], out["runner"]
    terminated, truncated, t_arrive = e["end"]
    assert terminated and not truncated  # the episode ends on arrival, the runner's mission goes on
    n = len(e["obs"])
    assert len(r["obs"]) > n and any(o["time_since_detection"] == [0.0] for o in e["obs"])  # it met the plume
    for k in range(n):
        assert r["obs"][k] == e["obs"][k], k
        assert r["xy"][k] == e["xy"][k], k
        assert r["active"][k] == "upflow_cast", k
    for k in range(n - 1):
        assert r["actions"][k] == e["actions"][k], k
    assert r["result"]["t_arrive_s"] == t_arrive
    assert r["result"]["strategy"] == "upflow_cast" and r["result"]["lcdp_count"] > 0


def test_the_policy_layer_through_the_graph_equals_the_runner(site, ros_domain, tmp_path):
    """``cpt launch`` (the generic layer node running the policy, in lockstep) flies the runner's mission:
    the same LCDPs, the same declaration and way home (tests/test_graph_peers.py's comparison)."""
    from cpt_bringup import procs
    from cpt_bringup.graph import run_logs

    sys.path.insert(0, str(Path(__file__).parent))
    from test_graph_peers import assert_same_mission

    env = _with_path(procs.ros_env(), site)
    args = ["--seed", str(SEED), "--set", "strategy=upflow_cast", "--json"]
    mission = _cpt(["mission", *args], env)
    assert mission["outcome"] == "success" and mission["t_arrive_s"] is not None
    run = tmp_path / "run"
    launched = _cpt(["launch", *args, "--domain", str(ros_domain), "--run-dir", str(run), "--timeout", "400"], env)
    assert_same_mission(mission, launched, "upflow_cast")
    assert launched["t_arrive_s"] == mission["t_arrive_s"] and launched["min_distance_m"] == mission["min_distance_m"]
    assert "[cpt_upflow_cast]: upflow_cast ready (lockstep mode; inputs sensing)" in run_logs(run)


def test_the_policy_layer_commands_a_vehicle_on_its_topics_and_hands_back_on_ctrl_c(site, ros_context, ros_domain,
                                                                                   tmp_path, ctrl_c):
    """``cpt launch --no-sim`` (tests/test_vehicle.py's hand-back case, the policy's strategy): on a
    vehicle's own topics the policy's node commands the vehicle with the policy's action (up-flow
    against the current, then across it: no detection comes); Ctrl-C aborts, with a hold."""

    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy import create_node
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from std_msgs.msg import Float64

    from cpt_bringup import procs
    from cpt_interfaces.msg import GuidanceCommand
    from cpt_ros.waits import wait_until

    remaps = ["/nav/odom:=/auv/odom", "/sensors/current:=/auv/current", "/sensors/fluorometer:=/auv/fluorometer"]
    launcher = subprocess.Popen(
        [*CPT, "launch", "--no-sim", "--json", "--domain", str(ros_domain), "--run-dir", str(tmp_path / "run"),
         "--timeout", "60", *[a for r in remaps for a in ("--remap", r)], "--set", "strategy=upflow_cast",
         "--set", "sensors.fluorometer.msg_type=std_msgs/Float64", "--set", "sensors.nav.msg_type=nav_msgs/Odometry"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_with_path(procs.ros_env(ros_domain), site))
    try:
        node = create_node("policy_vehicle", context=ros_context)
        ex = SingleThreadedExecutor(context=ros_context)
        ex.add_node(node)
        odom = node.create_publisher(Odometry, "/auv/odom", qos_profile_sensor_data)
        cur = node.create_publisher(TwistStamped, "/auv/current", qos_profile_sensor_data)
        fl = node.create_publisher(Float64, "/auv/fluorometer", qos_profile_sensor_data)
        guidance: list[GuidanceCommand] = []
        guidance_sub = node.create_subscription(GuidanceCommand, "/cpt/guidance", guidance.append,
                                                QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))

        def drive():  # the vehicle's streams, at 10 Hz of wall time at most
            stamp = node.get_clock().now().to_msg()
            o = Odometry()
            o.header.stamp, o.header.frame_id = stamp, "map"
            o.pose.pose.position.x, o.pose.pose.position.y = 50.0, 0.0
            o.pose.pose.orientation.w = 1.0
            odom.publish(o)
            c = TwistStamped()
            c.header.stamp = stamp
            c.twist.linear.x = 2.0
            cur.publish(c)
            fl.publish(Float64(data=-0.02))
            ex.spin_once(timeout_sec=0.1)

        def stderr() -> str:
            return launcher.stderr.read() if launcher.poll() is not None else ""

        # the policy's node, the other layers, the arbiter and the launcher read odometry
        wait_until(lambda: odom.get_subscription_count() >= 4 and guidance_sub.get_publisher_count() >= 1,
                   "the graph up", lambda: ex.spin_once(timeout_sec=0.1), procs=[launcher], detail=stderr)
        ours = lambda: [g for g in guidance if g.behavior == "upflow_cast"]  # noqa: E731
        wait_until(lambda: any(abs(g.heading) == pytest.approx(math.pi / 2) for g in ours()),
                   "the policy surging up-flow, then casting across", drive, procs=[launcher],
                   detail=lambda: [(g.behavior, g.heading) for g in guidance[-5:]])
        commanded = ours()
        assert all(g.speed == 2.0 for g in commanded)
        assert abs(commanded[0].heading) == pytest.approx(math.pi)  # up-flow, against the +x current
        ctrl_c(launcher, drive)
    finally:
        if launcher.poll() is None:
            procs.stop(launcher)
    assert guidance[-1].behavior == "hold" and guidance[-1].speed == 0.0
