"""The three sensor inputs -> one ``Sensing`` per control tick: adapters, calibration, staleness.

A vehicle publishes what its drivers publish, so each input is read through an *adapter* chosen by
parameter (``IoParams.fluorometer_type``, ``current_type``, ``nav_type``; no code change for the
user). An adapter turns one message into (stamp ns or None, values); None = the message has no
header and is stamped on receipt with the node clock (sim time under ``use_sim_time``). The table
(``ADAPTERS``) is the adapter table of docs/vehicle.md; to read another type (e.g. marine_acoustic_msgs/Dvl on
a full ROS install) add its name to the tuple in ``cpt_ros.types`` and a decoder here.

Validation, by a fixed set of diagnostics keys (reasons, never values): non-finite values, an
orientation that is not a rotation (``wire.yaw_from_orientation``), a stamp more than
``max_clock_skew`` ahead of the node's clock and a stamp older than the last accepted one are
dropped with a throttled warning (``cpt_ros.stamps``: a stream re-synchronises after
``resync_after`` backward stamps in a row); finite negative fluorometer readings are valid (background noise after the dark offset
is subtracted) and are used as they are for the threshold test (``concentration > threshold``).

Freshness (free-running): a tick is stale when an input's latest sample is older than its maximum
age. An input that arrives, steadily, slower than that age allows (a 1 Hz current meter with
``sensors.current.rate`` left at 10 Hz) can never be fresh: ``RateWatch`` measures its rate from its
stamps and says so once, with the key to set, instead of a "no fresh sensor data" every few seconds.
"""

from __future__ import annotations

import math
import statistics
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, TwistStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, Illuminance, RelativeHumidity, Temperature
from std_msgs.msg import Float32, Float64

from cpt_interfaces.msg import Concentration
from cpt_ros import codec, topics
from cpt_ros.diagnostics import Diagnostics
from cpt_ros.fields import field_spec
from cpt_ros.qos import RELIABLE, SENSOR_DATA
from cpt_ros.stamps import StampGuard, Verdict
from cpt_ros.types import (
    CURRENT_TYPES,
    FLUOROMETER_TYPES,
    NAV_TYPES,
    SCENARIO_SENSOR,
    STALE_LATENCY,
    STALE_PERIODS,
    IoParams,
    Sensing,
)
from cpt_ros.wire import from_ns, to_ns, yaw_from_orientation

__all__ = ["ADAPTERS", "HELD", "Adapter", "RateWatch", "SensorInput", "UnusableSample", "adapter", "sensor_qos"]

#: a header stamp of 0 is "not set": such a sample is stamped on receipt
_UNSET = 0
#: lockstep: samples per input waiting for the other inputs of their tick (a real one is at most one
#: tick early; a flood of stamps no tick has stays bounded)
HELD = 4


@dataclass(frozen=True)
class Adapter:
    """How one message type becomes a sample.

    Attributes
    ----------
    msg : the message class.
    decode : message -> (stamp ns, or None to stamp on receipt; the values), or None if non-finite
        (``UnusableSample`` with the reason for another fault); values are (raw,) for the fluorometer, (u, v) m/s for the current,
        (x, y, yaw) m, m, rad for navigation.
    field : the field read, as docs/vehicle.md names it.
    """

    msg: type
    decode: Callable[[Any], tuple[int | None, tuple[float, ...]] | None]
    field: str


class UnusableSample(ValueError):
    """A message that decodes but cannot be used; the text is its diagnostics reason (a fixed string)."""


def _stamp(msg) -> int | None:
    ns = codec.msg_ns(msg)
    return None if ns == _UNSET else ns


def _scalar(get: Callable[[Any], float], stamped: bool = True):
    def decode(msg):
        return (_stamp(msg) if stamped else None), (float(get(msg)),)
    return decode


def _twist(get: Callable[[Any], Any]):
    def decode(msg):
        lin = get(msg).linear
        u, v = float(lin.x), float(lin.y)
        return (_stamp(msg), (u, v)) if math.isfinite(u) and math.isfinite(v) else None
    return decode


