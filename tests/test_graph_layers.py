"""The optional behavior layers in the node graph (issue 8): Avoid-Obstacle with the simulator's
obstacles and sonar, Construct-Plume-Map with its OccupancyGrid maps. Same scenario + seed ⇒ the
graph gives the in-process runner's result (compared live: the cores are still being tuned)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pytest

from cpt_bringup import procs
from cpt_bringup.graph import run_logs

pytestmark = pytest.mark.graph
CPT = [sys.executable, "-m", "cpt_bringup.cli.main"]
PLUME_MAP = ["--set", "behaviors.plume_map.enabled=true"]
#: paper-scenario seeds where the plume-map layer took over at least once when this was written;
#: the test uses the first one for which the runner (live) confirms it
PLUME_MAP_SEEDS = (6, 24, 11, 1, 5, 8)


def _cpt(args, timeout=240, env=None, domain=None):
    if args[0] == "launch" and domain is not None:
        args = [*args, "--domain", str(domain)]  # never the launcher's random 1..100 (isolation)
    return subprocess.run(CPT + args, capture_output=True, text=True, timeout=timeout, env=env or procs.ros_env())


def _assert_same_mission(a: dict, b: dict) -> None:
    """graph (b) == runner (a): outcome, declared point to 1e-9 m, times, LCDPs, collisions."""
    assert a["outcome"] == b["outcome"], (a, b)
    assert (a["declared"] is None) == (b["declared"] is None), (a, b)
    if a["declared"] is not None:
        assert math.dist(a["declared"], b["declared"]) <= 1e-9, (a["declared"], b["declared"])
    for key in ("t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "collisions", "seed"):
        assert a[key] == b[key], (key, a[key], b[key])


def _mission_and_launch(args: list[str], run_dir, domain: int, record=None, launch=()) -> tuple[dict, dict]:
    """``launch``: options of the launch only (how the nodes are run)."""
    mission = _cpt(["mission", *args, "--json"])
    assert mission.returncode == 0, mission.stderr[-2000:]
    extra = ["--record", str(record)] if record else []
    launched = _cpt(["launch", *args, "--json", "--run-dir", str(run_dir), "--timeout", "150", *extra, *launch],
                    domain=domain)
    assert launched.returncode == 0, launched.stderr[-2000:]
    assert "Traceback" not in launched.stderr
    return json.loads(mission.stdout), json.loads(launched.stdout)


# -- Avoid-Obstacle -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def obstacles_run(tmp_path_factory, new_domain):
    """The obstacles scenario, seed 3 (a short mission through the rocks), recorded, its nodes split
    over two composed processes on rclpy's Python executor (the default is one, on the events executor:
    test_graph)."""
    d = tmp_path_factory.mktemp("obstacles")
    a, b = _mission_and_launch(["--scenario", "obstacles", "--seed", "3"], d / "run", new_domain(),
                              record=d / "run.mcap", launch=["--processes", "2", "--executor", "single"])
    return a, b, d


def test_obstacles_scenario_through_the_graph_equals_the_runner(obstacles_run):
    a, b, d = obstacles_run
    _assert_same_mission(a, b)
    logs = run_logs(d / "run")  # composed: every node's lines in its process's log
    assert "[cpt_avoid_obstacle]" in logs and "[cpt_plume_map]" not in logs and "Traceback" not in logs
    for name in ("cpt_sim", "cpt_find_plume", "cpt_maintain_plume", "cpt_arbiter", "cpt_declare_source"):
        assert f"[{name}]" in logs, name  # every node of the mission logged from a composed process
    params = (d / "run" / "params" / "arbiter.yaml").read_text()
    assert "avoid_obstacle" in params  # the arbiter's input list is P.behaviors_for's
    pids = json.loads((d / "run" / "pids.json").read_text())
    composed = sorted(k for k in pids if k.startswith("composed"))
    assert len(composed) == 2 and "sim" not in pids and "arbiter" not in pids  # the nodes share two processes
    codes = json.loads((d / "run" / "exit_codes.json").read_text())
    assert all(codes[k] == 0 for k in composed), codes  # stopped cleanly by the launcher's SIGINT
    for pid in pids.values():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_obstacles_bag_holds_the_sonar_scans_of_every_tick(obstacles_run):
    from cpt_bag import BagReader

    _, b, d = obstacles_run
    reader = BagReader(d / "run.mcap")
    assert reader.topics["/sonar/ranges"].type == "sensor_msgs/msg/LaserScan"
    scans = [m for _, m in reader.deserialized(["/sonar/ranges"])]
    odom = reader.topics["/nav/odom"].count
    assert len(scans) == odom > 1000  # one scan per tick, like the sensors
    s = scans[0]
    assert s.header.frame_id == "base_link" and s.angle_increment > 0.0
    assert len(s.ranges) == round((s.angle_max - s.angle_min) / s.angle_increment) + 1
    assert any(math.isfinite(r) for m in scans for r in m.ranges), "the sonar never saw a rock"


@pytest.mark.parametrize("seed", [5])
def test_obstacles_second_seed_equals_the_runner(seed, tmp_path, ros_domain):
    a, b = _mission_and_launch(["--scenario", "obstacles", "--seed", str(seed)], tmp_path / "run", ros_domain)
    _assert_same_mission(a, b)


# -- Construct-Plume-Map ------------------------------------------------------------------------
def _plume_map_seed() -> int:
    from cpt_mission.mission import Mission
    from cpt_mission.scenario import load_scenario

    sc = load_scenario("paper")
    sc["behaviors"]["plume_map"]["enabled"] = True
    for seed in PLUME_MAP_SEEDS:
        m = Mission(sc, seed, trace=True)
        m.run()
        if "plume_map" in m.trace.active:
            return seed
    raise AssertionError(f"the plume-map layer never became active on seeds {PLUME_MAP_SEEDS}: pick new ones")


@pytest.fixture(scope="module")
def plume_map_run(tmp_path_factory, new_domain):
    d = tmp_path_factory.mktemp("plume_map")
    seed = _plume_map_seed()
    a, b = _mission_and_launch(["--seed", str(seed), *PLUME_MAP], d / "run", new_domain(), record=d / "run.mcap")
    return seed, a, b, d


def test_plume_map_layer_through_the_graph_equals_the_runner(plume_map_run):
    seed, a, b, d = plume_map_run
    _assert_same_mission(a, b)
    assert "plume_map" in (d / "run" / "params" / "arbiter.yaml").read_text()
    assert "maps 40 x 40 cells of 2.5 m" in run_logs(d / "run")


def test_plume_map_bag_has_both_maps_as_occupancy_grids(plume_map_run):
    from cpt_bag import BagReader
    from cpt_behaviors.core.plume_map import PlumeMap
    from cpt_mission import params as P
    from cpt_mission.scenario import load_scenario

    seed, _, b, d = plume_map_run
    sc = load_scenario("paper")
    sc["behaviors"]["plume_map"]["enabled"] = True
    grid = PlumeMap(P.plume_map_params(sc).map).grid_info
    reader = BagReader(d / "run.mcap")
    for topic in ("/cpt/plume_map", "/cpt/source_likelihood"):
        assert reader.topics[topic].type == "nav_msgs/msg/OccupancyGrid", topic
        maps = [m for _, m in reader.deserialized([topic])]
        # one per map_publish_period (1 s of ROS time) over the mission
        assert len(maps) >= 0.8 * b["t_mission_s"], (topic, len(maps))
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in maps]
        assert all(0.99 <= t1 - t0 <= 1.01 for t0, t1 in zip(stamps, stamps[1:], strict=False)), topic
        last = maps[-1]
        assert last.header.frame_id == "map"
        assert (last.info.width, last.info.height) == (grid.width, grid.height)
        assert last.info.resolution == pytest.approx(grid.resolution)
        assert (last.info.origin.position.x, last.info.origin.position.y) == (grid.origin_x, grid.origin_y)
        for m in maps:
            assert len(m.data) == grid.width * grid.height
            assert 0 <= min(m.data) and max(m.data) <= 100, topic
        if topic == "/cpt/source_likelihood":
            assert max(last.data) == 100  # relative scaling: the most likely cell is 100
        else:
            assert max(max(m.data) for m in maps) > 0, "the presence map never saw odor"


# -- Avoid-Obstacle node on its own: bad scans ----------------------------------------------------
BEAM = math.radians(3.0)


def _laser(stamp, n=61, inc=BEAM, a0=-math.pi / 2, ranges=None):
    from sensor_msgs.msg import LaserScan

    m = LaserScan()
    m.header.stamp, m.header.frame_id = stamp, "base_link"
    m.angle_min, m.angle_increment = a0, inc
    m.angle_max = a0 + 60 * inc
    m.range_min, m.range_max = 0.5, 30.0
    m.ranges = list(ranges) if ranges is not None else [math.inf] * n
    return m


def test_avoid_node_counts_bad_scans_keeps_commanding_and_gates_on_the_previous_guidance(ros_context, spawn):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy import create_node
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import LaserScan

    from cpt_interfaces.msg import Concentration, GuidanceCommand
    from cpt_ros.qos import COMMANDS
    from cpt_ros.waits import DiagnosticsLog, wait_until
    from cpt_ros.wire import ns_to_stamp

    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    from cpt_behaviors.core.avoid_obstacle import AvoidObstacle

    wish = hasattr(AvoidObstacle, "notify_wanted")  # the lower layers' commands are an input too
    from cpt_ros.matched import ReadyLog, expect_argv

    p = spawn([procs.executable("cpt_avoid_obstacle_node"), "--ros-args", "-p", "lockstep:=true",
               "-p", "lockstep_wait:=5.0", "-p", "lower_layers:=[find_plume]",
               *expect_argv({**{t: (1, 0) for t in ("nav/odom", "sensors/current", "sensors/fluorometer",
                                                   "sonar/ranges", "cpt/guidance", "cpt/cmd/find_plume")},
                             "cpt/cmd/avoid_obstacle": (0, 1)})])
    node = create_node("fake_sim", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    pubs = {"odom": node.create_publisher(Odometry, "/nav/odom", qos),
            "cur": node.create_publisher(TwistStamped, "/sensors/current", qos),
            "conc": node.create_publisher(Concentration, "/sensors/fluorometer", qos),
            "scan": node.create_publisher(LaserScan, "/sonar/ranges", qos),
            # the lockstep chain's profile: the node tracks these writers' liveliness
            "guid": node.create_publisher(GuidanceCommand, "/cpt/guidance", COMMANDS),
            "lower": node.create_publisher(GuidanceCommand, "/cpt/cmd/find_plume", COMMANDS)}
    cmds: dict[int, GuidanceCommand] = {}
    diags, avoid = DiagnosticsLog(), "cpt_avoid_obstacle"
    subs = [node.create_subscription(GuidanceCommand, "/cpt/cmd/avoid_obstacle",
                                     lambda m: cmds.setdefault(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m),
                                     qos),
            node.create_subscription(DiagnosticArray, "/diagnostics", diags, qos)]
    ready = ReadyLog.subscribe(node)

    def step():
        ex.spin_once(timeout_sec=0.01)

    wait_until(lambda: all(pub.get_subscription_count() > 0 for pub in pubs.values())
               and all(sub.get_publisher_count() > 0 for sub in subs), "the node's endpoints matched", step,
               procs=[p])
    ready.wait(avoid, step, procs=[p])  # and its readers matched these writers: tick 1 is sent once

    def stamp(k):
        from builtin_interfaces.msg import Time

        sec, nsec = ns_to_stamp(100 * 10**9 + k * 10**8)
        return Time(sec=sec, nanosec=nsec)

    def sensors(k, x):
        o = Odometry()
        o.header.stamp, o.header.frame_id = stamp(k), "map"
        o.pose.pose.position.x, o.pose.pose.orientation.w = x, 1.0  # heading east
        pubs["odom"].publish(o)
        c = TwistStamped()
        c.header.stamp = stamp(k)
        c.twist.linear.x = 2.0
        pubs["cur"].publish(c)
        f = Concentration(concentration=0.0)
        f.header.stamp = stamp(k)
        pubs["conc"].publish(f)

    def guidance(k, lower=True):
        g = GuidanceCommand(behavior="find_plume", active=True, heading=0.0, speed=2.0)
        g.header.stamp = stamp(k)
        pubs["guid"].publish(g)
        if lower:  # the lower layer's own command of the tick (what the arbiter chose)
            pubs["lower"].publish(g)

    def lower(k):
        g = GuidanceCommand(behavior="find_plume", active=True, heading=0.0, speed=2.0)
        g.header.stamp = stamp(k)
        pubs["lower"].publish(g)

    def answered(k):
        return cmds.get(100 * 10**9 + k * 10**8)

    def answer(k):
        return wait_until(lambda: answered(k), f"the command of tick {k}", step, procs=[p])

    late = [0]  # messages sent for ticks already stepped: each is counted "late or repeated inputs"

    def handled(k, marker=None):
        """Wait until the node holds tick k's sensors (its ``ticks`` count) and, with a ``marker`` (a
        message for a tick already stepped, sent on the topic last written), everything sent before the
        marker on that topic: one writer's messages arrive in order. Then a missing step is a fact."""
        if marker is not None:
            marker()
            late[0] += 1
        diags.wait(avoid, {"ticks": k, "late or repeated inputs": late[0]}, step, procs=[p])

    rock = [math.inf] * 61
    rock[28:33] = [5.0] * 5  # a rock 5 m dead ahead
    bad = {
        2: _laser(stamp(2), n=10),  # ranges length mismatch
        3: _laser(stamp(3), inc=-BEAM),  # negative increment
        4: _laser(stamp(4), a0=math.nan),  # non-finite geometry
        5: _laser(stamp(5), ranges=[math.nan] * 30 + [-math.inf] + [math.inf] * 30),  # NaN = no return
    }
    x = 50.0
    for k in range(1, 8):
        if k == 2:
            guidance(1)  # first the previous guidance: only the scan is missing
        sensors(k, x)
        if k == 2:
            handled(2)
            assert answered(2) is None, "stepped tick 2 before its sonar scan"
        pubs["scan"].publish(bad.get(k) or _laser(stamp(k), ranges=rock if k >= 6 else None))
        if k >= 3:  # now scan and sensors are in: only the previous guidance is missing
            handled(k, lambda k=k: pubs["scan"].publish(_laser(stamp(k - 1))))
            assert answered(k) is None, f"stepped tick {k} before the guidance of tick {k - 1}"
            if wish and k == 4:  # the guidance alone is not enough: the lower layers' wish of k-1 too
                guidance(k - 1, lower=False)
                handled(k, lambda k=k: guidance(k - 2, lower=False))
                assert answered(k) is None, f"stepped tick {k} before the lower layers' tick {k - 1}"
                lower(k - 1)
            else:
                guidance(k - 1)
        answer(k)
        x += 0.2
    ticks = sorted(cmds)
    assert len(ticks) == 7
    assert not any(cmds[ns].active for ns in ticks[:4]), "active in open water"
    assert cmds[ticks[-1]].active, "a rock 5 m ahead did not make Avoid-Obstacle take over"
    # the diagnostics of the last tick: they count every scan asserted below
    counts = diags.wait(avoid, {"ticks with sonar": 4, "ticks without sonar": 3}, step, procs=[p])
    assert p.poll() is None, "node died on bad input"
    # one diagnostics key per reason (a fixed set), the detail of each rejection in the log
    rejected = {k: int(v) for k, v in counts.items() if k.startswith("rejected sonar/ranges")}
    assert rejected == {"rejected sonar/ranges: unusable scan geometry": 3}, counts
    assert int(counts.get("scan beams NaN (no return)", 0)) == 30, counts
    assert int(counts.get("scan beams -inf (too close, as range_min)", 0)) == 1, counts
    assert int(counts.get("ticks without sonar", 0)) == 3, counts
    assert "inputs masked as silent" not in counts, counts
    procs.stop(p)
    err = p.stderr.read()
    assert "rejected sonar/ranges message" in err and "Traceback" not in err
    assert "10 ranges" in err or "angle_increment" in err  # the detail is logged (throttled), not a key
