"""The graph launcher: each cpt node as its own process, configured from the scenario.

No ros2launch exists here, so cpt starts its own graph: it writes one params file per node
(from the same dataclasses the in-process runner uses), spawns the console scripts with
``--ros-args --params-file``, waits until every node and topic match has been discovered
(naming what is missing on timeout), starts the simulator, collects /sim/mission_result and
tears everything down (SIGINT -> SIGTERM -> SIGKILL with deadlines). Each node's log stays in
the run folder.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from cpt_bringup import procs
from cpt_bringup.core import params as P
from cpt_bringup.core.mission import BEHAVIORS
from cpt_bringup.errors import CptError


@dataclass(frozen=True)
class NodeSpec:
    key: str          # short name used for files
    executable: str   # console script
    name: str         # ROS node name


SIM = NodeSpec("sim", "cpt_sim_node", "cpt_sim")
BEHAVIOR_NODES = (
    NodeSpec("find_plume", "cpt_find_plume_node", "cpt_find_plume"),
    NodeSpec("maintain_plume", "cpt_maintain_plume_node", "cpt_maintain_plume"),
    NodeSpec("reacquire_plume", "cpt_reacquire_plume_node", "cpt_reacquire_plume"),
    NodeSpec("declare_source", "cpt_declare_source_node", "cpt_declare_source"),
    NodeSpec("arbiter", "cpt_arbiter_node", "cpt_arbiter"),
)
#: the optional layers (P.behaviors_for adds them to a scenario), each a behavior node of its own
LAYER_NODES = {
    "plume_map": NodeSpec("plume_map", "cpt_plume_map_node", "cpt_plume_map"),
    "avoid_obstacle": NodeSpec("avoid_obstacle", "cpt_avoid_obstacle_node", "cpt_avoid_obstacle"),
}
RECORDER = NodeSpec("recorder", "cpt_recorder_node", "cpt_recorder")
VERIFIER = NodeSpec("verification", "cpt_source_verification_node", "cpt_source_verification")


def layer_specs(scenario: dict) -> tuple[NodeSpec, ...]:
    """Node specs of the scenario's optional layers, in P.behaviors_for (priority) order."""
    return tuple(LAYER_NODES[b] for b in P.behaviors_for(scenario) if b in LAYER_NODES)


def sim_topics(scenario: dict) -> dict[str, tuple[int, int]]:
    """topic -> (min publishers, min subscribers) that must be discovered before the mission starts."""
    layers = P.behaviors_for(scenario)
    n_extra = len(layer_specs(scenario))
    n_sensor = len(BEHAVIOR_NODES) + n_extra  # every behavior, Declare-Source and the arbiter read odometry
    avoid = "avoid_obstacle" in layers
    topics = {
        "/clock": (1, 0),  # lockstep nodes take time from stamps; free-running ones subscribe
        "/nav/odom": (1, n_sensor),
        "/sensors/current": (1, n_sensor - 1),
        "/sensors/fluorometer": (1, n_sensor - 1),
        "/cpt/guidance": (1, 2 if avoid else 1),  # the vehicle, and Avoid-Obstacle's notify_command
        "/cpt/lcdp": (1, 2),
        "/cpt/declared_source": (1, 1),
        "/cpt/mission_complete": (1, 1),
        **{f"/cpt/cmd/{b}": (1, 1) for b in layers},
    }
    if avoid:
        topics["/sonar/ranges"] = (1, 1)
        for b in layers[:layers.index("avoid_obstacle")]:  # Avoid-Obstacle takes the lower layers' wish
            topics[f"/cpt/cmd/{b}"] = (1, 2)
    if "plume_map" in layers:
        from cpt_behaviors.nodes.plume_map_node import PRESENCE_TOPIC, SOURCE_TOPIC

        topics.update({PRESENCE_TOPIC: (1, 0), SOURCE_TOPIC: (1, 0)})  # for viewers (and the recorder)
    return topics


