"""The graph launcher: cpt's nodes configured from the scenario, composed or one process each.

No ros2launch exists here, so cpt starts its own graph: it writes one params file per node (from the
same dataclasses the in-process runner uses) and starts the nodes with ``--ros-args --params-file``.
By default (``composed=True``, as nav2's bringup composes its servers) the mission's nodes, built by
their own executables' ``main`` with the same params files, names, namespace and remaps, run in one
process (or ``processes`` processes) on one executor (``cpt_bringup.composed``); ``composed=False``
(``cpt launch --isolated``) runs each node's console script as its own process. The observers (viz,
Foxglove bridge, recorder) are processes of their own at a low CPU priority either way.

Start: the launcher waits until every node and topic is discovered, then until every node reports
its own endpoints *matched* (``cpt_ros.matched``: discovered is not matched), and only then starts the
simulator, so no first message is lost. Stop: one process at a time, consumers before producers
(``Graph.stop_order``), each SIGINT -> SIGTERM -> stack dump + SIGKILL within its deadlines. Each
node's log stays in the run folder. Topic names are relative: with ``namespace`` every node (and the
launcher's own) runs in it, so two graphs can share one ROS domain.

Long (~850 lines) on purpose: one launch sequence (params files, start, discovery, matching, the
observed run, the stop order) whose steps share the Graph's processes and the Observer's state.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import random
import signal
import subprocess
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import yaml

from cpt_bringup import procs
from cpt_mission import layers as L
from cpt_mission import params as P
from cpt_mission.errors import CptError
from cpt_ros import topics as T
from cpt_ros.matched import EXPECT_PARAMETER, READY_TOPIC, ReadyLog, format_table
from cpt_ros.node_options import EXECUTOR_ENV, TEARDOWN_LIMIT_S, TEARDOWN_SIGNAL
from cpt_ros.types import IoParams


@dataclass(frozen=True)
class NodeSpec:
    key: str          # short name used for files
    executable: str   # console script
    name: str         # ROS node name


SIM = NodeSpec("sim", "cpt_sim_node", "cpt_sim")
ARBITER = NodeSpec("arbiter", "cpt_arbiter_node", "cpt_arbiter")
RECORDER = NodeSpec("recorder", "cpt_recorder_node", "cpt_recorder")
VERIFIER = NodeSpec("verification", "cpt_source_verification_node", "cpt_source_verification")
VIZ = NodeSpec("viz", "cpt_viz_node", "cpt_viz")
FOXGLOVE = NodeSpec("foxglove", "cpt_foxglove_bridge_node", "cpt_foxglove_bridge")
#: the viz node with the Foxglove bridge as its tap, in one process (``cpt_bringup.nodes.live_view_node``)
LIVE_VIEW = (VIZ, FOXGLOVE)
LIVE_VIEW_EXECUTABLE = "cpt_live_view_node"
#: what Python writes before an uncaught exception: a node that logged one did not stop cleanly
TRACEBACK = "Traceback (most recent call last)"
#: observers: nothing waits for them, so they run at a lower CPU priority and take the graph's idle
#: gaps (their reliable keep-last histories absorb the lag) instead of turns from the lockstep nodes
OBSERVERS = ("recorder", "viz", "foxglove")


def viz_topics(sim: bool) -> dict[str, tuple[int, int]]:
    """What cpt_viz_node publishes (relative topic -> (publishers, subscribers) to discover)."""
    out = {T.TF: (1, 0), T.TF_STATIC: (1, 0), T.MARKERS: (1, 0)}
    if sim:
        out.update({T.SIM_FILAMENTS: (1, 0), T.SIM_FLOW: (1, 0)})
    return out


def viz_parameters(scenario: dict, seed: int, io: dict, sim: bool) -> dict:
    """cpt_viz_node's parameters: home, obstacles, and in simulation the world (``sim.*``, the
    simulator's values, for the plume replica)."""
    out = {**io, "simulation": sim, "home": [float(v) for v in scenario["home"]]}
    if scenario["obstacles"]:
        out["obstacles_yaml"] = yaml.safe_dump(scenario["obstacles"], sort_keys=False)
    if sim:
        out["sim"] = P.flatten(P.sim_params(scenario, seed), skip=("obstacles",))
    return out


def layer_specs(scenario: dict) -> tuple[NodeSpec, ...]:
    """Node specs of the scenario's layers, in registry (priority) order."""
    return tuple(NodeSpec(la.name, la.executable, la.node_name) for la in L.layers_for(scenario))


def _input_topics(layer: L.Layer, lower: tuple[str, ...]) -> list[str]:
    """The topics a layer node subscribes to, from its core's declared inputs (``cpt_ros.layer_node``)."""
    out: list[str] = []
    for inp in layer.inputs:
        out += {"sensing": list(T.SENSOR_TOPICS), "scan": [T.SONAR], "command": [T.GUIDANCE], "lcdp": [T.LCDP],
                "wanted": [T.cmd(n) for n in lower]}[inp.name]
    return out


