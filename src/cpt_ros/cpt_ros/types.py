"""The data that crosses cpt's wire, shared by every package: a tick's Sensing, a Command, an LCDP.

All quantities are SI, in the ``map`` frame (REP-103 ENU: x east, y north, yaw 0 = +x, counter-clockwise
positive). Frozen, so a tick's sensing or command can be shared without copies. ROS-free: the cores
and the in-process runner use them; ``cpt_ros.codec`` converts them to and from messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cpt_ros.fields import check, spec

__all__ = ["CONTROL_PERIOD", "CURRENT_TYPES", "Command", "FLUOROMETER_TYPES", "Input", "IoParams", "Lcdp", "MAX_SPEED", "NAV_TYPES",
           "MISSION_STATES", "SENSING_ONLY", "Sensing", "command_fault", "lower_wish"]


@dataclass(frozen=True)
class Sensing:
    """What a behavior sees at one control tick (all measured, never ground truth).

    Attributes
    ----------
    t : mission time, s.
    x, y : vehicle position from navigation, m.
    yaw : vehicle heading, rad, ENU.
    flow_u, flow_v : measured water velocity at the vehicle (current meter, noisy), m/s.
    concentration : fluorometer reading in the detection threshold's unit (the simulator's
        concentration; on a vehicle the calibrated reading, which noise may make slightly negative).
    """

    t: float
    x: float
    y: float
    yaw: float
    flow_u: float
    flow_v: float
    concentration: float


@dataclass(frozen=True)
class Command:
    """A heading/speed command from one behavior (or the arbiter's output).

    ``active=False`` means the behavior does not bid this tick; heading and speed are then ignored.
    """

    behavior: str
    active: bool
    heading: float = 0.0
    speed: float = 0.0


#: m/s: the upper bound of every behavior's declared speed (their params' ``speed`` fields): a command
#: outside 0 .. MAX_SPEED, or with a non-finite heading, never reaches guidance
MAX_SPEED = 20.0


def command_fault(cmd: Command, max_speed: float = MAX_SPEED) -> str | None:
    """Why an *active* command cannot be followed (a diagnostics reason, a fixed string), or None.
    An inactive command is a non-bid: its heading and speed are ignored, so never faulty."""
    if not cmd.active:
        return None
    if not math.isfinite(cmd.heading):
        return "non-finite heading"
    if not math.isfinite(cmd.speed):
        return "non-finite speed"
    if cmd.speed < 0.0:
        return "negative speed"
    if cmd.speed > max_speed:
        return "speed above the maximum"
    return None


@dataclass(frozen=True)
class Lcdp:
    """A last chemical detection point (LCDP, Li et al. Sec. III-B, Fig. 4).

    The point (x_last, y_last) where the vehicle last detected the plume, reported once contact has
    been lost for λ seconds.

    Attributes
    ----------
    t_last : T_last, time of the last detection, s.
    x, y : x_last, y_last, m.
    flow_u, flow_v : low-pass filtered measured flow at T_last, m/s (for up-flow-aware declarators).
    t_first : T_first, time of the first detection of this contact episode, s (NaN = unknown).
        T_last − T_first is how long the vehicle stayed in the plume: short near the source, where
        the plume is narrow, longer down-flow where it has spread (used by ``refined``).
    """

    t_last: float
    x: float
    y: float
    flow_u: float = math.nan
    flow_v: float = math.nan
    t_first: float = math.nan


@dataclass(frozen=True)
class Input:
    """What a layer consumes and at which tick offset — declared once, on the core class (``INPUTS``).

    The in-process runner's tick and the nodes' lockstep gate are both generated from these
    declarations, so a layer runs in the same order in one process and as a node.

    Attributes
    ----------
    name : what is consumed: ``sensing`` (the tick's Sensing), ``sonar`` (the tick's sonar scan),
        ``guidance`` (the arbiter's command), ``lower_wish`` (the highest active command of the layers
        below this one), ``lcdp`` (an LCDP emitted by Maintain-Plume).
    offset : 0 = the value of tick k, passed to ``step(sensing, **values)``; -1 = the value produced at
        tick k-1, given by ``notify_<name>(value)`` after tick k-1 and before ``step`` of tick k.
    every_tick : False for an event (an LCDP): never waited for; applied once the layer has stepped
        the tick that produced it.
    """

    name: str
    offset: int = 0
    every_tick: bool = True


#: the arbiter's mission states (cpt/mission_state): no declaration yet, declared (going home), home
#: (the final hold is out), aborted (geofence, Ctrl-C or --timeout; the final hold is out)
MISSION_STATES = ("running", "declared", "complete", "aborted")


#: what a layer consumes unless it says otherwise: the tick's Sensing
SENSING_ONLY = (Input("sensing"),)


def lower_wish(commands, order) -> Command | None:
    """The lower layers' wish (Avoid-Obstacle's ``notify_wanted``): the highest-priority active command
    among ``commands`` (``order``: layer names, low -> high priority), or None. The runner and the
    layer nodes share this rule, so a layer gets the same wish in both."""
    active = [c for c in commands if c.active and c.behavior in order]
    return max(active, key=lambda c: order.index(c.behavior), default=None)


#: bounds of the control loop's period, s: the simulator's step (0.01 s) to 10 s (the scenario's
#: ``mission.control_period``, the simulator's and every node's ``control_period``)
CONTROL_PERIOD = {"lo": 0.01, "hi": 10.0, "unit": "s"}


#: message types a sensor input can be read from (``cpt_ros.sensors`` has one decoder per name; the
#: adapter table of docs/vehicle.md documents each): the fluorometer's scalar, the current, the navigation
FLUOROMETER_TYPES = ("cpt_interfaces/Concentration", "std_msgs/Float32", "std_msgs/Float64", "sensor_msgs/Temperature",
                     "sensor_msgs/FluidPressure", "sensor_msgs/Illuminance", "sensor_msgs/RelativeHumidity")
CURRENT_TYPES = ("geometry_msgs/TwistStamped", "geometry_msgs/TwistWithCovarianceStamped")
NAV_TYPES = ("nav_msgs/Odometry", "geometry_msgs/PoseStamped", "geometry_msgs/PoseWithCovarianceStamped")

#: a sensor input (IoParams' names, as in ``<sensor>_rate``) -> its name under ``sensors.`` in a scenario
SCENARIO_SENSOR = {"fluorometer": "fluorometer", "current": "current", "odom": "nav"}

#: a sensor sample may be this many of its periods old before a tick counts as stale (two lost
#: samples in a row are tolerated)...
STALE_PERIODS = 2.5
#: ...plus this much for the sensor's own latency and transport, s (a 1 Hz sensor 0.3 s late is
#: at most 1.3 s old; a 10 Hz one 0.4 s)
STALE_LATENCY = 0.5

_RATE = {"lo": 0.1, "hi": 1000.0, "unit": "Hz"}  # as the simulator's sensor rates (SensorParams)
_AGE = {"lo": 0.001, "hi": 1e6, "unit": "s"}


@dataclass(frozen=True)
class IoParams:
    """How a layer node or the arbiter takes its inputs.

    Attributes
    ----------
    lockstep : answer each simulator tick (all three sensors with one stamp) instead of running a timer.
    control_period : s between two control ticks (timer mode); 0.1 s = 10 Hz.
    reliable_sensors : subscribe to sensors reliable (lockstep needs every sample) instead of
        sensor-data QoS (best effort, REP-2003).
    fluorometer_type : message type of sensors/fluorometer (docs/vehicle.md adapter table); a type without a
        header (std_msgs/Float32, Float64) is stamped on receipt.
    fluorometer_offset, fluorometer_gain : linear calibration to the threshold's unit:
        concentration = gain * (raw - offset) (offset in raw units, e.g. the dark reading).
    current_type : message type of sensors/current (water velocity in map, m/s).
    nav_type : message type of nav/odom (pose in map).
    fluorometer_rate, current_rate, odom_rate : Hz, the sensors' sample rates (scenario
        sensors.<name>.rate); they set the default maximum ages.
    fluorometer_max_age, current_max_age, odom_max_age : s; timer mode: a tick whose latest sample of
        that input is older is stale (null = 2.5 periods + 0.5 s of the input's rate).
    max_clock_skew : s; a message stamped further ahead of the node's clock (sim or wall time; in lockstep
        the newest tick) is rejected and counted, never adopted (``cpt_ros.stamps``).
    resync_after : backward stamps in a row after which an input stream is re-synchronised (warned):
        its source restarted its clock, or a replay looped.
    """

    lockstep: bool = False
    control_period: float = spec(0.1, **CONTROL_PERIOD)
    reliable_sensors: bool = False
    fluorometer_type: str = spec("cpt_interfaces/Concentration", choices=FLUOROMETER_TYPES)
    fluorometer_offset: float = spec(0.0, lo=-1e30, hi=1e30)
    fluorometer_gain: float = spec(1.0, lo=0.0, strict=True, hi=1e30)
    current_type: str = spec("geometry_msgs/TwistStamped", choices=CURRENT_TYPES)
    nav_type: str = spec("nav_msgs/Odometry", choices=NAV_TYPES)
    fluorometer_rate: float = spec(1.2, **_RATE)
    current_rate: float = spec(10.0, **_RATE)
    odom_rate: float = spec(10.0, **_RATE)
    fluorometer_max_age: float | None = spec(None, **_AGE)
    current_max_age: float | None = spec(None, **_AGE)
    odom_max_age: float | None = spec(None, **_AGE)
    max_clock_skew: float = spec(1.0, lo=0.0, hi=1e6, unit="s")
    resync_after: int = spec(20, lo=1, hi=1_000_000)

    def __post_init__(self):
        check(self)

    def max_age(self, sensor: str) -> float:
        """The maximum age (s) of ``sensor`` ("fluorometer", "current", "odom"): given, or derived from its rate."""
        given = getattr(self, f"{sensor}_max_age")
        return float(given) if given is not None else STALE_PERIODS / getattr(self, f"{sensor}_rate") + STALE_LATENCY

    def calibrate(self, raw: float) -> float:
        """A raw fluorometer reading in the threshold's unit: gain * (raw - offset)."""
        return self.fluorometer_gain * (raw - self.fluorometer_offset)