def _pose(get: Callable[[Any], Any]):
    def decode(msg):
        pose = get(msg)
        p, q = pose.position, pose.orientation
        vals = (p.x, p.y, q.x, q.y, q.z, q.w)
        if not all(math.isfinite(v) for v in vals):
            return None
        yaw = yaw_from_orientation(q.x, q.y, q.z, q.w)
        if yaw is None:  # an all-zero quaternion would read as heading 0, a huge one as NaN
            raise UnusableSample("unset orientation" if max(abs(q.x), abs(q.y), abs(q.z), abs(q.w)) < 0.5
                                 else "orientation not a unit quaternion")
        return _stamp(msg), (float(p.x), float(p.y), yaw)
    return decode


#: sensor -> message type name -> Adapter (the adapter table of docs/vehicle.md)
ADAPTERS: dict[str, dict[str, Adapter]] = {
    "fluorometer": {
        "cpt_interfaces/Concentration": Adapter(Concentration, _scalar(lambda m: m.concentration), "concentration"),
        "std_msgs/Float32": Adapter(Float32, _scalar(lambda m: m.data, stamped=False), "data"),
        "std_msgs/Float64": Adapter(Float64, _scalar(lambda m: m.data, stamped=False), "data"),
        "sensor_msgs/Temperature": Adapter(Temperature, _scalar(lambda m: m.temperature), "temperature"),
        "sensor_msgs/FluidPressure": Adapter(FluidPressure, _scalar(lambda m: m.fluid_pressure), "fluid_pressure"),
        "sensor_msgs/Illuminance": Adapter(Illuminance, _scalar(lambda m: m.illuminance), "illuminance"),
        "sensor_msgs/RelativeHumidity": Adapter(RelativeHumidity, _scalar(lambda m: m.relative_humidity),
                                                "relative_humidity"),
    },
    "current": {
        "geometry_msgs/TwistStamped": Adapter(TwistStamped, _twist(lambda m: m.twist), "twist.linear.x/y"),
        "geometry_msgs/TwistWithCovarianceStamped": Adapter(TwistWithCovarianceStamped,
                                                            _twist(lambda m: m.twist.twist), "twist.twist.linear.x/y"),
    },
    "odom": {
        "nav_msgs/Odometry": Adapter(Odometry, _pose(lambda m: m.pose.pose), "pose.pose"),
        "geometry_msgs/PoseStamped": Adapter(PoseStamped, _pose(lambda m: m.pose), "pose"),
        "geometry_msgs/PoseWithCovarianceStamped": Adapter(PoseWithCovarianceStamped, _pose(lambda m: m.pose.pose),
                                                           "pose.pose"),
    },
}
assert tuple(ADAPTERS["fluorometer"]) == FLUOROMETER_TYPES and tuple(ADAPTERS["current"]) == CURRENT_TYPES \
    and tuple(ADAPTERS["odom"]) == NAV_TYPES, "cpt_ros.types lists the adapters' names"

#: sensor -> its relative topic
TOPIC = {"odom": topics.ODOM, "current": topics.CURRENT, "fluorometer": topics.FLUOROMETER}
#: the reason a sample of each sensor is unusable (a diagnostics key)
_UNUSABLE = {"odom": "non-finite pose", "current": "non-finite velocity",
             "fluorometer": "non-finite concentration"}


def adapter(sensor: str, io: IoParams) -> Adapter:
    """The adapter ``io`` selects for ``sensor`` ("odom", "current", "fluorometer")."""
    name = {"odom": io.nav_type, "current": io.current_type, "fluorometer": io.fluorometer_type}[sensor]
    return ADAPTERS[sensor][name]


def sensor_qos(io: IoParams):
    """Reliable in lockstep (every sample counts), sensor-data QoS (REP-2003) otherwise: a best-effort
    vehicle publisher matches it, and a reliable one does too."""
    return RELIABLE if io.reliable_sensors or io.lockstep else SENSOR_DATA


#: intervals between samples an input's rate is measured over (their median: a lost sample or a
#: burst does not move it), and how many are needed before it is judged
RATE_WINDOW = 8
RATE_MIN_INTERVALS = 2


