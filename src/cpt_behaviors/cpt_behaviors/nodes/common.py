"""What every cpt node shares: parameters from core dataclasses, sensor input, diagnostics, main().

Nodes stay thin: a core's frozen params dataclass becomes declared ROS parameters (description
from the dataclass docstring, a range), sensor messages become one ``Sensing`` per control tick
(validated: NaN/inf, negative concentration, stamps going backwards are rejected, counted and
warned about, throttled), and ``run_node`` is the init → spin → clean shutdown of ros2/examples.
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import typing
from collections import Counter
from collections.abc import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from cpt_behaviors.core.types import Command, Sensing
from cpt_behaviors.core.wire import from_ns, ns_to_stamp, stamp_to_ns, yaw_from_quaternion
from cpt_interfaces.msg import Concentration, GuidanceCommand

#: reliable, keep-last 100: what sensor drivers and commands publish with and lockstep consumers use;
#: 100 ticks of history let a slower reader (the recorder at low priority) lag without losing samples
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: latched state (declared source, active behavior): late joiners get the last value
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)

def lean_for_lockstep(node: Node) -> int:
    """Drop what a lockstep simulation never uses from a node's wait set; returns how many.

    rclpy rebuilds the wait set from every entity on each wake-up, and a lockstep tick wakes every
    node several times, so entities cost ticks (measured: ~20 % more ticks per second without
    them). Removed: the QoS-event handlers of the endpoints (every endpoint is cpt's own) and the
    parameter/type-description services (parameters are frozen at start-up and written in the run
    folder's params files). Never done outside lockstep: on a vehicle both are worth their cost.
    """
    n = 0
    for endpoint in [*node.publishers, *node.subscriptions]:
        for h in endpoint.event_handlers:
            node.remove_waitable(h)
            h.destroy()
            n += 1
        endpoint.event_handlers = []  # so destroy_node does not remove them a second time
    services = list(node.services)
    for srv in services:
        node.destroy_service(srv)
    return n + len(services)


_FIELD_DOC = re.compile(r"^\s{0,8}([a-z_][a-z0-9_, ]*) : (.+)$")


def field_docs(cls) -> dict[str, str]:
    """One-line descriptions of dataclass fields from the numpydoc "Attributes" of its docstring."""
    docs: dict[str, str] = {}
    lines = (cls.__doc__ or "").splitlines()
    for i, line in enumerate(lines):
        m = _FIELD_DOC.match(line)
        if not m:
            continue
        text = m.group(2).strip()
        for nxt in lines[i + 1: i + 3]:  # one continuation line at most keeps it a one-liner
            if nxt.startswith(" " * 8) and not _FIELD_DOC.match(nxt):
                text += " " + nxt.strip()
            break
        for name in m.group(1).split(","):
            docs[name.strip()] = text
    return docs


def _descriptor(name: str, value, doc: str, rng: tuple | None) -> ParameterDescriptor:
    d = ParameterDescriptor(name=name, description=doc or name, read_only=False)
    if rng is not None and isinstance(value, bool) is False:
        lo, hi = rng
        if isinstance(value, int):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        elif isinstance(value, float) and math.isfinite(value):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    return d


def _ros_value(v):
    """A dataclass value as a ROS parameter value (None -> NaN, tuples -> lists)."""
    if v is None:
        return math.nan
    if isinstance(v, tuple):
        return [float(x) for x in v]
    return v


def declare_dataclass(node: Node, instance, prefix: str = "", ranges: dict | None = None,
                      skip: tuple[str, ...] = ()):
    """Declare every field of a frozen params dataclass as ``prefix.field`` and return the filled copy.

    Nested dataclasses become nested names; ``None`` (an optional number) travels as NaN; tuples of
    numbers as double arrays. ``ranges`` maps a field name to (lo, hi); numeric fields without
    one get [0, 1e9] if their default is >= 0, else (-1e9, 1e9).
    """
    ranges = ranges or {}
    docs = field_docs(type(instance))
    hints = typing.get_type_hints(type(instance))
    values = {}
    for f in dataclasses.fields(instance):
        if f.name in skip:
            continue
        default = getattr(instance, f.name)
        name = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(default):
            values[f.name] = declare_dataclass(node, default, name + ".", ranges.get(f.name + ".", {}))
            continue
        rv = _ros_value(default)
        rng = ranges.get(f.name)
        if rng is None and isinstance(rv, int | float) and not isinstance(rv, bool):
            rng = (0.0, 1e9) if (isinstance(rv, int) or (math.isfinite(rv) and rv >= 0)) else (-1e9, 1e9)
        if isinstance(rv, float) and math.isinf(rv):
            rng = None
        value = node.declare_parameter(name, rv, _descriptor(name, rv, docs.get(f.name, ""), rng)).value
        if default is None:
            value = None if (value is None or (isinstance(value, float) and math.isnan(value))) else float(value)
        elif isinstance(default, tuple):
            value = tuple(float(x) for x in value)
        elif isinstance(default, float) and isinstance(value, int):
            value = float(value)
        elif hints.get(f.name) is int and isinstance(value, float) and value.is_integer():
            value = int(value)
        values[f.name] = value
    try:
        return dataclasses.replace(instance, **values)
    except (ValueError, TypeError) as exc:
        raise SystemExit(f"{node.get_name()}: invalid parameters: {exc}") from None


def freeze_parameters(node: Node) -> None:
    """Parameters are read at start-up (the cores are frozen dataclasses): refuse runtime changes."""

    def _refuse(params):
        changed = [p.name for p in params if node.has_parameter(p.name)]
        if not changed:  # a declaration (subclasses declare more after the base), not a change
            return SetParametersResult(successful=True)
        names = ", ".join(changed)
        return SetParametersResult(successful=False,
                                   reason=f"{names}: parameters are read at start-up; restart the node to change them")

    node.add_on_set_parameters_callback(_refuse)


def command_msg(cmd: Command, stamp_ns: int, frame_id: str = "map") -> GuidanceCommand:
    m = GuidanceCommand(behavior=cmd.behavior, active=bool(cmd.active), heading=float(cmd.heading),
                        speed=float(cmd.speed))
    m.header.stamp.sec, m.header.stamp.nanosec = ns_to_stamp(stamp_ns)
    m.header.frame_id = frame_id
    return m


def msg_ns(msg) -> int:
    """Integer nanoseconds of a message's header stamp."""
    return stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)


class Diagnostics:
    """Counters and a status line published on /diagnostics once per wall second."""

    def __init__(self, node: Node, name: str | None = None, period: float = 1.0):
        self.node = node
        self.name = name or node.get_fully_qualified_name()
        self.counts: Counter[str] = Counter()
        self.values: dict[str, str] = {}
        self.level = DiagnosticStatus.OK
        self.message = "ok"
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE)
        self._timer = node.create_timer(period, self.publish, clock=rclpy.clock.Clock())

    def count(self, key: str, n: int = 1) -> None:
        self.counts[key] += n

    def status(self, level: int, message: str) -> None:
        self.level, self.message = level, message

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        st = DiagnosticStatus(level=bytes([self.level]) if isinstance(self.level, int) else self.level,
                              name=self.name, message=self.message, hardware_id="cpt")
        st.values = [KeyValue(key=k, value=str(v)) for k, v in sorted(self.counts.items())]
        st.values += [KeyValue(key=k, value=v) for k, v in sorted(self.values.items())]
        msg.status = [st]
        self._pub.publish(msg)