def node_parameters(scenario: dict, seed: int, lockstep: bool, realtime: float, sim: bool) -> dict[str, dict]:
    """ROS parameters of every node, keyed by NodeSpec.key — the same values as the in-process runner."""
    m = scenario["mission"]
    period = float(m["control_period"])
    # lockstep nodes take time from the sensor stamps, so they need no /clock subscription (one
    # callback fewer per tick in every node); free-running nodes run timers on sim time
    io = {"lockstep": lockstep, "control_period": period, "reliable_sensors": lockstep,
          "use_sim_time": sim and not lockstep}
    bp = P.behavior_params(scenario)
    layers = list(P.behaviors_for(scenario))  # the runner's ArbiterParams.from_order(layers)
    out = {
        "find_plume": {**P.flatten(bp["find_plume"]), **io},
        "maintain_plume": {**P.flatten(bp["maintain_plume"]), **io},
        "reacquire_plume": {**P.flatten(bp["reacquire_plume"]), **io},
        "declare_source": {**P.flatten(bp["declare_source"]), "declare": P.flatten(P.declare_params(scenario)), **io},
        "arbiter": {"inputs": layers, "timeouts": [0.5] * len(layers), **io},
    }
    for spec in layer_specs(scenario):
        out[spec.key] = {**P.flatten(bp[spec.key]), **io}
    if "avoid_obstacle" in out:
        out["avoid_obstacle"]["lower_layers"] = layers[:layers.index("avoid_obstacle")]
    if sim:
        n_odom = len(BEHAVIOR_NODES) + len(layer_specs(scenario))
        out["sim"] = {"world": P.flatten(P.world_params(scenario)), "seed": int(seed), "control_period": period,
                      "lockstep": lockstep, "realtime_factor": float(realtime), "autostart": False,
                      "success_radius": float(m["success_radius"]), "t_max": float(scenario["t_max"]),
                      "wait_subscribers": n_odom,
                      "camera": P.flatten(P.camera_params(scenario))}
        if scenario["obstacles"]:
            # ROS parameters cannot hold a list of mappings: the obstacle list travels as YAML text
            out["sim"]["obstacles_yaml"] = yaml.safe_dump(scenario["obstacles"], sort_keys=False)
            out["sim"]["sonar"] = P.flatten(P.sonar_params(scenario))
    if m["visit_declared"]:
        out["verification"] = {"reliable": lockstep, "use_sim_time": sim and not lockstep}
    return out


def pick_domain(rng: random.Random | None = None) -> int:
    """A fresh ROS domain for a simulated graph (1..100; tests use 110+), avoiding the caller's own."""
    rng = rng or random.Random(int.from_bytes(os.urandom(4), "little"))
    own = os.environ.get("ROS_DOMAIN_ID")
    while True:
        d = rng.randint(1, 100)
        if str(d) != own:
            return d


