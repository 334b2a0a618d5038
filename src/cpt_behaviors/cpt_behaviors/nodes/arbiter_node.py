"""cpt_arbiter_node: the subsumption arbiter as a node, twist_mux-style but with a safe stop.

Inputs (``inputs``: layer names, low → high priority) arrive on cpt/cmd/<name>; each has a
timeout (``timeouts``, s, in ROS time so sim time and replays work). Locks (``locks``, with
``lock_priorities`` and ``lock_timeouts``) are std_msgs/Bool on cpt/lock/<name>: while one is
true, inputs below its priority are masked. Output: cpt/guidance (the winner, or a safe stop
when nothing is active or fresh) and cpt/active_behavior (transient_local, on change).

Hand-back: the arbiter publishes cpt/mission_state (std_msgs/String, transient_local: running,
declared, complete, aborted) from cpt/declared_source, cpt/mission_complete and cpt/abort. Once the
mission is complete or aborted it commands a **hold** (speed 0, the vehicle's heading) on every tick
instead of any layer's bid, and on SIGINT/SIGTERM it publishes a final hold before it exits, so the
vehicle's last command is never a stale bid of a lower layer. A safe stop or a hold is never
published before navigation has given the vehicle's heading (it would say heading 0).

lockstep: the tick comes only from the simulator's clock (``clock``): tick k is arbitrated once the
clock has announced it, its nav/odom (the heading a safe stop holds) and every live input's answer
are in (``cpt_ros.lockstep.LockstepGate``); an input silent for ``lockstep_guard`` wall seconds is
named in a warning and masked until it answers again, so a dead behavior never hangs the graph —
unless its writer is alive (DDS liveliness, ``cpt_ros.qos.COMMANDS``): a behavior behind on a loaded
machine is waited for up to ``lockstep_alive_wait`` s, so load never changes a lockstep mission.
A message stamped for a tick the clock has not announced yet waits (at most ``HELD`` per input,
within ``max_clock_skew``); further ahead it is rejected and counted, so a future stamp can never
become the tick. Otherwise (free-running) a timer at ``control_period`` arbitrates whatever is
fresh; a stamp more than ``max_clock_skew`` ahead of the node clock is rejected there too.

Every command is validated before it is used (``cpt_ros.types.command_fault``: speed within
0 .. ``max_speed``, finite heading): a faulty one is rejected and counted by reason in
``diagnostics``, as are navigation messages that are not a pose.
"""

from __future__ import annotations

import math
import sys
import time
from collections import defaultdict

from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Bool, Header, String, UInt32

from cpt_behaviors.core.arbiter import Arbiter, ArbiterLock, ArbiterParams
from cpt_interfaces.msg import GuidanceCommand
from cpt_ros import codec, topics
from cpt_ros.diagnostics import Diagnostics
from cpt_ros.liveliness import Liveliness, behind_reporter
from cpt_ros.lockstep import ALIVE_WAIT_S, LockstepGate
from cpt_ros.node import declare_io_parameters, run_node
from cpt_ros.params import freeze_parameters
from cpt_ros.qos import COMMANDS, LATCHED, LATEST, RELIABLE
from cpt_ros.sensors import UnusableSample, adapter, sensor_qos
from cpt_ros.stamps import StampGuard, Verdict
from cpt_ros.types import MAX_SPEED, Command, Input, command_fault
from cpt_ros.wire import from_ns, to_ns

#: lockstep: messages per input held for a tick the clock has not announced yet (the farthest ahead
#: goes first): a real answer is at most one tick early, a flood of future stamps stays bounded
HELD = 4