def sim_topics(scenario: dict, sim: bool = True) -> dict[str, tuple[int, int]]:
    """Relative topic -> (min publishers, min subscribers) to discover before the mission starts.

    Derived from the layers' declared inputs (the same declarations the nodes subscribe by), plus
    the arbiter (odometry and every layer's command) and the simulator (guidance, the declaration,
    completion and LCDPs for scoring). ``sim=False`` (a vehicle): the vehicle's own endpoints (its
    sensors, its reader of the guidance) are outside cpt's graph and not counted."""
    own = 1 if sim else 0
    subs: dict[str, int] = {T.ODOM: 1, T.GUIDANCE: own, T.LCDP: own, T.DECLARED_SOURCE: own,
                            T.MISSION_COMPLETE: own, T.CLOCK: own}  # arbiter, sim x4; the arbiter's tick clock
    pubs = {t: 1 for t in subs}
    for t in (T.ODOM, T.CLOCK, *T.SENSOR_TOPICS):
        pubs[t] = own
    specs = L.layers_for(scenario)
    names = tuple(la.name for la in specs)
    # the reports' publishers are the layers that declare them (a strategy without LCDPs has none)
    for out, topic in (("lcdp", T.LCDP), ("declaration", T.DECLARED_SOURCE), ("mission_complete", T.MISSION_COMPLETE)):
        pubs[topic] = sum(out in la.outputs for la in specs)
    for k, la in enumerate(specs):
        subs[T.cmd(la.name)] = subs.get(T.cmd(la.name), 0) + 1  # the arbiter
        pubs[T.cmd(la.name)] = 1
        for topic in _input_topics(la, names[:k]):
            subs[topic] = subs.get(topic, 0) + 1
            pubs.setdefault(topic, own if topic == T.SONAR else 1)
    if "plume_map" in names:
        for topic in (T.PLUME_MAP, T.SOURCE_LIKELIHOOD):  # for viewers (and the recorder)
            pubs[topic], subs[topic] = 1, 0
    return {t: (pubs[t], subs[t]) for t in subs}


#: how the nodes read the simulator: cpt's own message types in its own units (the scenario's
#: sensors.*.msg_type / offset / gain describe a vehicle's sensors, for --no-sim)
_NATIVE_IO = {f: getattr(IoParams(), f) for f in ("fluorometer_type", "fluorometer_offset", "fluorometer_gain",
                                                   "current_type", "nav_type")}


def node_parameters(scenario: dict, seed: int, lockstep: bool, realtime: float, sim: bool,
                    sim_time: bool | None = None) -> dict[str, dict]:
    """ROS parameters of every node, keyed by NodeSpec.key — the same values as the in-process runner.

    ``sim_time``: the nodes run on /clock (default: a free-running simulation; --no-sim
    --use-sim-time: the vehicle's simulator's clock).
    """
    m = scenario["mission"]
    # lockstep nodes take time from the sensor stamps, so they need no /clock subscription (one
    # callback fewer per tick in every node); free-running nodes run timers on sim time
    use_sim_time = (sim and not lockstep) if sim_time is None else bool(sim_time)
    io_core = P.io_params(scenario)
    if sim:
        io_core = dataclasses.replace(io_core, **_NATIVE_IO)
    io = {**P.flatten(io_core), "lockstep": lockstep, "reliable_sensors": lockstep, "use_sim_time": use_sim_time}
    specs = L.layers_for(scenario)
    names = [la.name for la in specs]
    out = {"arbiter": {"inputs": names, "timeouts": [float(m["command_timeout"])] * len(names), **io}}
    for k, la in enumerate(specs):
        out[la.name] = {**P.flatten(la.params(scenario)), **io}
        if any(i.name == "wanted" for i in la.inputs):
            out[la.name]["lower_layers"] = names[:k] or [""]
    if sim:
        sp = P.sim_params(scenario, seed)
        out["sim"] = {**P.flatten(sp, skip=("obstacles",)),
                      "lockstep": lockstep, "realtime_factor": float(realtime), "autostart": False}
        if scenario["obstacles"]:
            # ROS parameters cannot hold a list of mappings: the obstacle list travels as YAML text
            out["sim"]["obstacles_yaml"] = yaml.safe_dump(scenario["obstacles"], sort_keys=False)
    if m["visit_declared"]:
        out["verification"] = {"reliable": lockstep, "use_sim_time": use_sim_time}
    out["viz"] = viz_parameters(scenario, seed, io, sim)
    return out


#: one lock file per launcher domain: a domain is a graph's while its launcher holds the lock, so
#: launches side by side on one machine (a user's, a test suite's) never draw the same one
DOMAIN_LOCKS = Path(tempfile.gettempdir()) / "cpt-launch-domains"


def pick_domain(rng: random.Random | None = None) -> tuple[int, IO | None]:
    """A fresh ROS domain for a simulated graph (1..100; tests use 110+), avoiding the caller's own
    and any that another launcher on this machine holds; returns it with its lock file (close it when the
    graph is down; None if the lock folder is unusable: then the pick is only random)."""
    rng = rng or random.Random(int.from_bytes(os.urandom(4), "little"))
    own = os.environ.get("ROS_DOMAIN_ID")
    domains = [d for d in range(1, 101) if str(d) != own]
    rng.shuffle(domains)
    try:
        DOMAIN_LOCKS.mkdir(exist_ok=True)
    except OSError:
        return domains[0], None
    for d in domains:
        try:
            fh = procs.try_lock(DOMAIN_LOCKS / f"{d}.lock")
        except OSError:
            return d, None
        if fh is not None:
            return d, fh
    raise CptError(f"every launcher ROS domain 1..100 is in use on this machine ({DOMAIN_LOCKS}); pass --domain", 1)