@dataclass
class Graph:
    scenario: dict
    seed: int
    run_dir: Path
    domain: int
    lockstep: bool = True
    realtime: float = 1.0
    sim: bool = True
    remaps: list[str] = field(default_factory=list)
    discovery_timeout: float = 30.0
    record: str | None = None
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)
    logs: dict[str, Path] = field(default_factory=dict)

    @property
    def specs(self) -> tuple[NodeSpec, ...]:
        verify = bool(self.scenario["mission"]["visit_declared"])
        return (((SIM,) if self.sim else ()) + BEHAVIOR_NODES + layer_specs(self.scenario)
                + ((VERIFIER,) if verify else ()) + ((RECORDER,) if self.record else ()))

    def expected_topics(self) -> dict[str, tuple[int, int]]:
        """Discovery targets; a recorder adds one subscriber to every mission topic."""
        extra = 1 if self.record else 0
        topics = sim_topics(self.scenario)
        if self.scenario["mission"]["visit_declared"]:
            topics.update({"/camera/image_raw": (1, 1), "/cpt/verification": (1, 1)})
        return {t: (npub, nsub + extra) for t, (npub, nsub) in topics.items()}

    def env(self) -> dict[str, str]:
        env = procs.ros_env(self.domain)
        env.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "1")
        return env

    def start(self) -> None:
        params = node_parameters(self.scenario, self.seed, self.lockstep, self.realtime, self.sim)
        (self.run_dir / "params").mkdir(parents=True, exist_ok=True)
        (self.run_dir / "logs").mkdir(parents=True, exist_ok=True)
        remap_args = [a for r in self.remaps for a in ("-r", r)]
        if self.record:
            params["recorder"] = {"bag": str(Path(self.record).resolve()), "use_sim_time": self.sim,
                                  "exclude": ["/rosout", "/parameter_events"],
                                  "scenario_yaml": yaml.safe_dump(self.scenario, sort_keys=False)}
        for spec in self.specs:
            pfile = self.run_dir / "params" / f"{spec.key}.yaml"
            pfile.write_text(yaml.safe_dump({spec.name: {"ros__parameters": params[spec.key]}}, sort_keys=False))
            log = self.run_dir / "logs" / f"{spec.key}.log"
            self.logs[spec.key] = log
            args = [procs.executable(spec.executable), "--ros-args", "-r", f"__node:={spec.name}",
                    "--params-file", str(pfile), *remap_args]
            fh = open(log, "w")  # noqa: SIM115 - owned by the child for its lifetime
            # the recorder only observes: at a lower CPU priority it records in the graph's idle gaps
            # (its reliable history absorbs the lag) instead of taking turns with the lockstep nodes
            nice = (lambda: os.nice(10)) if spec is RECORDER else None
            self.procs[spec.key] = subprocess.Popen(args, env=self.env(), stdout=fh, stderr=subprocess.STDOUT,
                                                    stdin=subprocess.DEVNULL, start_new_session=True,
                                                    preexec_fn=nice)
        (self.run_dir / "pids.json").write_text(json.dumps({k: p.pid for k, p in self.procs.items()}) + "\n")

    def dead(self) -> list[str]:
        return [k for k, p in self.procs.items() if p.poll() is not None]

    def describe_death(self, key: str) -> str:
        p = self.procs[key]
        tail = ""
        try:
            lines = [ln for ln in self.logs[key].read_text(errors="replace").splitlines() if ln.strip()]
            tail = lines[-1][:300] if lines else ""
        except OSError:
            pass
        return f"{key} (exit {p.returncode}){': ' + tail if tail else ''}"

    def cpu_seconds(self) -> dict[str, float]:
        """User+system CPU seconds of each live node (Linux /proc): where a graph's time goes."""
        out = {}
        tick = os.sysconf("SC_CLK_TCK")
        for key, p in self.procs.items():
            try:
                fields = Path(f"/proc/{p.pid}/stat").read_text().rsplit(")", 1)[1].split()
                out[key] = (int(fields[11]) + int(fields[12])) / tick
            except (OSError, IndexError, ValueError):
                continue
        return out

    def stop(self) -> dict[str, int | None]:
        (self.run_dir / "cpu_seconds.json").write_text(json.dumps(self.cpu_seconds(), indent=2) + "\n")
        keys = list(self.procs)
        return dict(zip(keys, procs.stop_all([self.procs[k] for k in keys]), strict=True))