class SensorInput:
    """The three sensor topics → one ``Sensing`` per control tick.

    lockstep: a tick is complete when /nav/odom, /sensors/current and /sensors/fluorometer with
    the same stamp have arrived (the simulator publishes all three each tick) → ``on_tick``.
    free-running: a timer at ``period`` (node clock: sim or wall) builds a Sensing from the latest
    sample of each, if none is older than ``max_age`` s; otherwise ``on_stale`` is called.
    Invalid messages (non-finite values, negative concentration, a stamp older than the previous
    one) are dropped with a throttled warning and counted in diagnostics.
    """

    TOPICS = ("/nav/odom", "/sensors/current", "/sensors/fluorometer")

    def __init__(self, node: Node, diagnostics: Diagnostics, on_tick: Callable[[Sensing, int], None],
                 lockstep: bool, period: float, max_age: float, reliable: bool,
                 on_stale: Callable[[int, str], None] | None = None,
                 on_repeat: Callable[[int], None] | None = None):
        self.node, self.diag, self.on_tick, self.on_stale = node, diagnostics, on_tick, on_stale
        self.on_repeat = on_repeat
        self.lockstep = lockstep
        self.max_age = max_age
        qos = RELIABLE if reliable else qos_profile_sensor_data
        self._odom: tuple[int, float, float, float] | None = None
        self._cur: tuple[int, float, float] | None = None
        self._conc: tuple[int, float] | None = None
        self._last_ns = {"odom": -1, "current": -1, "fluorometer": -1}
        self._last_tick = -1
        node.create_subscription(Odometry, "/nav/odom", self._on_odom, qos)
        node.create_subscription(TwistStamped, "/sensors/current", self._on_current, qos)
        node.create_subscription(Concentration, "/sensors/fluorometer", self._on_conc, qos)
        if not lockstep:
            node.create_timer(period, self._on_timer)

    # -- validation -----------------------------------------------------------------------------
    def _reject(self, topic: str, why: str) -> None:
        self.diag.count(f"rejected {topic}: {why}")
        self.node.get_logger().warning(f"rejected {topic} message: {why}", throttle_duration_sec=2.0)

    def _ordered(self, key: str, topic: str, ns: int) -> bool:
        if ns < self._last_ns[key] or (ns == self._last_ns[key] and not self.lockstep):
            self._reject(topic, f"stamp went backwards ({from_ns(ns):.3f} s < {from_ns(self._last_ns[key]):.3f} s)")
            return False
        self._last_ns[key] = ns
        return True

    def _on_odom(self, msg: Odometry) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        vals = (p.x, p.y, q.x, q.y, q.z, q.w)
        if not all(math.isfinite(v) for v in vals):
            return self._reject("/nav/odom", "non-finite pose")
        ns = msg_ns(msg)
        if not self._ordered("odom", "/nav/odom", ns):
            return None
        self._odom = (ns, p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w))
        self._maybe_tick()
        return None

    def _on_current(self, msg: TwistStamped) -> None:
        u, v = msg.twist.linear.x, msg.twist.linear.y
        if not (math.isfinite(u) and math.isfinite(v)):
            return self._reject("/sensors/current", "non-finite velocity")
        ns = msg_ns(msg)
        if not self._ordered("current", "/sensors/current", ns):
            return None
        self._cur = (ns, u, v)
        self._maybe_tick()
        return None

    def _on_conc(self, msg: Concentration) -> None:
        c = msg.concentration
        if not math.isfinite(c):
            return self._reject("/sensors/fluorometer", "non-finite concentration")
        if c < 0.0:
            return self._reject("/sensors/fluorometer", f"negative concentration {c:g}")
        ns = msg_ns(msg)
        if not self._ordered("fluorometer", "/sensors/fluorometer", ns):
            return None
        self._conc = (ns, c)
        self._maybe_tick()
        return None

    # -- ticks ----------------------------------------------------------------------------------
    def _sensing(self, t_ns: int) -> Sensing:
        _, x, y, yaw = self._odom
        _, u, v = self._cur
        _, c = self._conc
        return Sensing(t=from_ns(t_ns), x=x, y=y, yaw=yaw, flow_u=u, flow_v=v, concentration=c)

    def _maybe_tick(self) -> None:
        if not self.lockstep or self._odom is None or self._cur is None or self._conc is None:
            return
        ns = self._odom[0]
        if ns == self._cur[0] == self._conc[0]:
            if ns > self._last_tick:
                self._last_tick = ns
                self.diag.count("ticks")
                self.on_tick(self._sensing(ns), ns)
            elif ns == self._last_tick and self.on_repeat is not None:
                self.diag.count("repeated ticks")
                self.on_repeat(ns)

    def _on_timer(self) -> None:
        now = self.node.get_clock().now().nanoseconds
        missing = [name for name, s in (("/nav/odom", self._odom), ("/sensors/current", self._cur),
                                        ("/sensors/fluorometer", self._conc))
                   if s is None or (now - s[0]) * 1e-9 > self.max_age]
        if missing:
            self.diag.count("stale ticks")
            if self.on_stale:
                self.on_stale(now, ", ".join(missing))
            return
        self.diag.count("ticks")
        self.on_tick(self._sensing(now), now)