@contextlib.contextmanager
def claimed_domain(domain: int | None) -> Iterator[int]:
    """``domain``, or a fresh one (``pick_domain``) held until the block ends."""
    if domain is not None:
        yield domain
        return
    domain, lock = pick_domain()
    try:
        yield domain
    finally:
        if lock is not None:
            lock.close()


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
    namespace: str = ""
    sim_time: bool | None = None
    viz: bool = True
    foxglove: tuple[str, int] | None = None  # (host, port) of a Foxglove WebSocket server in the graph
    composed: bool = True  # the mission's nodes in `processes` composed processes (False: one process each)
    processes: int = 1
    executor: str | None = None  # every process's executor (cpt_ros.node.EXECUTORS); None: the nodes' default
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)
    logs: dict[str, Path] = field(default_factory=dict)
    stop_seconds: dict[str, float] = field(default_factory=dict)  # how long each process took to stop

    @property
    def specs(self) -> tuple[NodeSpec, ...]:
        verify = bool(self.scenario["mission"]["visit_declared"])
        return (((SIM,) if self.sim else ()) + layer_specs(self.scenario) + (ARBITER,)
                + ((VERIFIER,) if verify else ()) + ((VIZ,) if self.viz else ())
                + ((FOXGLOVE,) if self.foxglove else ()) + ((RECORDER,) if self.record else ()))

    def graph_topics(self) -> dict[str, tuple[int, int]]:
        """Relative topic -> (writers, readers) of the whole graph: what the launcher discovers and
        what every node's endpoints must have matched (``cpt_ros.matched``) before the mission starts;
        a recorder adds one reader to every mission topic."""
        extra = 1 if self.record else 0
        topics = sim_topics(self.scenario, self.sim)
        if self.viz:  # so a recording has the static frames and the first transforms
            topics.update(viz_topics(self.sim))
        if self.scenario["mission"]["visit_declared"] and self.sim:
            topics.update({T.CAMERA_IMAGE: (1, 1), T.VERIFICATION: (1, 1)})
        if self.viz and self.record and T.ODOM in topics:
            # the viz node follows navigation once the recorder reads its /tf: the first tick's transform too
            npub, nsub = topics[T.ODOM]
            topics[T.ODOM] = (npub, nsub + 1)
        return {t: (npub, nsub + extra * (npub > 0)) for t, (npub, nsub) in topics.items()}

    def expected_topics(self) -> dict[str, tuple[int, int]]:
        """``graph_topics`` by absolute name (the launcher's own discovery check)."""
        return {T.absolute(t, self.namespace): c for t, c in self.graph_topics().items()}

    @property
    def fq_namespace(self) -> str:
        return "/" + self.namespace.strip("/") if self.namespace.strip("/") else "/"

    def env(self) -> dict[str, str]:
        env = procs.ros_env(self.domain)
        env.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "1")
        if self.executor is not None:
            env[EXECUTOR_ENV] = self.executor
        return env

    def units(self) -> list[tuple[str, tuple[NodeSpec, ...]]]:
        """The processes to start: (key, the nodes it runs). One per node, or composed: the mission's
        nodes in ``processes`` contiguous groups of the spec order (the simulator in the first), each
        observer on its own."""
        observers = [(s.key, (s,)) for s in self.specs if s.key in OBSERVERS]
        if set(LIVE_VIEW) <= set(self.specs):  # the live view: the bridge in the viz node's process
            observers = [(VIZ.key, LIVE_VIEW) if k == VIZ.key else (k, s) for k, s in observers if k != FOXGLOVE.key]
        if not self.composed:
            return [(s.key, (s,)) for s in self.specs if s.key not in OBSERVERS] + observers
        inner = [s for s in self.specs if s.key not in OBSERVERS]
        n = max(1, min(int(self.processes), len(inner)))
        bounds = [round(i * len(inner) / n) for i in range(n + 1)]
        groups = [tuple(inner[bounds[i]:bounds[i + 1]]) for i in range(n)]
        keys = ["composed"] if n == 1 else [f"composed{i}" for i in range(n)]
        return list(zip(keys, groups, strict=True)) + observers

    @property
    def sim_unit(self) -> str | None:
        """The key of the process that runs the simulator."""
        return next((k for k, specs in self.units() if SIM in specs), None)

    def start(self) -> None:
        params = node_parameters(self.scenario, self.seed, self.lockstep, self.realtime, self.sim, self.sim_time)
        (self.run_dir / "params").mkdir(parents=True, exist_ok=True)
        (self.run_dir / "logs").mkdir(parents=True, exist_ok=True)
        remap_args = [a for r in self.remaps for a in ("-r", r)]
        if self.namespace:
            # rclpy's time source listens on /clock: point it at the namespaced simulator's clock (a
            # vehicle's simulator publishes its own /clock: --remap /clock:=... if it is elsewhere)
            clock = ["-r", f"/clock:={T.absolute(T.CLOCK, self.namespace)}"] if self.sim else []
            remap_args = ["-r", f"__ns:={self.fq_namespace}", *clock, *remap_args]
        if self.record:
            params["viz"]["max_rate"] = 0.0  # a recording has map -> base_link at every tick, not a live view's rate
            params["recorder"] = {"bag": str(Path(self.record).resolve()), "use_sim_time": self.sim,
                                  "exclude": ["/rosout", "/parameter_events", T.absolute(READY_TOPIC, self.namespace)],
                                  "scenario_yaml": yaml.safe_dump(self.scenario, sort_keys=False)}
        if self.foxglove:
            host, port = self.foxglove
            # beside the viz node the bridge takes the mission's time from it (no /clock reader)
            params["foxglove"] = {"host": host, "port": int(port),
                                  "use_sim_time": not self.viz and (self.sim or bool(self.sim_time))}
        expect = format_table(self.graph_topics())
        for key in params:
            params[key][EXPECT_PARAMETER] = expect
        pfiles = {}
        for spec in self.specs:
            pfile = self.run_dir / "params" / f"{spec.key}.yaml"
            # "/**/<name>": one file per node, matched whatever namespace the node runs in, and only by
            # that node, so a composed process can take every node's file as a global argument
            pfile.write_text(yaml.safe_dump({f"/**/{spec.name}": {"ros__parameters": params[spec.key]}},
                                            sort_keys=False))
            pfiles[spec.key] = str(pfile)
        for key, specs in self.units():
            log = self.run_dir / "logs" / f"{key}.log"
            self.logs[key] = log
            files = [a for s in specs for a in ("--params-file", pfiles[s.key])]
            if specs == LIVE_VIEW:
                args = [procs.executable(LIVE_VIEW_EXECUTABLE), "--ros-args", *files, *remap_args]
            elif len(specs) == 1 and not key.startswith("composed"):
                (spec,) = specs
                args = [procs.executable(spec.executable), "--ros-args", "-r", f"__node:={spec.name}", *files,
                        *remap_args]
            else:
                from cpt_bringup.composed import EXECUTABLE

                args = [procs.executable(EXECUTABLE), *[f"{s.name}={s.executable}" for s in specs], "--ros-args",
                        *files, *remap_args]
            fh = open(log, "w")  # noqa: SIM115 - owned by the child for its lifetime
            self.procs[key] = procs.popen_node(args, nice=10 if key in OBSERVERS else 0, env=self.env(), stdout=fh,
                                               stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                               start_new_session=True)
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

    def stop_order(self) -> list[str]:
        """The processes in the order they are stopped: consumers before producers. The views first,
        then the mission's nodes from the top of the registry down (the verifier, the arbiter, the
        layers from the highest priority, the simulator: each stops before what it reads from), and
        the recorder last, so the bag holds what every node said up to its stop."""
        mission = [k for k in self.procs if k not in OBSERVERS]
        return ([k for k in self.procs if k in OBSERVERS and k != RECORDER.key] + mission[::-1]
                + [k for k in self.procs if k == RECORDER.key])

    def stop(self) -> dict[str, int | None]:
        """Stop every process, one at a time in ``stop_order``, each within ``procs.STOP_DEADLINES``."""
        (self.run_dir / "cpu_seconds.json").write_text(json.dumps(self.cpu_seconds(), indent=2) + "\n")
        keys = self.stop_order()
        done = procs.stop_in_order([self.procs[k] for k in keys])
        codes = {k: code for k, (code, _s) in zip(keys, done, strict=True)}
        self.stop_seconds = {k: round(sec, 3) for k, (_c, sec) in zip(keys, done, strict=True)}
        (self.run_dir / "stop_seconds.json").write_text(json.dumps(self.stop_seconds, indent=2) + "\n")
        (self.run_dir / "exit_codes.json").write_text(json.dumps(codes, indent=2) + "\n")
        return codes

    def _log_text(self, key: str) -> str:
        try:
            return self.logs[key].read_text(errors="replace")
        except (KeyError, OSError):
            return ""

    def faults(self, codes: dict[str, int | None], skip: tuple[str, ...] = ()) -> list[str]:
        """Processes that did not stop cleanly: a traceback in the log, or an exit code other than 0
        (killed after the deadlines: negative) but the teardown watchdog's (``stuck_teardowns``).
        ``skip``: those already reported as dead."""
        out = []
        for key, code in codes.items():
            if key in skip or self._ended_by_watchdog(key, code):
                continue
            text = self._log_text(key)
            if TRACEBACK in text:
                line = next((ln for ln in reversed(text.splitlines()) if ln.strip() and not ln.startswith(" ")), "")
                out.append(f"{key} (exit {code}): traceback in {self.logs[key]}: {line[:200]}")
            elif code == -signal.SIGKILL:
                out.append(f"{key} (exit {code}): still running {sum(procs.STOP_DEADLINES):g} s after SIGINT, "
                           f"killed{stuck_at(text)}; log {self.logs.get(key)}")
            elif code != 0:
                out.append(f"{key} (exit {code}): did not stop cleanly{stuck_at(text)}; log {self.logs.get(key)}")
        return out

    def stuck_teardowns(self, codes: dict[str, int | None], skip: tuple[str, ...] = ()) -> list[str]:
        """Processes ended by their teardown watchdog (``TEARDOWN_SIGNAL``): their work and hand-back
        were done, then destroying their DDS entities hung in the middleware (Fast DDS 2.14, see
        docs/architecture.md) for ``TEARDOWN_LIMIT_S``. Reported with where they were, not as faults."""
        return [f"{key}: its DDS teardown hung{stuck_at(self._log_text(key))}; its watchdog ended it "
                f"{TEARDOWN_LIMIT_S:g} s after the stop; log {self.logs.get(key)}"
                for key, code in codes.items() if key not in skip and self._ended_by_watchdog(key, code)]

    def _ended_by_watchdog(self, key: str, code: int | None) -> bool:
        return code == -TEARDOWN_SIGNAL and TRACEBACK not in self._log_text(key)