class Observer:
    """The launcher's own node: graph discovery checks, the start signal, the mission result."""

    def __init__(self, domain: int, watch_mission: bool = False):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import Empty, String

        from cpt_behaviors.nodes.common import LATCHED

        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("cpt_launcher", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.result: dict | None = None
        self.declared = None
        self.start_pub = self.node.create_publisher(Empty, "/sim/start", LATCHED)
        self.node.create_subscription(String, "/sim/mission_result", self._on_result, LATCHED)
        self._Empty = Empty
        self.declared_msg = None
        self.complete_ns: int | None = None
        self.first_ns: int | None = None
        self.lcdps: list[int] = []
        if watch_mission:
            from geometry_msgs.msg import PointStamped
            from nav_msgs.msg import Odometry
            from std_msgs.msg import Header

            from cpt_behaviors.nodes.common import RELIABLE, msg_ns
            from cpt_interfaces.msg import Lcdp

            self.node.create_subscription(PointStamped, "/cpt/declared_source",
                                          lambda m: setattr(self, "declared_msg", m), LATCHED)
            self.node.create_subscription(Header, "/cpt/mission_complete", self._on_complete, LATCHED)
            self.node.create_subscription(Lcdp, "/cpt/lcdp", lambda m: self.lcdps.append(msg_ns(m)), RELIABLE)
            self.node.create_subscription(Odometry, "/nav/odom", self._on_odom, RELIABLE)

    def _on_complete(self, msg) -> None:
        from cpt_behaviors.core.wire import stamp_to_ns

        self.complete_ns = stamp_to_ns(msg.stamp.sec, msg.stamp.nanosec)

    def _on_odom(self, msg) -> None:
        from cpt_behaviors.nodes.common import msg_ns

        if self.first_ns is None:
            self.first_ns = msg_ns(msg)

    def vehicle_result(self, seed: int) -> dict:
        """Mission JSON without the simulator's truth: outcome/error/T_D are null."""
        from cpt_behaviors.core.wire import from_ns
        from cpt_behaviors.nodes.common import msg_ns

        d = self.declared_msg
        t0 = self.first_ns

        def rel(ns):
            return None if ns is None or t0 is None else from_ns(ns - t0)

        return {"outcome": None, "declared": [d.point.x, d.point.y] if d else None, "error_m": None,
                "t_declare_s": rel(msg_ns(d)) if d else None, "t_d_s": None, "t_mission_s": rel(self.complete_ns),
                "lcdp_count": len(self.lcdps), "seed": int(seed)}

    def _on_result(self, msg) -> None:
        try:
            self.result = json.loads(msg.data)
        except json.JSONDecodeError:
            self.result = {"error": f"unreadable mission result: {msg.data[:200]!r}"}

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.05, end - time.monotonic())))

    def missing(self, node_names: list[str], topics: dict[str, tuple[int, int]]) -> list[str]:
        have = set(self.node.get_node_names())
        out = [f"node {n}" for n in node_names if n not in have]
        for topic, (npub, nsub) in topics.items():
            p, s = self.node.count_publishers(topic), self.node.count_subscribers(topic)
            if p < npub:
                out.append(f"{topic}: {p}/{npub} publishers")
            if s < nsub:
                out.append(f"{topic}: {s}/{nsub} subscribers")
        return out

    def start_mission(self) -> None:
        self.start_pub.publish(self._Empty())

    def close(self) -> None:
        self.node.destroy_node()
        self.ctx.try_shutdown()


def run_graph(scenario: dict, seed: int, domain: int | None = None, lockstep: bool = True, realtime: float = 1.0,
              run_dir: Path | None = None, remaps: list[str] | None = None, discovery_timeout: float = 30.0,
              mission_timeout: float | None = None, log=print, record: str | None = None) -> tuple[dict, Path]:
    """Launch the simulated graph, run one mission, tear down; return (mission JSON, run folder).

    Raises CptError (exit 1) if a node died, discovery timed out or the mission did not finish.
    """
    run_dir = run_dir or Path("runs") / f"launch-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}"
    run_dir.mkdir(parents=True, exist_ok=True)
    domain = pick_domain() if domain is None else domain
    if record:
        _check_bag_path(record)
    _check_layers(scenario)
    g = Graph(scenario, seed, run_dir, domain, lockstep, realtime, True, list(remaps or []), discovery_timeout,
              record)
    obs = None
    try:
        g.start()
        obs = Observer(domain)
        t0 = time.monotonic()
        names = [s.name for s in g.specs]
        while True:
            missing = obs.missing(names, g.expected_topics())
            if not missing:
                break
            if dead := g.dead():
                raise CptError("node died during start-up: " + "; ".join(g.describe_death(k) for k in dead), 1)
            if time.monotonic() - t0 > discovery_timeout:
                raise CptError(f"graph incomplete after {discovery_timeout:.0f} s on domain {domain}: missing "
                               + ", ".join(missing[:8]) + (" ..." if len(missing) > 8 else ""), 1)
            obs.spin(0.1)
        log(f"graph of {len(names)} nodes up on ROS_DOMAIN_ID={domain} in {time.monotonic() - t0:.1f} s; "
            f"mission starts ({'lockstep' if lockstep else f'free-running x{realtime:g}'})")
        t_start = time.monotonic()
        obs.start_mission()
        limit = mission_timeout if mission_timeout is not None else float("inf")
        reported: set[str] = set()
        while obs.result is None:
            obs.spin(0.1)
            for k in g.dead():
                if k == "sim":
                    obs.spin(0.5)  # it may have published its result just before exiting
                    if obs.result is None:
                        raise CptError("the simulator died: " + g.describe_death(k), 1)
                elif k not in reported:
                    # the arbiter masks a dead behavior; the mission goes on, the exit code reports it
                    reported.add(k)
                    log(f"node died mid-mission: {g.describe_death(k)}")
            if time.monotonic() - t_start > limit:
                raise CptError(f"mission did not finish within {limit:.0f} s of wall time", 1)
        result = dict(obs.result)
        result.setdefault("method", scenario["declare"]["method"])  # as `cpt mission --json`
        result["wall_s"] = time.monotonic() - t_start
        if record:
            obs.spin(0.3)  # the recorder's last messages (result, final diagnostics)
            result["bag"] = str(record)
        dead = g.dead()
        if dead:
            result["dead_nodes"] = [g.describe_death(k) for k in dead]
        (run_dir / "result.json").write_text(json.dumps(result, indent=2) + "\n")
        return result, run_dir
    finally:
        if obs is not None:
            obs.close()
        codes = g.stop()
        (run_dir / "exit_codes.json").write_text(json.dumps(codes, indent=2) + "\n")


