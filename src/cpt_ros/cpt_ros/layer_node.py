"""A behavior layer as a node: its declared inputs in, one GuidanceCommand per tick on ``cpt/cmd/<layer>``.

The node is generated from the core's declarations (``INPUTS``, ``cpt_ros.types.Input``), as the
in-process runner's tick is: a core writes only ``step`` (and ``notify_<input>`` for what it takes
after the tick). Inputs and where they come from:

* ``sensing`` — nav/odom, sensors/current, sensors/fluorometer, one Sensing per tick (``SensorInput``);
* ``scan`` — sonar/ranges (sensor_msgs/LaserScan, REP-117 ranges; a bad scan is counted, the tick
  runs without it);
* ``wanted`` — the highest active command of the layers below (``lower_layers``, on cpt/cmd/<name>),
  the runner's rule (``lower_wish``);
* ``command`` — cpt/guidance, the arbiter's output the vehicle follows;
* ``lcdp`` — cpt/lcdp, an event (applied after the tick that emitted it).

Lockstep (the simulator's ticks): one ``LockstepGate`` orders them as the runner does. Free-running
(a vehicle, a replay): a timer at the control period steps with the latest values; inputs after
the tick are applied as they arrive. Every tick is answered (a command or an explicit inactive),
so the arbiter can arbitrate deterministically.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Path
from rclpy.clock import Clock
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Header

from cpt_interfaces.msg import GuidanceCommand
from cpt_interfaces.msg import Lcdp as LcdpMsg
from cpt_ros import codec, topics
from cpt_ros.diagnostics import Diagnostics
from cpt_ros.liveliness import Liveliness, behind_reporter
from cpt_ros.lockstep import ALIVE_WAIT_S, LockstepGate
from cpt_ros.node import declare_io_parameters
from cpt_ros.params import declare_dataclass, descriptor, freeze_parameters
from cpt_ros.qos import COMMANDS, EVENTS, LATCHED, RELIABLE
from cpt_ros.sensors import SensorInput, sensor_qos
from cpt_ros.types import SENSING_ONLY, Command, Input, Sensing, command_fault, lower_wish
from cpt_ros.wire import from_ns, to_ns

__all__ = ["LayerNode", "ReportingLayerNode"]


class LayerNode(Node):
    """Generic layer node: ``core_factory(params)`` has ``INPUTS`` and ``step(sensing, **inputs) -> Command``.

    ``decoders`` maps an input name to a function that turns its decoded message fields into what the
    core takes (e.g. ``scan``: the LaserScan's fields -> ``SonarScan``).
    """

    def __init__(self, layer: str, core_factory, default_params, decoders: dict[str, Callable] | None = None):
        super().__init__(f"cpt_{layer}")
        self.layer = layer
        io = declare_io_parameters(self)
        self.io = io
        self.lockstep = io.lockstep
        self.params = declare_dataclass(self, default_params)
        self.inputs: tuple[Input, ...] = getattr(core_factory, "INPUTS", SENSING_ONLY)
        names = {i.name for i in self.inputs}
        p = self.declare_parameter
        self.wait = float(p("lockstep_wait", 1.0, descriptor(
            "lockstep_wait", 1.0, "Lockstep: wall s to wait for an input of the tick before stepping without it "
            "(keep below the arbiter's lockstep_guard).", (0.0, 1e6))).value)
        self.alive_wait = float(p("lockstep_alive_wait", ALIVE_WAIT_S, descriptor(
            "lockstep_alive_wait", ALIVE_WAIT_S, "Lockstep: wall s to wait for an input whose writer is alive "
            "(DDS liveliness: behind on a loaded machine, not gone) before stepping without it.",
            (0.0, 1e6))).value)
        self.max_age = float(p("input_max_age", 1.0, descriptor(
            "input_max_age", 1.0, "Timer mode: an input (sonar scan, lower-layer command) older than this (s) "
            "is not used.", (0.0, 1e6))).value)
        self.lower: list[str] = []
        if "wanted" in names:
            self.lower = [n for n in p("lower_layers", [""], descriptor(
                "lower_layers", [""], "Layers below this one, low -> high priority (cpt/cmd/<name>): their "
                "highest active command is the wish; [''] = none (the layer takes it from cpt/guidance).",
                None)).value if n]
        freeze_parameters(self)
        try:
            self.core = core_factory(self.params)
        except ValueError as exc:
            raise SystemExit(f"cpt_{layer}: invalid parameters: {exc}") from None
        self.decoders = decoders or {}
        self.diag = Diagnostics(self)
        self.cmd_pub = self.create_publisher(GuidanceCommand, topics.cmd(layer), COMMANDS)
        # a core that plans a path (``plan()``) shows it on cpt/plan/<layer> whenever its phase changes
        self.plan_pub = (self.create_publisher(Path, topics.plan(layer), LATCHED)
                         if callable(getattr(self.core, "plan", None)) else None)
        self._phase = None
        self.last_cmd: GuidanceCommand | None = None
        self.latest: dict[str, tuple[int, Any]] = {}  # timer mode: latest value of each input
        gate_inputs = [i for i in self.inputs if i.name != "wanted"] + [
            Input(f"wanted:{n}", -1) for n in self.lower]
        self.live = Liveliness()
        self.gate = LockstepGate(gate_inputs, self._step_gated, self._apply_event, self.wait, self._masked,
                                 alive=self.live.alive, alive_wait=self.alive_wait,
                                 on_behind=behind_reporter(self, self.diag, self.alive_wait))
        # lockstep: from writers whose liveliness is tracked (a behind writer is waited for)
        cmd_qos = COMMANDS if self.lockstep else RELIABLE
        self.sensors = SensorInput(self, self.diag, self.on_sensing, io, on_stale=self.on_stale,
                                   on_repeat=self.on_repeat)
        if "scan" in names:
            self.create_subscription(LaserScan, topics.SONAR, self.on_scan, sensor_qos(io))
        if "command" in names:
            self.live.subscribe(self, "command", GuidanceCommand, topics.GUIDANCE, self.on_guidance, cmd_qos)
        for n in self.lower:
            self.live.subscribe(self, f"wanted:{n}", GuidanceCommand, topics.cmd(n),
                                lambda m, n=n: self.on_lower(n, m), cmd_qos)
        if "lcdp" in names:
            self.create_subscription(LcdpMsg, topics.LCDP, self.on_lcdp, EVENTS)
        if self.lockstep and len(gate_inputs) > 1:
            self.create_timer(0.05, self.gate.check, clock=Clock())
        self.get_logger().info(f"{layer} ready ({'lockstep' if self.lockstep else 'timer'} mode; inputs "
                               f"{', '.join(i.name for i in gate_inputs)})")

    # -- inputs -------------------------------------------------------------------------------------
    def _put(self, name: str, ns: int, value: Any) -> None:
        self.live.heard(name)
        if name != "sensing":
            # the node clock, or in lockstep the simulator's newest tick: a future stamp would be a tick of
            # its own in the gate (stepping the current one early) or a sample that never ages
            ref = self.sensors.reference_ns(self.get_clock().now().nanoseconds)
            if ref is not None and ns - ref > self.sensors.max_ahead_ns:
                return self._reject(name, "stamp ahead of the clock")
        if self.lockstep:
            if not self.gate.put(name, ns, value) and name != "sensing":
                self.diag.count("late or repeated inputs")
            return None
        inp = self.gate.inputs.get(name)
        if inp is not None and inp.offset == -1 and not inp.every_tick:
            self._apply_event(name, ns, value)
        elif name == "command":
            self._notify("command", value)
        else:
            self.latest[name] = (ns, value)

    def on_sensing(self, s: Sensing, stamp_ns: int) -> None:
        if self.lockstep:
            self._put("sensing", stamp_ns, s)
        else:
            self._step_timer(s, stamp_ns)

    def _reject(self, topic: str, reason: str, detail: str = "") -> None:
        self.diag.count(f"rejected {topic}: {reason}")
        self.get_logger().warning(f"rejected {topic} message: {reason}{' ' + detail if detail else ''}",
                                  throttle_duration_sec=2.0)

    def on_scan(self, msg: LaserScan) -> None:
        fields, why, odd = codec.scan_from_msg(msg)
        for kind, n in odd.items():
            self.diag.count(f"scan beams {kind}", n)
        if why is not None:
            self._reject(topics.SONAR, "unusable scan geometry", why)
        decode = self.decoders.get("scan", lambda f: f)
        self._put("scan", codec.msg_ns(msg), decode(fields) if fields is not None else None)

    def on_guidance(self, msg: GuidanceCommand) -> None:
        cmd = codec.command_from_msg(msg)
        fault = command_fault(replace(cmd, active=True))  # what the vehicle follows: always checked
        if fault is not None:
            return self._reject(topics.GUIDANCE, fault)
        self._put("command", codec.msg_ns(msg), cmd)
        return None

    def on_lower(self, name: str, msg: GuidanceCommand) -> None:
        """A lower layer's command; one the arbiter would reject (``command_fault``) is rejected here too."""
        cmd = codec.command_from_msg(msg, name)
        fault = command_fault(cmd)
        if fault is not None:
            return self._reject("lower layer command", fault)
        self._put(f"wanted:{name}", codec.msg_ns(msg), cmd)
        return None

    def on_lcdp(self, msg: LcdpMsg) -> None:
        if not (math.isfinite(msg.point.x) and math.isfinite(msg.point.y)):
            return self._reject(topics.LCDP, "non-finite point")
        emitted, lcdp = codec.lcdp_from_msg(msg)
        self._put("lcdp", emitted, lcdp)
        return None

    # -- ticks ----------------------------------------------------------------------------------------
    def _notify(self, name: str, value: Any) -> None:
        getattr(self.core, f"notify_{name}")(value)

    def _apply_event(self, name: str, ns: int, value: Any) -> None:
        """An event input (an LCDP) once its tick has been stepped; nodes with outputs override."""
        try:
            getattr(self.core, f"notify_{name}")(from_ns(ns), value)
        except ValueError as exc:
            self._reject(name, "invalid event", str(exc))

    def _masked(self, k_ns: int, names: list[str]) -> None:
        self.diag.count("inputs masked as silent", len(names))
        self.get_logger().warning(f"t={from_ns(k_ns):.2f} s: no {', '.join(names)} within {self.wait:g} s; "
                                  "stepping without (not waited for until it arrives)", throttle_duration_sec=5.0)

    def _step_gated(self, k_ns: int, now: dict, prev: dict) -> None:
        for inp in self.inputs:
            if inp.offset != -1 or not inp.every_tick:
                continue
            if inp.name == "wanted":
                if self.lower and any(f"wanted:{n}" in prev for n in self.lower):
                    self._notify("wanted", lower_wish([prev[f"wanted:{n}"] for n in self.lower
                                                       if f"wanted:{n}" in prev], self.lower))
            elif inp.name in prev:
                self._notify(inp.name, prev[inp.name])
        extra = {i.name: now.get(i.name) for i in self.inputs if i.offset == 0 and i.name != "sensing"}
        self.step(now["sensing"], k_ns, extra) if "sensing" in now else self.diag.count("ticks without sensing")

    def _step_timer(self, s: Sensing, stamp_ns: int) -> None:
        def fresh(name):
            v = self.latest.get(name)
            return v[1] if v is not None and (stamp_ns - v[0]) * 1e-9 <= self.max_age else None

        if self.lower:
            self._notify("wanted", lower_wish([c for n in self.lower if (c := fresh(f"wanted:{n}")) is not None],
                                              self.lower))
        extra = {i.name: fresh(i.name) for i in self.inputs if i.offset == 0 and i.name != "sensing"}
        self.step(s, stamp_ns, extra)

    def step(self, s: Sensing, stamp_ns: int, extra: dict) -> None:
        cmd = self.core.step(s, **extra)
        self.after_step(s, stamp_ns)
        self.diag.count("active ticks" if cmd.active else "inactive ticks")
        if "scan" in extra:
            self.diag.count("ticks with sonar" if extra["scan"] is not None else "ticks without sonar")
        self.last_cmd = codec.command_to_msg(cmd, stamp_ns)
        self.cmd_pub.publish(self.last_cmd)

    def on_repeat(self, stamp_ns: int) -> None:
        """The simulator re-sent a tick (its answer may have been lost): answer it again."""
        if self.last_cmd is not None and codec.msg_ns(self.last_cmd) == stamp_ns:
            self.cmd_pub.publish(self.last_cmd)

    def after_step(self, s: Sensing, stamp_ns: int) -> None:
        """Hook for extra outputs of the tick, published before the command (e.g. an LCDP)."""
        phase = getattr(self.core, "phase", None)
        if isinstance(phase, str):
            self.diag.values["phase"] = phase
        if self.plan_pub is not None and phase != self._phase:
            self._phase = phase
            self.plan_pub.publish(codec.path_to_msg(self.core.plan(), stamp_ns))

    def on_stale(self, stamp_ns: int, missing: str) -> None:
        if missing:  # '' when every stale input is one SensorInput named as too slow for its rate, once
            self.get_logger().warning(f"no fresh sensor data ({missing}): inactive", throttle_duration_sec=5.0)
        self.cmd_pub.publish(codec.command_to_msg(Command(self.layer, False), stamp_ns))


class ReportingLayerNode(LayerNode):
    """A layer node that also publishes its core's reports, generated from ``OUTPUTS`` as the runner
    routes them (``cpt_mission.mission``): after each step, before the tick's command,

    * ``lcdp`` -> cpt/lcdp (``codec.lcdp_to_msg``, ``emitted`` = the tick; QoS ``EVENTS``, so a late reader
      gets the mission's LCDPs so far), for Declare-Source and the sim;
    * ``declaration`` -> cpt/declared_source (PointStamped, latched, stamp = the declaration time);
    * ``mission_complete`` -> cpt/mission_complete (Header, latched, stamp = the tick).

    A peer strategy's node is then one line: ``ReportingLayerNode(name, Core, Params())``.
    """

    def __init__(self, layer: str, core_factory, default_params, decoders: dict[str, Callable] | None = None):
        super().__init__(layer, core_factory, default_params, decoders)
        outputs = tuple(getattr(core_factory, "OUTPUTS", ()))
        unknown = set(outputs) - {"lcdp", "declaration", "mission_complete"}
        if unknown:
            raise SystemExit(f"cpt_{layer}: no topic for the outputs {sorted(unknown)}")
        self.outputs = outputs
        self.lcdp_pub = self.create_publisher(LcdpMsg, topics.LCDP, EVENTS) if "lcdp" in outputs else None
        self.declared_pub = (self.create_publisher(PointStamped, topics.DECLARED_SOURCE, LATCHED)
                             if "declaration" in outputs else None)
        self.complete_pub = (self.create_publisher(Header, topics.MISSION_COMPLETE, LATCHED)
                             if "mission_complete" in outputs else None)

    def after_step(self, s: Sensing, stamp_ns: int) -> None:
        super().after_step(s, stamp_ns)
        if self.lcdp_pub is not None:
            while (lcdp := self.core.pop_lcdp()) is not None:
                self.lcdp_pub.publish(codec.lcdp_to_msg(lcdp, stamp_ns))
                self.diag.count("lcdps")
                self.get_logger().info(f"LCDP ({lcdp.x:.2f}, {lcdp.y:.2f}) T_last={lcdp.t_last:.2f} s")
        if self.declared_pub is not None and (decl := self.core.pop_declaration()) is not None:
            self.declared_pub.publish(codec.point_to_msg(decl.x, decl.y, to_ns(decl.t)))
            self.diag.values["declared"] = f"({decl.x:.3f}, {decl.y:.3f}) at t={decl.t:.2f} s"
            self.get_logger().info(f"source declared at ({decl.x:.3f}, {decl.y:.3f}) m by {decl.method}, "
                                   f"t={decl.t:.2f} s")
        if self.complete_pub is not None and self.core.pop_mission_complete() is not None:
            self.complete_pub.publish(codec.header(stamp_ns))
            self.get_logger().info(f"home: mission complete at t={from_ns(stamp_ns):.1f} s")
