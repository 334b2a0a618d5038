"""A vehicle integration: an outside-style vehicle simulator drives `cpt launch --no-sim --use-sim-time`.

The vehicle (``tests/vehicle_sim_child.py``, its own plume and kinematics, no cpt code) publishes a raw
Float32 fluorometer with noise below zero at 1 Hz, a TwistStamped current at 1 Hz with 0.3 s latency,
best-effort odometry at 10 Hz and its own /clock at up to 8x real time, each step waiting for cpt's answer to it. cpt reads them through the scenario's
adapters and calibration, declares the source, brings the vehicle home and hands it back with a hold.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy import create_node
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from cpt_bringup import procs
from cpt_ros.waits import DEADLINE_S, DiagnosticsLog, wait_until

pytestmark = pytest.mark.graph
HERE = __import__("pathlib").Path(__file__).resolve().parent
SOURCE, HOME = (20.0, 0.0), (80.0, -30.0)
RATE = 8.0  # the vehicle's clock, x real time, at most: it waits for cpt's answer to each step (SYNC_S)
# a step waits at most this many s of wall time for its guidance (vehicle_sim_child.py's --sync): free-running,
# the graph behind beside CI's other work answered seconds of sim time late, the vehicle stopped or
# overshot, and missions took 480-840 s of sim time instead of ~180 (a CI run's wall bound failed on it)
SYNC_S = 2.0
VEHICLE_SETS = [
    "sensors.fluorometer.msg_type=std_msgs/Float32", "sensors.fluorometer.offset=0.05",
    "sensors.fluorometer.gain=1000",  # volts -> concentration units: 1 mV per unit above the 0.05 V dark offset
    "sensors.fluorometer.rate=1", "sensors.current.rate=1", "sensors.nav.rate=10",
    "behaviors.threshold=10",  # 5 sigma of the 2-unit background noise
    # the derived maximum ages (1 Hz sensors 3.0 s, 10 Hz odometry 0.75 s) and the arbiter's command
    # timeout (0.5 s) are 375, 94 and 62 ms of wall time at 8x: on a shared 2-core machine the nodes'
    # scheduling alone exceeds them (docs/vehicle.md, "6. Clock": raise them with the clock's rate). 4.0 s = 500 ms of wall
    # time at 8x; 2.0 s gave 2 stale ticks, free-running, with a second `make test` running beside this one (load ~8)
    "sensors.max_age.odom=4.0", "sensors.max_age.current=4.0", "sensors.max_age.fluorometer=4.0",
    "mission.command_timeout=4.0",
]
# the mission's bound is on the vehicle's clock, as a mission's is: the vehicle ends its run after this
# many sim s (6x the ~180 s a mission takes idle, 3x the most seen under load); the wall deadline is for
# a hang only (within pytest-timeout's 600)
T_END_SIM = 1200.0
HANG_S = 540.0
REMAPS = ["/nav/odom:=/auv/odom", "/sensors/current:=/auv/current", "/sensors/fluorometer:=/auv/fluorometer"]
LAYER_NODES = ("cpt_find_plume", "cpt_maintain_plume", "cpt_reacquire_plume", "cpt_declare_source", "cpt_geofence")


def _counts(diags: list, node: str) -> dict[str, int]:
    """The last counters a node published (they are cumulative)."""
    out: dict[str, int] = {}
    for arr in diags:
        for st in arr.status:
            if st.name.endswith("/" + node):
                out = {kv.key: int(kv.value) for kv in st.values if kv.value.isdigit()}
    return out


def _stderr(p: subprocess.Popen) -> str:
    """The end of an exited process's stderr (a running one's pipe is not read: it would block)."""
    return p.stderr.read()[-3000:] if p.poll() is not None else "still running"


def test_outside_vehicle_simulator_on_sim_time_declares_and_comes_home(ros_context, ros_domain, tmp_path):
    t_wall = time.monotonic()
    launcher = subprocess.Popen(
        [sys.executable, "-m", "cpt_bringup.cli.main", "launch", "--no-sim", "--use-sim-time", "--json",
         "--domain", str(ros_domain), "--run-dir", str(tmp_path / "run"),
         *[a for r in REMAPS for a in ("--remap", r)], *[a for s in VEHICLE_SETS for a in ("--set", s)]],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=procs.ros_env(ros_domain))
    vehicle = None
    try:
        node = create_node("vehicle_test_observer", context=ros_context)
        ex = SingleThreadedExecutor(context=ros_context)
        ex.add_node(node)
        diags: list = []
        states: list[str] = []
        node.create_subscription(DiagnosticArray, "/diagnostics", diags.append,
                                 QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
        latched = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)  # deep: every change, none overwritten
        active: list[str] = []
        node.create_subscription(String, "/cpt/mission_state", lambda m: states.append(m.data), latched)
        node.create_subscription(String, "/cpt/active_behavior", lambda m: active.append(m.data), latched)
        guidance_topic = "/cpt/guidance"

        def step():
            ex.spin_once(timeout_sec=0.1)

        # every layer node, the arbiter and the launcher read odometry
        wait_until(lambda: node.count_publishers(guidance_topic) >= 1 and node.count_subscribers("/auv/odom") >= 7,
                   "the graph up", step, procs=[launcher], detail=lambda: _stderr(launcher))
        vehicle = subprocess.Popen([sys.executable, str(HERE / "vehicle_sim_child.py"), "--rate", str(RATE),
                                    "--t-end", str(T_END_SIM), "--sync", str(SYNC_S),
                                    "--report", str(tmp_path / "vehicle.json")],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                   env=procs.ros_env(ros_domain))
        # the mission ends by itself, or the vehicle's clock runs out (T_END_SIM): no wall-time bound
        wait_until(lambda: launcher.poll() is not None or vehicle.poll() is not None, "the mission's end", step,
                   deadline_s=HANG_S)
        if launcher.poll() is None and (vehicle.returncode != 0 or json.loads(
                (tmp_path / "vehicle.json").read_text())["mission_state"] not in ("complete", "aborted")):
            procs.stop(launcher, (DEADLINE_S, 5.0))  # out of sim time: Ctrl-C aborts, the JSON still comes
        out, err = launcher.communicate(timeout=DEADLINE_S)  # (a vehicle that saw the end leaves before it)
        vehicle.wait(timeout=DEADLINE_S)
    finally:
        for p in (launcher, vehicle):
            if p is not None and p.poll() is None:
                procs.stop(p)
    wall = time.monotonic() - t_wall
    assert launcher.returncode == 0, err[-3000:]
    result = json.loads(out)
    report = json.loads((tmp_path / "vehicle.json").read_text())
    post_mortem = {"counters": {n: _counts(diags, n) for n in (*LAYER_NODES, "cpt_arbiter")}, "active": active,
                   "states": states, "result": result, "vehicle": report, "wall_s": wall}
    (tmp_path / "diagnostics.json").write_text(json.dumps(post_mortem, indent=1))  # for a failure's post-mortem
    summary = {k: result.get(k) for k in ("mission_state", "aborted", "t_declare_s", "t_mission_s")} | {
        k: report.get(k) for k in ("t_sim", "wall_s", "mission_state")} | {"launcher_wall_s": round(wall, 1)}

    # the launcher's JSON: complete, relative times, nothing that needs a simulator's truth, no seed
    assert result["mission_complete"] is True and result["mission_state"] == "complete" and result["aborted"] is None, (
        summary, err[-2000:])
    assert result["t_declare_s"] is not None and result["t_mission_s"] > result["t_declare_s"] > 0
    assert result["outcome"] is None and result["error_m"] is None and "seed" not in result
    declared_error = math.dist(result["declared"], SOURCE)
    assert declared_error < 5.0, result

    # home, and handed back with a hold at the vehicle's own heading
    home_dist = math.hypot(report["x"] - HOME[0], report["y"] - HOME[1])
    assert home_dist <= 2.0 + 1.0, report  # the home radius, plus the ticks the hold takes to arrive
    hold = report["last_guidance"]
    assert hold["behavior"] == "hold" and hold["speed"] == 0.0
    assert abs(math.remainder(hold["heading"] - report["yaw"], 2 * math.pi)) < 0.05, report
    assert states[-1] == "complete" and "declared" in states

    # no stale ticks and no flapping to a safe stop once the sensors are in
    stale = {n: _counts(diags, n).get("stale ticks", 0) for n in LAYER_NODES}
    assert sum(stale.values()) == 0, {n: _counts(diags, n) for n in LAYER_NODES}
    first = next(i for i, a in enumerate(active) if a != "stop")
    assert "stop" not in active[first:], (active, _counts(diags, "cpt_arbiter"))  # a safe stop = nothing fresh
    after = active[active.index("declare_source"):]
    assert set(after) <= {"declare_source", "hold"} and after[-1] == "hold", after
    switches = sum(1 for a, b in zip(active, active[1:], strict=False) if a != b)
    print(f"declared error {declared_error:.2f} m, home {home_dist:.2f} m, stale ticks {sum(stale.values())}, "
          f"{switches} behavior switches, wall {wall:.1f} s, "
          f"mission {result['t_mission_s']:.0f} s of sim time, steps waited out {report['unsynced_steps']}")  # the wall time is a figure, not a claim


def test_ctrl_c_aborts_and_the_arbiter_hands_back_with_a_hold_at_the_vehicle_heading(ros_context, ros_domain,
                                                                                     tmp_path, ctrl_c):
    """Ctrl-C mid-mission: the launcher aborts, the arbiter's last command is a hold (speed 0, the vehicle's
    heading 1.2 rad), never a heading-0 safe stop before navigation; JSON and exit code say so."""

    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.qos import qos_profile_sensor_data
    from std_msgs.msg import Float64

    from cpt_interfaces.msg import GuidanceCommand

    launcher = subprocess.Popen(
        [sys.executable, "-m", "cpt_bringup.cli.main", "launch", "--no-sim", "--json", "--domain", str(ros_domain),
         "--run-dir", str(tmp_path / "run"), "--timeout", "60", *[a for r in REMAPS for a in ("--remap", r)],
         "--set", "sensors.fluorometer.msg_type=std_msgs/Float64", "--set", "sensors.nav.msg_type=nav_msgs/Odometry"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=procs.ros_env(ros_domain))
    try:
        node = create_node("handback_vehicle", context=ros_context)
        ex = SingleThreadedExecutor(context=ros_context)
        ex.add_node(node)
        odom = node.create_publisher(Odometry, "/auv/odom", qos_profile_sensor_data)  # best effort
        cur = node.create_publisher(TwistStamped, "/auv/current", qos_profile_sensor_data)
        fl = node.create_publisher(Float64, "/auv/fluorometer", qos_profile_sensor_data)
        guidance: list[GuidanceCommand] = []
        reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        guidance_sub = node.create_subscription(GuidanceCommand, "/cpt/guidance", guidance.append, reliable)
        diag = DiagnosticsLog()
        node.create_subscription(DiagnosticArray, "/diagnostics", diag, reliable)

        def step():
            ex.spin_once(timeout_sec=0.1)

        wait_until(lambda: odom.get_subscription_count() >= 7 and guidance_sub.get_publisher_count() >= 1,
                   "the graph up, the arbiter's guidance matched", step, procs=[launcher],
                   detail=lambda: _stderr(launcher))
        # the arbiter has ticked without navigation while this reader was matched: its count of such ticks
        # grew between two of its diagnostics received since (not a fixed spin), and it said nothing
        arbiter, key = "cpt_arbiter", "ticks before navigation"
        seen = diag.messages(arbiter)
        wait_until(lambda: diag.messages(arbiter) > seen, "the arbiter's diagnostics", step, procs=[launcher])
        first = diag.count(arbiter, key)
        wait_until(lambda: diag.count(arbiter, key) > first, f"the arbiter counting {key}", step, procs=[launcher],
                   detail=lambda: diag.of(arbiter))
        assert not guidance, "guidance before any navigation (it could only say heading 0)"
        yaw = 1.2

        def publish():
            stamp = node.get_clock().now().to_msg()
            o = Odometry()
            o.header.stamp, o.header.frame_id = stamp, "map"
            o.pose.pose.position.x, o.pose.pose.position.y = 50.0, 0.0
            o.pose.pose.orientation.z, o.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            odom.publish(o)
            c = TwistStamped()
            c.header.stamp = stamp
            c.twist.linear.x = 2.0
            cur.publish(c)
            fl.publish(Float64(data=-0.02))

        def drive():  # the vehicle's streams at 10 Hz
            publish()
            step()

        wait_until(lambda: any(g.behavior == "find_plume" and g.speed > 0 for g in guidance), "Find-Plume commanding",
                   drive, procs=[launcher], detail=lambda: [g.behavior for g in guidance[-5:]])
        stops = [g.heading for g in guidance if g.behavior in ("stop", "hold")]
        assert all(h == pytest.approx(yaw, abs=1e-6) for h in stops), stops  # a stop holds the vehicle's heading
        result, err = ctrl_c(launcher, drive)
    finally:
        if launcher.poll() is None:
            procs.stop(launcher)
    assert result["mission_complete"] is False and "seed" not in result
    last = guidance[-1]
    assert last.behavior == "hold" and last.speed == 0.0 and last.heading == pytest.approx(yaw, abs=1e-6)
    assert "deprecated" not in err


@pytest.mark.parametrize("args, words", [
    (["--no-sim", "--realtime", "4"], "--realtime"),
    (["--use-sim-time"], "--use-sim-time is for --no-sim"),
    (["--keep-alive"], "--keep-alive is for --no-sim"),
])
def test_launch_refuses_flags_that_do_not_apply_in_one_line(args, words, capsys, tmp_path):
    from cpt_bringup.cli.main import main

    assert main(["launch", *args, "--run-dir", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "run").exists()


def test_a_sensor_slower_than_its_declared_rate_is_named_once_in_the_launchers_output(ros_domain, tmp_path):
    """A new user's first try: a 1 Hz current meter with ``sensors.current.rate`` left at its 10 Hz default.
    The launcher says once which rate it measured, which one is declared and the key to set, instead of
    the layers repeating "no fresh sensor data" in their logs only."""
    sets = [s for s in VEHICLE_SETS if not s.startswith(("sensors.current.rate", "sensors.max_age.current"))]
    launcher = subprocess.Popen(
        [sys.executable, "-m", "cpt_bringup.cli.main", "launch", "--no-sim", "--use-sim-time", "--json",
         "--domain", str(ros_domain), "--run-dir", str(tmp_path / "run"), "--timeout", "30",
         *[a for r in REMAPS for a in ("--remap", r)], *[a for s in sets for a in ("--set", s)]],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=procs.ros_env(ros_domain))
    vehicle = subprocess.Popen([sys.executable, str(HERE / "vehicle_sim_child.py"), "--rate", "1",
                                "--report", str(tmp_path / "vehicle.json")],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=procs.ros_env(ros_domain))
    try:
        out, err = launcher.communicate(timeout=240)  # --timeout 30 s of mission, then the hand-back
    finally:
        for p in (launcher, vehicle):
            if p.poll() is None:
                procs.stop(p)
    assert launcher.returncode == 0, err[-3000:]
    lines = [ln for ln in err.splitlines() if "sensors/current arrives at" in ln]
    assert len(lines) == 1, err[-3000:]
    assert "sensors.current.rate is 10 Hz" in lines[0] and "set sensors.current.rate: 1" in lines[0], lines[0]