def run_logs(run_dir: Path) -> str:
    """Every process log of a launch's run folder, concatenated: where a node's lines are, composed
    (one process's log holds every node's, each line tagged ``[node name]``) or isolated."""
    return "".join(p.read_text(errors="replace") for p in sorted((Path(run_dir) / "logs").glob("*.log")))


def stuck_at(log_text: str) -> str:
    """Where a killed node's threads were (the stacks it wrote on ``DUMP_SIGNAL``), each thread's
    three innermost frames, for the one-line fault; '' if it wrote none."""
    import re

    where = []
    for block in log_text.split("(most recent call first):")[1:]:
        frames = re.findall(r'File "([^"]+)", line (\d+) in (\S+)', block)[:3]
        if frames:
            where.append(" < ".join(f"{fn} ({os.path.basename(f)}:{ln})" for f, ln, fn in frames))
    return f"; its threads were in: {' | '.join(where)}" if where else ""


class Observer:
    """The launcher's own node: graph discovery checks, the start signal, the mission result.

    ``watch_mission`` (a vehicle): it also follows the declaration, the completion, the LCDPs, the
    arbiter's mission state, aborts and the first navigation stamp (mission time 0), reading
    navigation through the nodes' adapter (``io``) with the nodes' sensor QoS, so a best-effort
    publisher matches it. ``remaps`` are the graph's, given as ``--ros-args -r`` (rcl would take
    bare ``a:=b`` words of the launcher's own command line for the deprecated remap form).
    """

    def __init__(self, domain: int, watch_mission: bool = False, namespace: str = "", remaps: list[str] | None = None,
                 io: IoParams | None = None):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import Empty, String

        from cpt_ros import discovery
        from cpt_ros.qos import EVENTS, LATCHED

        self.ctx = Context()
        args = ["cpt_launcher", "--ros-args", *[a for r in (remaps or []) for a in ("-r", r)]]
        # no rclpy signal handlers: Ctrl-C must leave the context valid for the hand-back (an abort)
        discovery.init(args=args, context=self.ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        self.namespace = "/" + namespace.strip("/") if namespace.strip("/") else "/"
        # the launcher's topics are relative, in the graph's namespace, as its nodes' are
        self.node = rclpy.create_node("cpt_launcher", namespace=self.namespace, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.result: dict | None = None
        self.start_pub = self.node.create_publisher(Empty, T.SIM_START, LATCHED)
        self.node.create_subscription(String, T.MISSION_RESULT, self._on_result, LATCHED)
        self.ready = ReadyLog.subscribe(self.node)  # each node's endpoints not matched yet
        self._Empty, self._String = Empty, String
        self.declared_msg = None
        self.complete_ns: int | None = None
        self.first_ns: int | None = None
        self.lcdps: list[int] = []
        self.state: str | None = None
        self.abort_reason: str | None = None
        self.abort_pub = None
        if watch_mission:
            from geometry_msgs.msg import PointStamped
            from std_msgs.msg import Header

            from cpt_interfaces.msg import Lcdp
            from cpt_ros.codec import msg_ns
            from cpt_ros.sensors import adapter, sensor_qos

            io = io or IoParams()
            self.nav = adapter("odom", io)
            self.node.create_subscription(PointStamped, T.DECLARED_SOURCE,
                                          lambda m: setattr(self, "declared_msg", m), LATCHED)
            self.node.create_subscription(Header, T.MISSION_COMPLETE, self._on_complete, LATCHED)
            self.node.create_subscription(Lcdp, T.LCDP, lambda m: self.lcdps.append(msg_ns(m)), EVENTS)
            self.node.create_subscription(self.nav.msg, T.ODOM, self._on_odom, sensor_qos(io))
            self.node.create_subscription(String, T.MISSION_STATE, lambda m: setattr(self, "state", m.data), LATCHED)
            self.node.create_subscription(String, T.ABORT, self._on_abort, LATCHED)
            self.abort_pub = self.node.create_publisher(String, T.ABORT, LATCHED)
            from diagnostic_msgs.msg import DiagnosticArray

            from cpt_ros.qos import RELIABLE

            #: what the nodes say on /diagnostics that a vehicle's operator must act on (a sensor slower
            #: than its declared rate: ``cpt_ros.sensors``), each once, for the launcher's own output
            self.notes: list[str] = []
            self.node.create_subscription(DiagnosticArray, T.DIAGNOSTICS, self._on_diagnostics, RELIABLE)

    def _on_complete(self, msg) -> None:
        from cpt_ros.codec import time_ns

        self.complete_ns = time_ns(msg.stamp)

    def _on_abort(self, msg) -> None:
        if self.abort_reason is None:
            self.abort_reason = msg.data

    def _on_odom(self, msg) -> None:
        if self.first_ns is None:
            try:
                sample = self.nav.decode(msg)
            except (AttributeError, TypeError, ValueError):
                sample = None
            if sample is not None and sample[0]:
                self.first_ns = sample[0]

    def abort(self, reason: str) -> None:
        """Abort the mission (Ctrl-C, --timeout): the arbiter holds and says so on cpt/mission_state."""
        if self.abort_pub is not None and self.abort_reason is None:
            self.abort_reason = reason
            self.abort_pub.publish(self._String(data=reason))

    def wait_state(self, states: set[str], seconds: float) -> bool:
        """Spin until the arbiter's mission state is one of ``states`` (the hand-back is out), or time out."""
        end = time.monotonic() + seconds
        while self.state not in states and time.monotonic() < end:
            self.spin(0.05)
        return self.state in states

    def vehicle_result(self) -> dict:
        """Mission JSON without the simulator's truth: outcome, error and T_D are null, no seed.

        Times are relative to the first navigation stamp; ``mission_state`` is the arbiter's last
        (complete / aborted = its final hold is out), ``aborted`` the abort reason or null.
        """
        from cpt_ros.codec import msg_ns
        from cpt_ros.wire import from_ns

        d = self.declared_msg
        t0 = self.first_ns

        def rel(ns):
            return None if ns is None or t0 is None else from_ns(ns - t0)

        return {"outcome": None, "declared": [d.point.x, d.point.y] if d else None, "error_m": None,
                "t_declare_s": rel(msg_ns(d)) if d else None, "t_d_s": None, "t_mission_s": rel(self.complete_ns),
                "lcdp_count": len(self.lcdps), "mission_complete": self.complete_ns is not None,
                "mission_state": self.state, "aborted": self.abort_reason}

    def _on_diagnostics(self, msg) -> None:
        for st in msg.status:
            for kv in st.values:
                if kv.key.endswith(" rate") and kv.value and kv.value not in self.notes:
                    self.notes.append(kv.value)

    def unmatched(self, node_names: list[str]) -> list[str]:
        """What the nodes' reports on cpt/ready say is not matched yet, a phrase per endpoint ("cpt_arbiter:
        /cpt/cmd/find_plume: 0/1 writers matched"), and the nodes with no report yet."""
        out = []
        for n in node_names:
            fq = f"{self.namespace.rstrip('/')}/{n}"
            short = self.ready.short.get(fq)
            out += [f"{n}: no report on {READY_TOPIC} yet"] if short is None else [f"{n}: {x}" for x in short]
        return out

    def _on_result(self, msg) -> None:
        try:
            self.result = json.loads(msg.data)
        except json.JSONDecodeError:
            self.result = {"error": f"unreadable mission result: {msg.data[:200]!r}"}

    def spin(self, seconds: float) -> None:
        """Spin for ``seconds``; a Ctrl-C meanwhile is raised as KeyboardInterrupt once the spin is out of
        rclpy (``stop_signals_noted``), never inside a message's conversion."""
        from cpt_ros.node import STOP, stop_signals_noted

        end = time.monotonic() + seconds
        with stop_signals_noted():
            while time.monotonic() < end and STOP.signum is None:
                self.executor.spin_once(timeout_sec=max(0.0, min(0.05, end - time.monotonic())))

    def missing(self, node_names: list[str], topics: dict[str, tuple[int, int]]) -> list[str]:
        have = {(n, ns) for n, ns in self.node.get_node_names_and_namespaces()}
        out = [f"node {self.namespace.rstrip('/')}/{n}" for n in node_names if (n, self.namespace) not in have]
        for topic, (npub, nsub) in topics.items():
            p, s = self.node.count_publishers(topic), self.node.count_subscribers(topic)
            short = [f"{p}/{npub} publishers"] * (p < npub) + [f"{s}/{nsub} subscribers"] * (s < nsub)
            if short:
                out.append(f"{topic} ({', '.join(short)})")
        return out

    def start_mission(self) -> None:
        self.start_pub.publish(self._Empty())

    def close(self) -> None:
        """Called once the graph's nodes are gone: this destroys the launcher's DDS participant, which
        Fast DDS 2.14 can deadlock on while it handles a peer's discovery (``cpt_ros.node.keep_participant``);
        by then the nodes' endpoints have left and nothing is being discovered. Not kept to the end
        of the process as a command's is (``ros_session``): one process may run many graphs."""
        self.node.destroy_node()
        self.ctx.try_shutdown()


def run_graph(scenario: dict, seed: int, domain: int | None = None, lockstep: bool = True, realtime: float = 1.0,
              run_dir: Path | None = None, remaps: list[str] | None = None, discovery_timeout: float = 30.0,
              mission_timeout: float | None = None, log=print, record: str | None = None,
              namespace: str = "", viz: bool = True,
              foxglove: tuple[str, int] | None = None, composed: bool = True,
              processes: int = 1, executor: str | None = "events") -> tuple[dict, Path]:
    """Launch the simulated graph, run one mission, tear down; return (mission JSON, run folder).

    ``viz``: start cpt_viz_node (TF, markers, the plume); ``foxglove``: (host, port) of a Foxglove
    WebSocket server serving the graph's topics (with ``viz``, in the viz node's process:
    cpt_live_view_node; else cpt_foxglove_bridge_node). Both only observe.
    ``composed``: the mission's nodes in ``processes`` composed processes (``cpt_bringup.composed``);
    ``executor``: every process's rclpy executor (``cpt_ros.node_options.EXECUTORS``).

    Raises CptError (exit 1) if a node died, discovery timed out or the mission did not finish. A
    process that died mid-mission is in ``dead_nodes``, one that did not stop cleanly at the end (a
    traceback, an exit code other than 0) in ``failed_nodes``; one whose DDS teardown hung after its
    work was done, ended by its watchdog, in ``teardown_stuck`` (``Graph.stuck_teardowns``).
    """
    run_dir = run_dir or Path("runs") / f"launch-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}"
    run_dir.mkdir(parents=True, exist_ok=True)
    with claimed_domain(domain) as domain:
        if record:
            _check_bag_path(record)
        if foxglove:
            from cpt_bringup.foxglove import check_port

            check_port(*foxglove)
        g = Graph(scenario, seed, run_dir, domain, lockstep, realtime, True, list(remaps or []), discovery_timeout,
                  record, namespace, viz=viz, foxglove=foxglove, composed=composed, processes=processes,
                  executor=executor)
        obs = None
        dead: list[str] = []
        try:
            g.start()
            obs = Observer(domain, namespace=namespace)
            names = [s.name for s in g.specs]
            took = _wait_up(g, obs, names, g.expected_topics(), discovery_timeout, domain)
            n_comp = sum(k.startswith("composed") for k in g.procs)
            log(f"graph of {len(names)} nodes{f' ({n_comp} composed process' + 'es' * (n_comp > 1) + ')' if composed else ''}"
                f" up and matched on ROS_DOMAIN_ID={domain}"
                f"{' in namespace ' + g.fq_namespace if namespace else ''} in {took:.1f} s; "
                f"mission starts ({'lockstep' if lockstep else f'free-running x{realtime:g}'})")
            if foxglove:
                log(f"Foxglove WebSocket: ws://{foxglove[0]}:{foxglove[1]} (layout: docs/foxglove/cpt.json)")
            t_start = time.monotonic()
            obs.start_mission()
            limit = mission_timeout if mission_timeout is not None else float("inf")
            reported: set[str] = set()
            while obs.result is None:
                obs.spin(0.1)
                for k in g.dead():
                    if k == g.sim_unit:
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
            result.setdefault("method", L.declare_method(scenario))  # as `cpt mission --json`
            result.setdefault("strategy", scenario.get("strategy", "paper"))
            result["wall_s"] = time.monotonic() - t_start
            if record:  # the recorder stops last (``Graph.stop_order``): the result is in the bag
                result["bag"] = str(record)
            dead = g.dead()
            if dead:
                result["dead_nodes"] = [g.describe_death(k) for k in dead]
        finally:
            codes = _stop(g, obs)
        result["stop_s"] = max(g.stop_seconds.values(), default=0.0)  # the slowest process's stop
        if failed := g.faults(codes, skip=tuple(dead)):
            result["failed_nodes"] = failed
        if stuck := g.stuck_teardowns(codes, skip=tuple(dead)):
            result["teardown_stuck"] = stuck
            for line in stuck:
                log(f"note: {line}")
        (run_dir / "result.json").write_text(json.dumps(result, indent=2) + "\n")
        return result, run_dir


def _wait_up(g: Graph, obs: Observer, names: list[str], topics: dict[str, tuple[int, int]], timeout: float,
             domain: int) -> float:
    """Spin until every node and topic is discovered, then until every node reports its endpoints
    matched (``cpt_ros.matched``: discovered is not matched); returns the seconds it took. CptError
    (exit 1) naming everything still missing or unmatched after ``timeout``, or a node that died."""
    t0 = time.monotonic()
    while True:
        missing = obs.missing(names, topics)
        unmatched = [] if missing else obs.unmatched(names)
        if not missing and not unmatched:
            return time.monotonic() - t0
        if dead := g.dead():
            raise CptError("node died during start-up: " + "; ".join(g.describe_death(k) for k in dead), 1)
        if time.monotonic() - t0 > timeout:
            if missing:
                starting = any(m.startswith("node ") for m in missing)
                raise CptError(f"graph incomplete after {timeout:.0f} s on domain {domain}: missing "
                               + "; ".join(missing)  # all of it: bounded by the graph's size
                               + (" (nodes still starting on a loaded machine? raise --discovery-timeout)"
                                  if starting else ""), 1)
            raise CptError(f"graph discovered but not matched after {timeout:.0f} s on domain {domain}: "
                           + "; ".join(unmatched), 1)
        obs.spin(0.05)


def _stop(g: Graph, obs: Observer | None) -> dict[str, int | None]:
    """Stop the graph's nodes, then the launcher's observer (``Observer.close`` says why the order);
    return the nodes' exit codes."""
    try:
        return g.stop()
    finally:
        if obs is not None:
            obs.close()


def _check_bag_path(path: str) -> None:
    p = Path(path)
    if p.suffix != ".mcap":
        raise CptError(f"--record {path}: the bag must be a .mcap file")
    if not p.resolve().parent.is_dir():
        raise CptError(f"--record {path}: folder {p.resolve().parent} does not exist")


def run_no_sim(scenario: dict, args) -> int:
    """Behaviors, arbiter, Declare-Source and the geofence against a real vehicle's topics.

    On wall-clock time, or with ``--use-sim-time`` on the vehicle simulator's /clock. Runs until the
    mission is complete (declared and home) or aborted (the geofence), ``--timeout`` wall seconds or
    Ctrl-C (both abort: the launcher publishes cpt/abort). Then the hand-back: the arbiter commands a
    hold and reports complete/aborted on cpt/mission_state; the launcher waits for that before it
    tears the graph down (``--keep-alive``: after a completion the graph stays up, holding, until
    Ctrl-C). The JSON has the fixed keys; what needs the simulator's truth is null, there is no seed.
    """
    import sys

    scenario = L.for_vehicle(scenario)
    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0"))
    run_dir = Path(args.run_dir) if args.run_dir else Path("runs") / f"vehicle-{time.strftime('%Y%m%d-%H%M%S')}"
    run_dir.mkdir(parents=True, exist_ok=True)
    ns = getattr(args, "namespace", "") or ""
    sim_time = bool(getattr(args, "use_sim_time", False))
    g = Graph(scenario, args.seed, run_dir, domain, lockstep=False, sim=False, remaps=list(args.remap), namespace=ns,
              sim_time=sim_time, viz=getattr(args, "viz", True), foxglove=getattr(args, "foxglove_server", None),
              composed=bool(getattr(args, "composed", True)), processes=int(getattr(args, "processes", None) or 1),
              executor=getattr(args, "executor", None) or "single")
    say = (lambda m: print(m, file=sys.stderr)) if args.json else print
    obs = None
    died: list[str] = []
    code = 0
    try:
        g.start()
        obs = Observer(domain, watch_mission=True, namespace=ns, remaps=list(args.remap), io=P.io_params(scenario))
        names = [s.name for s in g.specs]
        try:  # from here on the nodes may command the vehicle: a Ctrl-C is an abort with a hand-back
            # the launcher's own reports are latched (an LCDP published before it matched is in its history)
            watched = [T.DECLARED_SOURCE, T.MISSION_COMPLETE] + (
                [T.LCDP] if any("lcdp" in la.outputs for la in L.layers_for(scenario)) else [])
            _wait_up(g, obs, names, {T.absolute(t, ns): (1, 0) for t in watched}, args.discovery_timeout, domain)
            say(f"{len(names)} nodes up on ROS_DOMAIN_ID={domain} "
                f"({'sim time: /clock' if sim_time else 'wall clock'}); waiting for sensors on "
                + ", ".join(_remapped(T.absolute(t, ns), args.remap) for t in T.SENSOR_TOPICS))
            t_start = time.monotonic()
            told = 0
            while obs.complete_ns is None and obs.abort_reason is None:
                obs.spin(0.1)
                for note in obs.notes[told:]:  # once each, as the node logged it
                    say(f"warning: {note}")
                told = len(obs.notes)
                for k in g.dead():
                    if k not in died:
                        died.append(k)
                        say(f"node died: {g.describe_death(k)}")
                if args.timeout is not None and time.monotonic() - t_start > args.timeout:
                    say(f"stopping after --timeout {args.timeout:.0f} s: aborting the mission")
                    obs.abort(f"--timeout {args.timeout:g} s of wall time reached")
        except KeyboardInterrupt:
            say("interrupted: aborting the mission")
            obs.abort("interrupted (Ctrl-C)")
        try:
            final = obs.wait_state({"complete", "aborted"}, 5.0)
        except KeyboardInterrupt:
            final = False
        if not final:
            say(f"no final hold confirmed by the arbiter (mission state {obs.state}); the nodes hold as they stop")
        if obs.abort_reason is not None:
            say(f"mission aborted: {obs.abort_reason}")
        out = obs.vehicle_result()
        (run_dir / "result.json").write_text(json.dumps(out, indent=2) + "\n")
        if args.json:
            print(json.dumps(out), flush=True)
        else:
            d = out["declared"]
            where = f"({d[0]:.2f}, {d[1]:.2f}) m" if d else None
            print(f"declared: {where}, LCDPs {out['lcdp_count']}, "
                  f"mission complete: {out['mission_complete']}, mission state: {out['mission_state']}"
                  + (f", aborted: {out['aborted']}" if out["aborted"] else ""), flush=True)
        if getattr(args, "keep_alive", False) and out["mission_complete"] and obs.abort_reason is None:
            say("--keep-alive: the graph stays up, holding the vehicle; Ctrl-C to stop it")
            try:
                while True:
                    obs.spin(0.5)
            except KeyboardInterrupt:
                pass
        print(f"logs: {run_dir}/logs", file=sys.stderr)
        code = 1 if died else 0
    finally:
        codes = _stop(g, obs)
    for fault in g.faults(codes, skip=tuple(died)):
        say(f"node did not stop cleanly: {fault}")
        code = 1
    for line in g.stuck_teardowns(codes, skip=tuple(died)):
        say(f"note: {line}")
    return code


def _remapped(topic: str, remaps: list[str]) -> str:
    for r in remaps:
        src, _, dst = r.partition(":=")
        if src == topic:
            return dst
    return topic