def _check_layers(scenario: dict) -> None:
    """Every layer of the scenario must have a node (a layer added to P.behaviors_for needs one here)."""
    extra = [b for b in P.behaviors_for(scenario) if b not in BEHAVIORS and b not in LAYER_NODES]
    if extra:
        raise CptError(f"the graph has no node for {', '.join(extra)} yet; run this scenario with "
                       "`cpt mission` / `cpt montecarlo`")


def _check_bag_path(path: str) -> None:
    p = Path(path)
    if p.suffix != ".mcap":
        raise CptError(f"--record {path}: the bag must be a .mcap file")
    if not p.resolve().parent.is_dir():
        raise CptError(f"--record {path}: folder {p.resolve().parent} does not exist")


def run_no_sim(scenario: dict, args) -> int:
    """Behaviors, arbiter and Declare-Source on wall-clock time against a real vehicle's topics.

    Runs until the mission is complete (declared and home), ``--timeout`` wall seconds, or Ctrl-C.
    The JSON has the fixed keys; what needs the simulator's truth (outcome, error, T_D) is null.
    """
    import sys

    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0"))
    run_dir = Path(args.run_dir) if args.run_dir else Path("runs") / f"vehicle-{time.strftime('%Y%m%d-%H%M%S')}"
    run_dir.mkdir(parents=True, exist_ok=True)
    _check_layers(scenario)
    g = Graph(scenario, args.seed, run_dir, domain, lockstep=False, sim=False, remaps=list(args.remap))
    say = (lambda m: print(m, file=sys.stderr)) if args.json else print
    obs = None
    died: list[str] = []
    try:
        g.start()
        obs = Observer(domain, watch_mission=True)
        t0 = time.monotonic()
        names = [s.name for s in g.specs]
        while missing := obs.missing(names, {}):
            if time.monotonic() - t0 > args.discovery_timeout:
                raise CptError(f"nodes not up after {args.discovery_timeout:.0f} s: {', '.join(missing)}", 1)
            if dead := g.dead():
                raise CptError("node died during start-up: " + "; ".join(g.describe_death(k) for k in dead), 1)
            obs.spin(0.1)
        say(f"{len(names)} nodes up on ROS_DOMAIN_ID={domain} (wall clock); waiting for sensors on "
            + ", ".join(_remapped(t, args.remap) for t in ("/nav/odom", "/sensors/current", "/sensors/fluorometer")))
        t_start = time.monotonic()
        try:
            while obs.complete_ns is None:
                obs.spin(0.1)
                for k in g.dead():
                    if k not in died:
                        died.append(k)
                        say(f"node died: {g.describe_death(k)}")
                if args.timeout is not None and time.monotonic() - t_start > args.timeout:
                    say(f"stopping after --timeout {args.timeout:.0f} s")
                    break
        except KeyboardInterrupt:
            say("interrupted")
        obs.spin(0.2)
        out = obs.vehicle_result(args.seed)
        (run_dir / "result.json").write_text(json.dumps(out, indent=2) + "\n")
        if args.json:
            print(json.dumps(out))
        else:
            print(f"declared: {out['declared']}, LCDPs {out['lcdp_count']}, mission complete: "
                  f"{out['t_mission_s'] is not None}")
        print(f"logs: {run_dir}/logs", file=sys.stderr)
        return 1 if died else 0
    finally:
        if obs is not None:
            obs.close()
        g.stop()


def _remapped(topic: str, remaps: list[str]) -> str:
    for r in remaps:
        src, _, dst = r.partition(":=")
        if src == topic:
            return dst
    return topic