def _value(x: float) -> str:
    """A suggested value as a scenario and ``-p`` take it: 2 significant digits, a float (1.0, not 1)."""
    return repr(float(f"{x:.2g}"))


class RateWatch:
    """The rate one input's samples arrive at (from their stamps) against the maximum age it is held to.

    ``check`` tells whether the input's staleness is explained by that rate: its measured period is
    longer than its maximum age and its latest sample is no older than that period allows (else it
    has stopped: a dropout, not a rate). The first time it is, ``check`` also returns the one line to
    say: the rate measured, the rate (or max age) declared and the key to set. ROS-free.
    """

    def __init__(self, sensor: str, io: IoParams):
        self.sensor = sensor
        self.declared = float(getattr(io, f"{sensor}_rate"))
        self.max_age = io.max_age(sensor)
        self.age_given = getattr(io, f"{sensor}_max_age") is not None
        self.rate_lo = field_spec(IoParams, f"{sensor}_rate").lo
        self._last: int | None = None
        self._intervals: deque[int] = deque(maxlen=RATE_WINDOW)
        self.said: str | None = None

    def sample(self, ns: int) -> None:
        """An accepted sample stamped ``ns``."""
        if self._last is not None and ns > self._last:
            self._intervals.append(ns - self._last)
        self._last = ns

    def period(self) -> float | None:
        """The measured period, s (None until ``RATE_MIN_INTERVALS`` intervals are in)."""
        if len(self._intervals) < RATE_MIN_INTERVALS:
            return None
        return statistics.median(self._intervals) * 1e-9

    def check(self, now_ns: int) -> tuple[bool, str | None]:
        """(whether the rate explains the input's staleness at ``now_ns``, the line to say now or None)."""
        period = self.period()
        if period is None or period <= self.max_age or self._last is None:
            return False, None
        if (now_ns - self._last) * 1e-9 > STALE_PERIODS * period + STALE_LATENCY:
            return False, None  # it has stopped: a dropout
        if self.said is not None:
            return True, None
        self.said = self._line(period)
        return True, self.said

    def _line(self, period: float) -> str:
        topic, name = TOPIC[self.sensor], SCENARIO_SENSOR[self.sensor]
        rate = 1.0 / period
        age = math.ceil((STALE_PERIODS * period + STALE_LATENCY) * 10) / 10  # what a rate of 1/period gives
        head = f"{topic} arrives at {_value(rate)} Hz but "
        if self.age_given:
            key, param, value = f"sensors.max_age.{self.sensor}", f"{self.sensor}_max_age", repr(age)
            head += f"{key} is {self.max_age:.3g} s"
        else:
            head += f"sensors.{name}.rate is {self.declared:.3g} Hz (max age {self.max_age:.3g} s)"
            if rate >= self.rate_lo:
                key, param, value = f"sensors.{name}.rate", f"{self.sensor}_rate", _value(rate)
            else:
                key, param, value = f"sensors.max_age.{self.sensor}", f"{self.sensor}_max_age", repr(age)
                head += f", slower than any rate (>= {self.rate_lo:g} Hz)"
        return f"{head}: set {key}: {value} in the scenario (or -p {param}:={value})"


