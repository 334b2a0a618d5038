"""cpt_arbiter_node: the subsumption arbiter as a node, twist_mux-style but with a safe stop.

Inputs (``inputs``: behavior names, low → high priority) arrive on /cpt/cmd/<name>; each has a
timeout (``timeouts``, s, in ROS time so sim time and replays work). Locks (``locks``, with
``lock_priorities`` and ``lock_timeouts``) are std_msgs/Bool on /cpt/lock/<name>: while one is
true, inputs below its priority are masked. Output: /cpt/guidance (the winner, or a safe stop
when nothing is active or fresh) and /cpt/active_behavior (transient_local, on change).

lockstep: each tick (an /nav/odom stamp) is arbitrated once every live input has answered it;
an input silent for ``lockstep_guard`` wall seconds is named in a warning and masked until it
answers again, so a dead behavior never hangs the graph. Otherwise a timer at
``control_period`` arbitrates whatever is fresh.
"""

from __future__ import annotations

import math
import sys
import time

from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock
from rclpy.node import Node
from std_msgs.msg import Bool, String

from cpt_behaviors.core.arbiter import Arbiter, ArbiterLock, ArbiterParams
from cpt_behaviors.core.types import BEHAVIOR_NAMES, Command
from cpt_behaviors.core.wire import from_ns, yaw_from_quaternion
from cpt_behaviors.nodes.common import (
    LATCHED,
    RELIABLE,
    Diagnostics,
    command_msg,
    declare_io_parameters,
    freeze_parameters,
    msg_ns,
    run_node,
)
from cpt_interfaces.msg import GuidanceCommand


