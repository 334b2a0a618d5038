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

#: topic -> (min publishers, min subscribers) that must be discovered before the mission starts
SIM_TOPICS = {
    "/clock": (1, len(BEHAVIOR_NODES)),
    "/nav/odom": (1, len(BEHAVIOR_NODES)),
    "/sensors/current": (1, len(BEHAVIOR_NODES) - 1),
    "/sensors/fluorometer": (1, len(BEHAVIOR_NODES) - 1),
    "/cpt/guidance": (1, 1),
    "/cpt/lcdp": (1, 2),
    "/cpt/declared_source": (1, 1),
    "/cpt/mission_complete": (1, 1),
    **{f"/cpt/cmd/{b}": (1, 1) for b in BEHAVIORS},
}


def node_parameters(scenario: dict, seed: int, lockstep: bool, realtime: float, sim: bool) -> dict[str, dict]:
    """ROS parameters of every node, keyed by NodeSpec.key — the same values as the in-process runner."""
    m = scenario["mission"]
    period = float(m["control_period"])
    io = {"lockstep": lockstep, "control_period": period, "reliable_sensors": lockstep,
          "use_sim_time": sim}
    bp = P.behavior_params(scenario)
    out = {
        "find_plume": {**P.flatten(bp["find_plume"]), **io},
        "maintain_plume": {**P.flatten(bp["maintain_plume"]), **io},
        "reacquire_plume": {**P.flatten(bp["reacquire_plume"]), **io},
        "declare_source": {**P.flatten(bp["declare_source"]), "declare": P.flatten(P.declare_params(scenario)), **io},
        "arbiter": {"inputs": list(BEHAVIORS), "timeouts": [0.5] * len(BEHAVIORS), **io},
    }
    if sim:
        out["sim"] = {"world": P.flatten(P.world_params(scenario)), "seed": int(seed), "control_period": period,
                      "lockstep": lockstep, "realtime_factor": float(realtime), "autostart": False,
                      "success_radius": float(m["success_radius"]), "t_max": float(scenario["t_max"]),
                      "wait_subscribers": len(BEHAVIOR_NODES)}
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
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)
    logs: dict[str, Path] = field(default_factory=dict)

    @property
    def specs(self) -> tuple[NodeSpec, ...]:
        return ((SIM,) if self.sim else ()) + BEHAVIOR_NODES

    def env(self) -> dict[str, str]:
        env = procs.ros_env(self.domain)
        env.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "1")
        return env

    def start(self) -> None:
        params = node_parameters(self.scenario, self.seed, self.lockstep, self.realtime, self.sim)
        (self.run_dir / "params").mkdir(parents=True, exist_ok=True)
        (self.run_dir / "logs").mkdir(parents=True, exist_ok=True)
        remap_args = [a for r in self.remaps for a in ("-r", r)]
        for spec in self.specs:
            pfile = self.run_dir / "params" / f"{spec.key}.yaml"
            pfile.write_text(yaml.safe_dump({spec.name: {"ros__parameters": params[spec.key]}}, sort_keys=False))
            log = self.run_dir / "logs" / f"{spec.key}.log"
            self.logs[spec.key] = log
            args = [procs.executable(spec.executable), "--ros-args", "-r", f"__node:={spec.name}",
                    "--params-file", str(pfile), *remap_args]
            fh = open(log, "w")  # noqa: SIM115 - owned by the child for its lifetime
            self.procs[spec.key] = subprocess.Popen(args, env=self.env(), stdout=fh, stderr=subprocess.STDOUT,
                                                    stdin=subprocess.DEVNULL, start_new_session=True)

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

    def stop(self) -> dict[str, int | None]:
        keys = list(self.procs)
        return dict(zip(keys, procs.stop_all([self.procs[k] for k in keys]), strict=True))


class Observer:
    """The launcher's own node: graph discovery checks, the start signal, the mission result."""

    def __init__(self, domain: int):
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
    g = Graph(scenario, seed, run_dir, domain, lockstep, realtime, True, list(remaps or []), discovery_timeout)
    obs = None
    try:
        g.start()
        obs = Observer(domain)
        t0 = time.monotonic()
        names = [s.name for s in g.specs]
        while True:
            missing = obs.missing(names, SIM_TOPICS)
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
        while obs.result is None:
            obs.spin(0.1)
            if dead := [k for k in g.dead() if k != "sim" or obs.result is None]:
                obs.spin(0.5)  # the sim may have published its result just before exiting
                if obs.result is None:
                    raise CptError("node died: " + "; ".join(g.describe_death(k) for k in dead), 1)
            if time.monotonic() - t_start > limit:
                raise CptError(f"mission did not finish within {limit:.0f} s of wall time", 1)
        result = dict(obs.result)
        result["wall_s"] = time.monotonic() - t_start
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


def run_no_sim(scenario: dict, args) -> int:
    """Behaviors, arbiter and Declare-Source on wall-clock time against a real vehicle's topics."""
    raise CptError("--no-sim is not wired yet", 1)