class SensorInput:
    """The three sensor inputs → one ``Sensing`` per control tick.

    lockstep: a tick is complete when nav/odom, sensors/current and sensors/fluorometer with the
    same stamp have arrived (the simulator publishes all three each tick) → ``on_tick``.
    free-running: a timer at ``control_period`` (node clock: sim or wall) builds a Sensing from the
    latest sample of each input — hold-last-value, so a 1 Hz sensor's sample serves the ten ticks
    until the next one, as the simulator's sample-and-hold sensors do — if none is older than its
    maximum age (``IoParams.max_age``: 2.5 periods of its rate + 0.5 s unless given); otherwise
    ``on_stale`` is called with the stale inputs' topics, less those a ``RateWatch`` explains (said
    once in the log and kept on diagnostics as "<topic> rate"): '' when it explains them all.
    """

    def __init__(self, node: Node, diagnostics: Diagnostics, on_tick: Callable[[Sensing, int], None],
                 io: IoParams, on_stale: Callable[[int, str], None] | None = None,
                 on_repeat: Callable[[int], None] | None = None):
        self.node, self.diag, self.on_tick, self.on_stale = node, diagnostics, on_tick, on_stale
        self.on_repeat = on_repeat
        self.io = io
        self.lockstep = io.lockstep
        self.max_age = {s: io.max_age(s) for s in TOPIC}
        self.rates = {s: RateWatch(s, io) for s in TOPIC}
        qos = sensor_qos(io)
        self.latest: dict[str, tuple[int, tuple[float, ...]] | None] = {s: None for s in TOPIC}
        self.max_ahead_ns = to_ns(io.max_clock_skew)
        self.guards = {s: StampGuard(self.max_ahead_ns, io.resync_after) for s in TOPIC}
        self._last_tick = -1
        self.held: dict[str, dict[int, tuple[float, ...]]] = {s: {} for s in TOPIC}  # lockstep: by stamp
        for sensor, topic in TOPIC.items():
            ad = adapter(sensor, io)
            node.create_subscription(ad.msg, topic, lambda m, s=sensor, a=ad: self._on_msg(s, a, m), qos)
        if not self.lockstep:
            node.create_timer(io.control_period, self._on_timer)

    # -- validation -----------------------------------------------------------------------------
    def _reject(self, topic: str, reason: str, detail: str = "") -> None:
        """Count by reason (a fixed set of diagnostics keys), log the detail (throttled)."""
        self.diag.count(f"rejected {topic}: {reason}")
        self.node.get_logger().warning(f"rejected {topic} message: {reason}{' ' + detail if detail else ''}",
                                       throttle_duration_sec=2.0)

    def _on_msg(self, sensor: str, ad: Adapter, msg) -> None:
        topic = TOPIC[sensor]
        try:
            sample = ad.decode(msg)
        except UnusableSample as exc:
            return self._reject(topic, str(exc))
        except (AttributeError, TypeError, ValueError):  # a message of an unexpected shape
            sample = None
        if sample is None:
            return self._reject(topic, _UNUSABLE[sensor])
        ns, values = sample
        if sensor == "fluorometer":
            if not math.isfinite(values[0]):
                return self._reject(topic, _UNUSABLE[sensor])
            values = (self.io.calibrate(values[0]),)
            if not math.isfinite(values[0]):
                return self._reject(topic, "calibrated value not finite")
            if values[0] < 0.0:
                self.diag.count("fluorometer readings below zero (used as they are)")
        now = self.node.get_clock().now().nanoseconds
        if ns is None:
            if now == 0:  # use_sim_time before the first /clock: the node has no time to stamp it with
                self.diag.count(f"{sensor} samples before the first clock")
                return None
            ns = now
            self.diag.count(f"{sensor} stamped on receipt")
        if self.lockstep:
            return self._on_tick_sample(sensor, topic, ns, values)
        guard = self.guards[sensor]
        last = guard.last_ns
        ref = self.reference_ns(now)
        verdict = guard.check(ns, ref)
        if verdict is Verdict.AHEAD:
            return self._reject(topic, verdict.value, f"({from_ns(ns - ref):.1f} s ahead: are the vehicle and cpt on "
                                "one clock (NTP, or --use-sim-time with the vehicle's /clock)?)")
        if verdict is Verdict.BACKWARDS:
            return self._reject(topic, verdict.value, f"({from_ns(ns):.3f} s < {from_ns(last):.3f} s)")
        if verdict is Verdict.REPEAT and not self.lockstep:
            self.diag.count(f"{sensor} repeated samples (same stamp)")
            return None
        if verdict is Verdict.RESYNC:
            self.diag.count(f"{sensor} stream re-synchronised")
            self.node.get_logger().warning(
                f"{topic}: {self.io.resync_after} stamps in a row before the last accepted one "
                f"({from_ns(last):.3f} s): re-synchronised at {from_ns(ns):.3f} s (a restarted source or a replay)")
        self.latest[sensor] = (ns, values)
        self.rates[sensor].sample(ns)
        return None

    def _on_tick_sample(self, sensor: str, topic: str, ns: int, values: tuple[float, ...]) -> None:
        """Lockstep: a tick exists once all three inputs have a sample with its stamp (the simulator
        publishes them together), so a stamp on one input alone is never adopted. Samples wait by stamp,
        at most ``HELD`` per input (the farthest ahead goes first); ahead of the last tick by more than
        ``max_clock_skew``, or before it, they are rejected."""
        last = self._last_tick
        if last >= 0 and ns - last > self.max_ahead_ns:
            return self._reject(topic, Verdict.AHEAD.value, f"({from_ns(ns - last):.1f} s ahead of the tick)")
        if ns < last:
            return self._reject(topic, Verdict.BACKWARDS.value, f"({from_ns(ns):.3f} s < {from_ns(last):.3f} s)")
        if ns == last:
            if sensor == "odom" and self.on_repeat is not None:  # the simulator re-sent the tick
                self.diag.count("repeated ticks")
                self.on_repeat(ns)
            return None
        held = self.held[sensor]
        held[ns] = values
        if len(held) > HELD:
            del held[max(held)]
            self.diag.count("held samples dropped (too many ahead of the tick)")
        common = set(self.held["odom"]) & set(self.held["current"]) & set(self.held["fluorometer"])
        if common:
            k = min(common)
            for name, queue in self.held.items():
                self.latest[name] = (k, queue[k])
                for stamp in [t for t in queue if t <= k]:
                    del queue[stamp]
                self.guards[name].last_ns = k
            self._last_tick = k
            self.diag.count("ticks")
            self.on_tick(self._sensing(k), k)
        return None

    def reference_ns(self, now_ns: int) -> int | None:
        """The time a stamp is checked against: the node's clock (sim or wall time; 0 = no /clock yet)
        when free-running, in lockstep the last tick (the simulator's, all three inputs stamped with it)."""
        if not self.lockstep and now_ns > 0:
            return now_ns
        if self.lockstep:
            return self._last_tick if self._last_tick >= 0 else None
        newest = max(g.last_ns for g in self.guards.values())
        return newest if newest >= 0 else None

    # -- ticks ----------------------------------------------------------------------------------
    def _sensing(self, t_ns: int) -> Sensing:
        x, y, yaw = self.latest["odom"][1]
        u, v = self.latest["current"][1]
        (c,) = self.latest["fluorometer"][1]
        return Sensing(t=from_ns(t_ns), x=x, y=y, yaw=yaw, flow_u=u, flow_v=v, concentration=c)

    def stale(self, now_ns: int) -> list[str]:
        """The inputs whose latest sample is missing or older than its maximum age at ``now_ns``."""
        return [sensor for sensor, s in self.latest.items()
                if s is None or (now_ns - s[0]) * 1e-9 > self.max_age[sensor]]

    def _unexplained(self, stale: list[str], now_ns: int) -> list[str]:
        """The stale inputs no rate mismatch explains; a mismatch is said once and kept on diagnostics."""
        out = []
        for sensor in stale:
            explained, line = self.rates[sensor].check(now_ns)
            if line is not None:
                self.node.get_logger().warning(line)
                self.diag.values[f"{TOPIC[sensor]} rate"] = line
            if not explained:
                out.append(sensor)
        return out

    def _on_timer(self) -> None:
        now = self.node.get_clock().now().nanoseconds
        stale = self.stale(now)
        if stale:
            if any(self.latest[sensor] is None for sensor in stale):
                self.diag.count("ticks before the first samples")  # not stale: nothing has arrived yet
            else:
                self.diag.count("stale ticks")
                for sensor in stale:
                    self.diag.count(f"stale {sensor}")
            if self.on_stale:
                self.on_stale(now, ", ".join(TOPIC[s] for s in self._unexplained(stale, now)))
            return
        self.diag.count("ticks")
        self.on_tick(self._sensing(now), now)