class ArbiterNode(Node):
    def __init__(self):
        super().__init__("cpt_arbiter")
        io = declare_io_parameters(self)
        p = self.declare_parameter
        inputs = list(p("inputs", list(BEHAVIOR_NAMES), ParameterDescriptor(
            description="Behavior names, low -> high priority; each listens on /cpt/cmd/<name>.")).value)
        timeouts = list(p("timeouts", [0.5] * len(inputs), ParameterDescriptor(
            description="Per-input timeout, s of ROS time (same length as inputs).")).value)
        locks = list(p("locks", [""], ParameterDescriptor(
            description="Lock names ('' = none); each listens on /cpt/lock/<name> (std_msgs/Bool).")).value)
        lock_prios = list(p("lock_priorities", [0], ParameterDescriptor(
            description="Per-lock priority: inputs with a lower priority index are masked while engaged.")).value)
        lock_timeouts = list(p("lock_timeouts", [math.inf], ParameterDescriptor(
            description="Per-lock timeout, s; an engaged lock not refreshed within it is released.")).value)
        self.guard = float(p("lockstep_guard", 2.0, ParameterDescriptor(
            description="Lockstep: wall seconds to wait for an input's command before masking it as silent.")).value)
        freeze_parameters(self)
        locks = [n for n in locks if n]
        if len(timeouts) != len(inputs):
            raise SystemExit(f"cpt_arbiter: timeouts has {len(timeouts)} values for {len(inputs)} inputs")
        if len(set(inputs)) != len(inputs) or not inputs:
            raise SystemExit(f"cpt_arbiter: inputs must be unique, non-empty names, got {inputs}")
        lock_objs = tuple(ArbiterLock(n, int(lock_prios[i]) if i < len(lock_prios) else len(inputs),
                                      float(lock_timeouts[i]) if i < len(lock_timeouts) else math.inf)
                          for i, n in enumerate(locks))
        try:
            self.core = Arbiter(ArbiterParams.from_order(inputs, timeouts=dict(zip(inputs, timeouts, strict=True)),
                                                         locks=lock_objs))
        except ValueError as exc:
            raise SystemExit(f"cpt_arbiter: invalid parameters: {exc}") from None
        self.inputs = inputs
        self.lockstep = bool(io["lockstep"])
        self.diag = Diagnostics(self)
        self.guidance_pub = self.create_publisher(GuidanceCommand, "/cpt/guidance", RELIABLE)
        self.active_pub = self.create_publisher(String, "/cpt/active_behavior", LATCHED)
        self._active = None
        self.yaw: float | None = None
        self.pending: dict[int, dict[str, Command]] = {}
        self.tick_ns: int | None = None
        self.tick_wall = 0.0
        self.done_ns = -1
        self.silent: set[str] = set()
        self.last_guidance: GuidanceCommand | None = None
        for name in inputs:
            self.create_subscription(GuidanceCommand, f"/cpt/cmd/{name}",
                                     lambda m, n=name: self.on_command(n, m), RELIABLE)
        for name in locks:
            self.create_subscription(Bool, f"/cpt/lock/{name}", lambda m, n=name: self.on_lock(n, m), RELIABLE)
        self.create_subscription(Odometry, "/nav/odom", self.on_odom, RELIABLE)
        if self.lockstep:
            self.create_timer(0.05, self.check_guard, clock=Clock())
        else:
            self.create_timer(io["control_period"], self.on_timer)
        self.get_logger().info(f"arbiter over {inputs} (low -> high), locks {locks or 'none'}, "
                               f"{'lockstep' if self.lockstep else 'timer'} mode")

    def on_command(self, name: str, msg: GuidanceCommand) -> None:
        if msg.behavior and msg.behavior != name:
            self.diag.count(f"behavior name mismatch on /cpt/cmd/{name}")
        cmd = Command(name, bool(msg.active), float(msg.heading), float(msg.speed))
        ns = msg_ns(msg)
        if not self.lockstep:
            self.core.update(cmd, from_ns(ns))
            return
        if ns <= self.done_ns:
            return  # a late answer to a tick already arbitrated
        self.pending.setdefault(ns, {})[name] = cmd
        if name in self.silent and ns == self.tick_ns:
            self.silent.discard(name)
            self.get_logger().info(f"input {name} answers again")
        self.try_tick()

    def on_lock(self, name: str, msg: Bool) -> None:
        # lockstep: time is the tick being arbitrated; otherwise the node clock (sim or wall)
        now = self.tick_ns if self.lockstep and self.tick_ns is not None else self.get_clock().now().nanoseconds
        self.core.set_lock(name, bool(msg.data), from_ns(now))

    def on_odom(self, msg: Odometry) -> None:
        q = msg.pose.pose.orientation
        yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w)
        if math.isfinite(yaw):
            self.yaw = yaw
        if self.lockstep:
            ns = msg_ns(msg)
            if self.tick_ns is None or ns > self.tick_ns:
                self.tick_ns, self.tick_wall = ns, time.monotonic()
                self.try_tick()
            elif ns == self.done_ns and self.last_guidance is not None:
                self.guidance_pub.publish(self.last_guidance)  # a re-sent tick: our answer may be lost

    def try_tick(self, force: bool = False) -> None:
        if self.tick_ns is None or self.tick_ns <= self.done_ns:
            return
        got = self.pending.get(self.tick_ns, {})
        missing = [n for n in self.inputs if n not in got and n not in self.silent]
        if missing and not force:
            return
        t = from_ns(self.tick_ns)
        for cmd in got.values():
            self.core.update(cmd, t)
        self.publish(self.core.arbitrate(t, self.yaw), self.tick_ns)
        self.done_ns = self.tick_ns
        for ns in [k for k in self.pending if k <= self.done_ns]:
            del self.pending[ns]

    def check_guard(self) -> None:
        if self.tick_ns is None or self.tick_ns <= self.done_ns or time.monotonic() - self.tick_wall < self.guard:
            return
        got = self.pending.get(self.tick_ns, {})
        missing = [n for n in self.inputs if n not in got and n not in self.silent]
        if missing:
            self.silent.update(missing)
            self.diag.count("inputs masked as silent", len(missing))
            self.get_logger().error(f"no command for t={from_ns(self.tick_ns):.2f} s from {', '.join(missing)} "
                                    f"within {self.guard:.1f} s: masking {'it' if len(missing) == 1 else 'them'}")
        self.try_tick(force=True)

    def on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds
        self.publish(self.core.arbitrate(from_ns(now), self.yaw), now)

    def publish(self, result, stamp_ns: int) -> None:
        self.last_guidance = command_msg(result.command, stamp_ns)
        self.guidance_pub.publish(self.last_guidance)
        self.diag.count(f"ticks {result.active_behavior}")
        if result.active_behavior != self._active:
            self._active = result.active_behavior
            self.active_pub.publish(String(data=self._active))
        self.diag.values["active_behavior"] = self._active
        self.diag.values["silent inputs"] = ", ".join(sorted(self.silent)) or "none"


def main(args=None) -> int:
    return run_node(ArbiterNode, args)


if __name__ == "__main__":
    sys.exit(main())