class ArbiterNode(Node):
    def __init__(self):
        super().__init__("cpt_arbiter")
        io = declare_io_parameters(self)
        p = self.declare_parameter
        inputs = [n for n in p("inputs", [""], ParameterDescriptor(
            description="Layer names, low -> high priority; each listens on cpt/cmd/<name> (cpt launch writes "
                        "them from the layer registry).")).value if n]
        timeouts = list(p("timeouts", [0.5] * max(1, len(inputs)), ParameterDescriptor(
            description="Per-input timeout, s of ROS time (same length as inputs).")).value)
        locks = list(p("locks", [""], ParameterDescriptor(
            description="Lock names ('' = none); each listens on cpt/lock/<name> (std_msgs/Bool).")).value)
        lock_prios = list(p("lock_priorities", [0], ParameterDescriptor(
            description="Per-lock priority: inputs with a lower priority index are masked while engaged.")).value)
        lock_timeouts = list(p("lock_timeouts", [math.inf], ParameterDescriptor(
            description="Per-lock timeout, s; an engaged lock not refreshed within it is released.")).value)
        self.guard = float(p("lockstep_guard", 2.0, ParameterDescriptor(
            description="Lockstep: wall seconds to wait for an input's command before masking it as silent.")).value)
        self.alive_wait = float(p("lockstep_alive_wait", ALIVE_WAIT_S, ParameterDescriptor(
            description="Lockstep: wall seconds to wait for an input whose writer is alive (DDS liveliness: "
                        "behind on a loaded machine, not gone) before masking it.")).value)
        max_speed = float(p("max_speed", MAX_SPEED, ParameterDescriptor(
            description="m/s: an active command faster than this (or negative) is rejected and counted.")).value)
        freeze_parameters(self)
        locks = [n for n in locks if n]
        if not inputs:
            raise SystemExit("cpt_arbiter: set inputs: the layer names, low -> high priority "
                             "(e.g. -p inputs:=[find_plume,maintain_plume,reacquire_plume,declare_source])")
        if len(timeouts) != len(inputs):
            raise SystemExit(f"cpt_arbiter: timeouts has {len(timeouts)} values for {len(inputs)} inputs")
        if len(set(inputs)) != len(inputs):
            raise SystemExit(f"cpt_arbiter: inputs must be unique names, got {inputs}")
        lock_objs = tuple(ArbiterLock(n, int(lock_prios[i]) if i < len(lock_prios) else len(inputs),
                                      float(lock_timeouts[i]) if i < len(lock_timeouts) else math.inf)
                          for i, n in enumerate(locks))
        try:
            self.core = Arbiter(ArbiterParams.from_order(inputs, timeouts=dict(zip(inputs, timeouts, strict=True)),
                                                         locks=lock_objs, max_speed=max_speed))
        except ValueError as exc:
            raise SystemExit(f"cpt_arbiter: invalid parameters: {exc}") from None
        self.inputs = inputs
        self.lockstep = io.lockstep
        self.io = io
        self.diag = Diagnostics(self)
        self.skew_ns = to_ns(io.max_clock_skew)
        # free-running: one guard per stream against the node clock; lockstep: the simulator's clock
        self.stamps = {name: StampGuard(self.skew_ns, io.resync_after) for name in ["odom", *inputs]}
        self.clock_ns = -1  # lockstep: the newest tick the simulator's clock announced
        self.held: dict[str, dict[int, object]] = defaultdict(dict)  # lockstep: stamped after clock_ns
        self.guidance_pub = self.create_publisher(GuidanceCommand, topics.GUIDANCE, COMMANDS)
        self.active_pub = self.create_publisher(String, topics.ACTIVE_BEHAVIOR, LATCHED)
        self._active = None
        self.yaw: float | None = None
        self.tick_ns: int | None = None
        self.last_guidance: GuidanceCommand | None = None
        self.state_pub = self.create_publisher(String, topics.MISSION_STATE, LATCHED)
        self.state = "running"
        self.state_pub.publish(String(data=self.state))
        self.final = False  # complete or aborted: hold from now on
        # lockstep: ticks arbitrated with masked inputs (the simulator reports them: not the runner's mission)
        self.degraded = 0
        self.degraded_pub = self.create_publisher(UInt32, topics.DEGRADED_TICKS, LATCHED)
        # lockstep: the tick (the simulator's clock) is arbitrated once its odometry and every live input are in
        self.live = Liveliness()
        self.gate = LockstepGate([Input("clock"), Input("odom")] + [Input(topics.cmd(n)) for n in inputs],
                                 self.arbitrate_tick, wait=self.guard, on_masked=self.on_masked,
                                 alive=self.live.alive, alive_wait=self.alive_wait,
                                 on_behind=behind_reporter(self, self.diag, self.alive_wait))
        if self.lockstep:  # first, so a tick's clock is taken before its odometry when both are waiting
            self.create_subscription(ClockMsg, topics.CLOCK, self.on_clock, RELIABLE)
        # lockstep needs every tick's answer; free-running only the newest counts, so a burst queued while
        # this process waited for the CPU collapses to its newest command instead of being replayed
        cmd_qos = COMMANDS if self.lockstep else LATEST
        for name in inputs:
            self.live.subscribe(self, topics.cmd(name), GuidanceCommand, topics.cmd(name),
                                lambda m, n=name: self.on_command(n, m), cmd_qos)
        for name in locks:
            self.create_subscription(Bool, topics.lock(name), lambda m, n=name: self.on_lock(n, m), RELIABLE)
        self.nav = adapter("odom", io)
        self.create_subscription(self.nav.msg, topics.ODOM, self.on_odom, sensor_qos(io))
        self.create_subscription(PointStamped, topics.DECLARED_SOURCE, lambda _m: self.set_state("declared"), LATCHED)
        self.create_subscription(Header, topics.MISSION_COMPLETE, lambda _m: self.set_state("complete"), LATCHED)
        self.create_subscription(String, topics.ABORT, self.on_abort, LATCHED)
        if self.lockstep:
            self.create_timer(0.05, self.gate.check, clock=Clock())
        else:
            self.create_timer(io.control_period, self.on_timer)
        self.get_logger().info(f"arbiter over {inputs} (low -> high), locks {locks or 'none'}, "
                               f"{'lockstep' if self.lockstep else 'timer'} mode")

    # -- inputs: validated, then time-checked --------------------------------------------------------
    def _reject(self, topic: str, reason: str, detail: str = "") -> None:
        self.diag.count(f"rejected {topic}: {reason}")
        self.get_logger().warning(f"rejected {topic} message: {reason}{' ' + detail if detail else ''}",
                                  throttle_duration_sec=2.0)

    def _fresh(self, name: str, topic: str, ns: int) -> bool:
        """Free-running: the stamp is not ahead of the node clock, nor behind the input's last one."""
        now = self.get_clock().now().nanoseconds
        verdict = self.stamps[name].check(ns, now if now > 0 else None)
        if verdict in (Verdict.AHEAD, Verdict.BACKWARDS):
            self._reject(topic, verdict.value)
            return False
        if verdict is Verdict.RESYNC:
            self.diag.count(f"{name} stream re-synchronised")
            self.get_logger().warning(f"{topic}: stamps went backwards {self.io.resync_after} times in a row: "
                                      f"re-synchronised at {from_ns(ns):.3f} s")
        return True

    def _admit(self, key: str, topic: str, ns: int, value) -> bool | None:
        """Lockstep: into the gate if ``ns`` is the tick the clock announced (or one already stepped: a
        repeat), held if it is just ahead, else rejected. Returns the gate's answer (None = held or
        rejected): only the simulator's ticks are ever arbitrated."""
        if ns == self.clock_ns or ns <= self.gate.stepped:
            return self.gate.put(key, ns, value)
        if ns < self.clock_ns:
            self._reject(topic, "stamp off the simulator's ticks")
            return None
        if self.clock_ns >= 0 and ns - self.clock_ns > self.skew_ns:
            self._reject(topic, "stamp ahead of the simulator's clock",
                         f"({from_ns(ns - self.clock_ns):.1f} s ahead)")
            return None
        held = self.held[key]
        held[ns] = value
        if len(held) > HELD:  # the farthest ahead cannot be the next tick's real answer
            del held[max(held)]
            self.diag.count("held messages dropped (too many ahead of the clock)")
        return None

    def on_clock(self, msg) -> None:
        """Lockstep: the simulator announces tick ``ns``; the inputs held for it go to the gate."""
        ns = codec.time_ns(msg.clock)
        if ns <= self.clock_ns:
            return  # a re-sent tick
        self.clock_ns = ns
        self.gate.put("clock", ns, None)
        for key, held in self.held.items():
            for stamp in [s for s in held if s <= ns]:
                value = held.pop(stamp)
                if stamp == ns:
                    self.gate.put(key, stamp, value)
                else:
                    self.diag.count(f"rejected {key}: stamp off the simulator's ticks")

    def on_command(self, name: str, msg: GuidanceCommand) -> None:
        topic = topics.cmd(name)
        self.live.heard(topic)
        if msg.behavior and msg.behavior != name:
            self.diag.count("behavior name mismatch")
        cmd = codec.command_from_msg(msg, name)
        fault = command_fault(cmd, self.core.params.max_speed)
        if fault is not None:
            return self._reject(topic, fault)
        ns = codec.msg_ns(msg)
        if not self.lockstep:
            if self._fresh(name, topic, ns):
                self.core.update(cmd, from_ns(ns))
            return None
        if topic in self.gate.silent and ns > self.gate.stepped:
            self.get_logger().info(f"input {name} answers again")
        self._admit(topic, topic, ns, cmd)
        return None

    def on_lock(self, name: str, msg: Bool) -> None:
        # lockstep: time is the tick being arbitrated; otherwise the node clock (sim or wall)
        now = self.tick_ns if self.lockstep and self.tick_ns is not None else self.get_clock().now().nanoseconds
        self.core.set_lock(name, bool(msg.data), from_ns(now))

    # -- the mission state and the hand-back --------------------------------------------------------
    def set_state(self, state: str) -> None:
        """running -> declared -> complete | aborted; complete and aborted are final (then: hold)."""
        if self.final or state == self.state or (state == "declared" and self.state != "running"):
            return
        self.state = state
        self.final = state in ("complete", "aborted")
        self.get_logger().info(f"mission state: {state}" + (" (holding: speed 0, current heading)" if self.final
                                                             else ""))
        if self.final and not self.lockstep:
            self.publish_hold()  # at once; lockstep holds from the next tick it arbitrates
        self.state_pub.publish(String(data=state))

    def on_abort(self, msg: String) -> None:
        self.get_logger().error(f"mission aborted: {msg.data}")
        self.set_state("aborted")

    def publish_hold(self, stamp_ns: int | None = None) -> bool:
        """The hold command (speed 0, the vehicle's heading); not before the heading is known."""
        if self.yaw is None:
            self.diag.count("hold without a known heading (not published)")
            return False
        if stamp_ns is None:  # lockstep: the last tick's stamp (the node clock is not the simulator's there)
            lockstep_tick = self.tick_ns if self.lockstep else None
            stamp_ns = lockstep_tick if lockstep_tick is not None else self.get_clock().now().nanoseconds
        stamp = stamp_ns
        self.last_guidance = codec.command_to_msg(Command("hold", True, float(self.yaw), 0.0), stamp)
        self.guidance_pub.publish(self.last_guidance)
        self.diag.count("ticks hold")
        if self._active != "hold":
            self._active = "hold"
            self.active_pub.publish(String(data="hold"))
        return True

    def hand_back(self) -> None:
        """SIGINT/SIGTERM: a final hold and the final state go out before the node exits."""
        if not self.final:
            self.state, self.final = "aborted", True
            self.state_pub.publish(String(data=self.state))
        sent = self.publish_hold()
        self.get_logger().info(f"shutdown: {'final hold sent' if sent else 'no heading known: no hold sent'}, "
                               f"mission state {self.state}")
        time.sleep(0.3)  # let the middleware deliver them before the node is destroyed

    def on_odom(self, msg) -> None:
        try:
            odom = self.nav.decode(msg)
        except UnusableSample as exc:
            return self._reject(topics.ODOM, str(exc))
        except (AttributeError, TypeError, ValueError):
            odom = None
        if odom is None:
            return self._reject(topics.ODOM, "non-finite pose")
        ns, (_x, _y, yaw) = odom
        if ns is None:  # stamp 0: on receipt (free-running); a lockstep tick always has its stamp
            if self.lockstep:
                return self._reject(topics.ODOM, "unset stamp")
            ns = self.get_clock().now().nanoseconds
        if not self.lockstep:
            if self._fresh("odom", topics.ODOM, ns):
                self.yaw = yaw
            return None
        if self._admit("odom", topics.ODOM, ns, yaw) is False and ns == self.gate.stepped \
                and self.last_guidance is not None:
            self.guidance_pub.publish(self.last_guidance)  # a re-sent tick: our answer may be lost
        return None

    def arbitrate_tick(self, k_ns: int, now: dict, _prev: dict) -> None:
        self.tick_ns = k_ns
        if now.get("odom") is not None:
            self.yaw = now["odom"]  # the heading of this tick (a safe stop holds it)
        t = from_ns(k_ns)
        for name in self.inputs:
            cmd = now.get(topics.cmd(name))
            if cmd is not None:
                self.core.update(cmd, t)
        result = self.core.arbitrate(t, self.yaw)
        if not (self.final and self.publish_hold(k_ns)):
            self.publish(result, k_ns)

    def on_masked(self, k_ns: int, names: list[str]) -> None:
        self.diag.count("inputs masked as silent", len(names))
        self.degraded += 1
        self.degraded_pub.publish(UInt32(data=self.degraded))
        self.get_logger().error(f"no command for t={from_ns(k_ns):.2f} s from {', '.join(names)} "
                                f"within {self.guard:.1f} s: masking {'it' if len(names) == 1 else 'them'}")

    def on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds
        if self.yaw is None:  # a safe stop needs the vehicle's heading: nothing before navigation
            self.diag.count("ticks before navigation")
            return
        if self.final:
            self.publish_hold(now)
            return
        self.publish(self.core.arbitrate(from_ns(now), self.yaw), now)

    def publish(self, result, stamp_ns: int) -> None:
        self.last_guidance = codec.command_to_msg(result.command, stamp_ns)
        self.guidance_pub.publish(self.last_guidance)
        self.diag.count(f"ticks {result.active_behavior}")
        if result.active_behavior != self._active:
            self._active = result.active_behavior
            self.active_pub.publish(String(data=self._active))
        self.diag.values["active_behavior"] = self._active
        self.diag.values["silent inputs"] = ", ".join(sorted(self.gate.silent)) or "none"


def main(args=None) -> int:
    return run_node(ArbiterNode, args, before_shutdown=lambda node: node.hand_back())


if __name__ == "__main__":
    sys.exit(main())