def declare_io_parameters(node: Node) -> dict:
    """Parameters every sensor-driven node has: timing mode and input QoS."""
    get = node.declare_parameter
    return {
        "lockstep": get("lockstep", False, ParameterDescriptor(
            description="Answer each simulator tick (all three sensors with one stamp) instead of running a timer.")).value,
        "control_period": get("control_period", 0.1, _descriptor(
            "control_period", 0.1, "Control period, s (timer mode).", (0.001, 100.0))).value,
        "sensor_max_age": get("sensor_max_age", 1.0, _descriptor(
            "sensor_max_age", 1.0, "Timer mode: a sensor sample older than this (s) makes the tick stale.",
            (0.001, 1e6))).value,
        "reliable_sensors": get("reliable_sensors", False, ParameterDescriptor(
            description="Subscribe to sensors reliable (lockstep needs every sample) instead of "
                        "sensor-data QoS (best effort, REP-2003).")).value,
    }


def _program() -> str:
    import os

    return os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "cpt node"


def run_node(factory: Callable[[], Node], args=None, body: Callable | None = None) -> int:
    """init → construct → spin → clean shutdown on SIGINT/SIGTERM; one-line errors, no traceback.

    ``body(node, executor) -> int`` replaces the plain spin (the simulator runs its own loop).
    A parameter out of its declared range or unparsable ``--ros-args`` exit 2 with one line.
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    try:
        rclpy.init(args=args)
    except RuntimeError as exc:  # RCLError: e.g. a -p value that is not valid YAML
        print(f"{_program()}: invalid arguments: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    node = None
    code = 0
    try:
        try:
            node = factory()
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise SystemExit(f"{_program()}: invalid parameters: {exc}") from None
        if getattr(node, "lockstep", False):
            lean_for_lockstep(node)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        import os

        prof_dir = os.environ.get("CPT_PROFILE_DIR")  # developer aid: per-node cProfile dumps
        if prof_dir:
            import cProfile

            prof = cProfile.Profile()
            prof.enable()
        try:
            if body is None:
                executor.spin()
            else:
                code = body(node, executor)
        finally:
            if prof_dir:
                prof.disable()
                prof.dump_stats(os.path.join(prof_dir, f"{node.get_name()}.prof"))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        if isinstance(exc.code, str):
            print(exc.code, file=sys.stderr)
            code = 2
        else:
            code = int(exc.code or 0)
    finally:
        try:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        except KeyboardInterrupt:
            pass
    return code
