"""cpt_avoid_obstacle_node: Avoid-Obstacle (steer around sonar contacts, escape from kelp) as a node.

Inputs: the three sensor topics (as every behavior), /sonar/ranges (sensor_msgs/LaserScan →
``SonarScan``, angles in base_link), /cpt/guidance (the arbiter's output → ``notify_command``: the
command the vehicle follows, which the stuck detector needs) and, when the core has
``notify_wanted``, the commands of the layers below (``lower_layers``, on /cpt/cmd/<name>): their
highest-priority active command of the tick is the lower layers' wish, as the runner computes it.
Output: /cpt/cmd/avoid_obstacle, every tick.

Lockstep: tick k is stepped only once (1) the three sensors of tick k, (2) the scan stamped k,
(3) the guidance of the previous tick k-1 and (4) the lower layers' commands of tick k-1 have
arrived — the order of the in-process runner (``avoid.step(s_k, scan_k)`` after
``avoid.notify_wanted(lower_{k-1})`` and ``avoid.notify_command(guidance_{k-1})``, both after
``step(s_{k-1})``). Messages from different topics are not ordered, so the node gates on stamps.
An input still missing after ``lockstep_wait`` wall seconds (a graph fault: the simulator and the
behaviors always publish them) is given up for that tick with a warning and a counter (a lower
layer is then not waited for until it answers again), so the node never goes silent.
Free-running: a timer steps with the latest scan if it is at most ``sonar_max_age`` s old (else
without sonar), guidance is applied as it arrives, and the wish is the highest active lower-layer
command not older than ``wanted_timeout`` s.

Scans, as REP-117: +inf = no return; NaN = no return (an erroneous beam, counted); -inf = an object
closer than range_min (given to the core at range_min, counted); a negative finite range = invalid
beam, ignored (counted). A scan whose geometry is unusable — non-finite angles or range_max,
angle_increment <= 0, range_max <= 0, a ranges length that does not match angle_min..angle_max
(more than one beam off), no beams — is rejected: throttled warning, counted in /diagnostics, and
in lockstep the tick is stepped without sonar. Never a traceback.
"""

from __future__ import annotations

import math
import sys
import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan

from cpt_behaviors.core.avoid_obstacle import AvoidObstacle, AvoidObstacleParams, SonarScan, lower_wish
from cpt_behaviors.core.types import BEHAVIOR_NAMES, Command, Sensing
from cpt_behaviors.core.wire import from_ns
from cpt_behaviors.nodes.behavior_node import BehaviorNode
from cpt_behaviors.nodes.common import RELIABLE, _descriptor, command_msg, msg_ns, run_node
from cpt_interfaces.msg import GuidanceCommand

RANGES = {"safety_distance": (0.0, 1e4), "release_distance": (0.0, 1e4), "clearance": (0.0, 1e3),
          "heading_step": (1e-4, math.pi), "contact_memory": (0.0, 1e6), "max_contacts": (1, 10**7),
          "stuck_window": (1e-3, 1e6), "progress_ratio": (0.0, 1.0), "min_expected_speed": (0.0, 100.0),
          "escape_duration": (0.0, 1e6), "escape_speed": (0.0, 20.0), "soft_radius": (0.0, 1e4),
          "max_soft": (0, 10**6), "track_memory": (0.0, 1e6)}

SONAR_TOPIC = "/sonar/ranges"
GUIDANCE_TOPIC = "/cpt/guidance"


def scan_from_msg(msg: LaserScan) -> tuple[SonarScan | None, str | None, dict[str, int]]:
    """LaserScan → (SonarScan or None, why it was rejected, per-kind counts of odd beams)."""
    a0, a1, inc, rmin, rmax = msg.angle_min, msg.angle_max, msg.angle_increment, msg.range_min, msg.range_max
    if not all(math.isfinite(v) for v in (a0, a1, inc, rmax)):
        return None, "non-finite angle_min/angle_max/angle_increment/range_max", {}
    if inc <= 0.0:
        return None, f"angle_increment {inc:g} <= 0", {}
    if rmax <= 0.0:
        return None, f"range_max {rmax:g} <= 0", {}
    n = len(msg.ranges)
    expected = (a1 - a0) / inc + 1.0
    if n == 0 or abs(n - expected) > 1.0 + 1e-6:
        return None, f"{n} ranges for {expected:.0f} beams (angle_min..angle_max)", {}
    rmin = rmin if math.isfinite(rmin) and 0.0 <= rmin <= rmax else 0.0
    odd = {"NaN (no return)": 0, "-inf (too close, as range_min)": 0, "negative (ignored)": 0}
    ranges = []
    for r in msg.ranges:
        r = float(r)
        if math.isnan(r):
            odd["NaN (no return)"] += 1
        elif r == -math.inf:
            odd["-inf (too close, as range_min)"] += 1
            r = rmin
        elif r < 0.0:
            odd["negative (ignored)"] += 1
            r = math.nan
        ranges.append(r)
    return SonarScan(float(a0), float(inc), tuple(ranges), float(rmax)), None, {k: v for k, v in odd.items() if v}


class AvoidObstacleNode(BehaviorNode):
    def __init__(self):
        super().__init__("avoid_obstacle", AvoidObstacle, AvoidObstacleParams(), RANGES)
        p = self.declare_parameter
        self.wait = float(p("lockstep_wait", 1.0, _descriptor(
            "lockstep_wait", 1.0, "Lockstep: wall s to wait for the tick's scan and the previous tick's guidance "
            "before stepping without them (keep below the arbiter's lockstep_guard).", (0.0, 1e6))).value)
        self.sonar_max_age = float(p("sonar_max_age", 1.0, _descriptor(
            "sonar_max_age", 1.0, "Timer mode: a scan older than this (s) is not used.", (0.0, 1e6))).value)
        lower = [n for n in p("lower_layers", [n for n in BEHAVIOR_NAMES if n != "avoid_obstacle"],
                              ParameterDescriptor(description="Layers below Avoid-Obstacle, low -> high priority "
                                                  "(/cpt/cmd/<name>): their highest active command is the wish; "
                                                  "[''] = take the wish from /cpt/guidance.")).value if n]
        self.wanted_timeout = float(p("wanted_timeout", 0.5, _descriptor(
            "wanted_timeout", 0.5, "Timer mode: a lower-layer command older than this (s) is not a wish.",
            (0.0, 1e6))).value)
        reliable = bool(self.get_parameter("reliable_sensors").value) or self.lockstep
        self.create_subscription(LaserScan, SONAR_TOPIC, self.on_scan, RELIABLE if reliable else qos_profile_sensor_data)
        self.create_subscription(GuidanceCommand, GUIDANCE_TOPIC, self.on_guidance, RELIABLE)
        self.scans: dict[int, SonarScan | None] = {}  # lockstep: the scan of each tick (None = rejected)
        self.latest_scan: tuple[int, SonarScan] | None = None  # timer mode
        self.last_scan_ns = -1
        self.guidance_ns = -1  # stamp of the last guidance applied
        self.prev_tick_ns: int | None = None  # the tick before the pending one
        self.seen_tick_ns: int | None = None
        self.pending: tuple[Sensing, int, float] | None = None  # sensing, stamp, wall time it completed
        self.stepped_ns = -1
        # the lower layers' wish (no lower layers configured: the wish comes from /cpt/guidance)
        self.lower = lower
        self.use_wish = bool(lower)
        self.lower_cmds: dict[int, dict[str, Command]] = {}  # lockstep: per tick
        self.latest_lower: dict[str, tuple[int, Command]] = {}  # timer mode
        self.silent: set[str] = set()
        self.wanted_ns = -1  # the tick whose wish was applied
        for name in self.lower:
            self.create_subscription(GuidanceCommand, f"/cpt/cmd/{name}", lambda m, n=name: self.on_lower(n, m),
                                     RELIABLE)
        if self.lockstep:
            self.create_timer(0.05, self.check_wait, clock=Clock())

    # -- inputs -----------------------------------------------------------------------------------
    def _reject(self, topic: str, why: str) -> None:
        self.diag.count(f"rejected {topic}: {why}")
        self.get_logger().warning(f"rejected {topic} message: {why}", throttle_duration_sec=2.0)

    def on_scan(self, msg: LaserScan) -> None:
        ns = msg_ns(msg)
        if ns < self.last_scan_ns or (ns == self.last_scan_ns and not self.lockstep):
            return self._reject(SONAR_TOPIC, f"stamp went backwards ({from_ns(ns):.3f} s < "
                                             f"{from_ns(self.last_scan_ns):.3f} s)")
        repeat = ns == self.last_scan_ns
        self.last_scan_ns = ns
        if repeat:
            return None  # a re-published tick: the first copy counts
        scan, why, odd = scan_from_msg(msg)
        for kind, n in odd.items():
            self.diag.count(f"scan beams {kind}", n)
        if why is not None:
            self._reject(SONAR_TOPIC, why)
        if not self.lockstep:
            if scan is not None:
                self.latest_scan = (ns, scan)
            return None
        if ns <= self.stepped_ns:
            self.diag.count("late scans (tick already stepped)")
            return None
        self.scans[ns] = scan
        for k in [k for k in self.scans if k < ns - 10**10]:  # bounded: nothing older than 10 s
            del self.scans[k]
        self.try_step()
        return None

    def on_guidance(self, msg: GuidanceCommand) -> None:
        ns = msg_ns(msg)
        if ns <= self.guidance_ns:
            return  # the same guidance again (a re-sent tick), or an old one
        if not (math.isfinite(msg.heading) and math.isfinite(msg.speed) and msg.speed >= 0.0):
            return self._reject(GUIDANCE_TOPIC, "non-finite or negative command")
        self.guidance_ns = ns
        self.core.notify_command(Command(msg.behavior, bool(msg.active), float(msg.heading), float(msg.speed)))
        if self.lockstep:
            self.try_step()
        return None

    def on_lower(self, name: str, msg: GuidanceCommand) -> None:
        if not self.use_wish:
            return
        ns = msg_ns(msg)
        cmd = Command(name, bool(msg.active), float(msg.heading), float(msg.speed))
        if cmd.active and not (math.isfinite(cmd.heading) and math.isfinite(cmd.speed)):
            cmd = Command(name, False)  # as the arbiter: a non-finite command counts as inactive
        if not self.lockstep:
            self.latest_lower[name] = (ns, cmd)
            return
        if ns <= self.wanted_ns:
            return  # a repeat, or a tick whose wish was already applied
        self.lower_cmds.setdefault(ns, {})[name] = cmd
        if name in self.silent:
            self.silent.discard(name)
            self.get_logger().info(f"lower layer {name} answers again")
        self.apply_wanted()
        self.try_step()

    def apply_wanted(self, force: bool = False) -> None:
        """Lockstep: once the tick last stepped has all lower-layer answers, that is the wish."""
        ns = self.stepped_ns
        if not self.use_wish or ns < 0 or self.wanted_ns >= ns:
            return
        got = self.lower_cmds.get(ns, {})
        missing = [n for n in self.lower if n not in got and n not in self.silent]
        if missing and not force:
            return
        self.core.notify_wanted(lower_wish(got.values(), self.lower))
        self.wanted_ns = ns
        for k in [k for k in self.lower_cmds if k <= ns]:
            del self.lower_cmds[k]

    # -- ticks ------------------------------------------------------------------------------------
    def on_tick(self, s: Sensing, stamp_ns: int) -> None:
        if not self.lockstep:
            scan = None
            if self.latest_scan is not None and (stamp_ns - self.latest_scan[0]) * 1e-9 <= self.sonar_max_age:
                scan = self.latest_scan[1]
            else:
                self.diag.count("ticks without a fresh scan")
            if self.use_wish:
                fresh = [c for ns, c in self.latest_lower.values() if (stamp_ns - ns) * 1e-9 <= self.wanted_timeout]
                self.core.notify_wanted(lower_wish(fresh, self.lower))
            return self.step(s, stamp_ns, scan)
        if self.pending is not None:  # a newer tick before the last one completed: step that one now
            self.diag.count("ticks stepped incomplete")
            self.step(self.pending[0], self.pending[1], self.scans.get(self.pending[1]))
        self.prev_tick_ns, self.seen_tick_ns = self.seen_tick_ns, stamp_ns
        self.pending = (s, stamp_ns, time.monotonic())
        self.try_step()
        return None

    def _ready(self) -> tuple[bool, bool, bool]:
        _, ns, _ = self.pending
        prev = self.prev_tick_ns
        have_scan = ns in self.scans
        have_guidance = prev is None or self.guidance_ns >= prev
        have_wish = not self.use_wish or prev is None or self.wanted_ns >= prev
        return have_scan, have_guidance, have_wish

    def try_step(self) -> None:
        if self.pending is None:
            return
        if all(self._ready()):
            s, ns, _ = self.pending
            self.step(s, ns, self.scans.get(ns))

    def check_wait(self) -> None:
        """Lockstep guard: never stay silent because the scan or the guidance did not come."""
        if self.pending is None or time.monotonic() - self.pending[2] < self.wait:
            return
        have_scan, have_guidance, have_wish = self._ready()
        s, ns, _ = self.pending
        missing = ([] if have_scan else [f"the scan on {SONAR_TOPIC}"]) + (
            [] if have_guidance else [f"the previous tick's {GUIDANCE_TOPIC}"])
        if not have_wish:
            got = self.lower_cmds.get(self.stepped_ns, {})
            quiet = [n for n in self.lower if n not in got and n not in self.silent]
            self.silent.update(quiet)
            self.diag.count("lower layers masked as silent", len(quiet))
            missing.append(f"the previous tick's command from {', '.join(quiet)} (not waited for until it answers)")
            self.apply_wanted(force=True)
        self.diag.count("ticks stepped incomplete")
        self.get_logger().warning(f"t={from_ns(ns):.2f} s: no {' or '.join(missing)} within {self.wait:g} s; "
                                  "stepping without", throttle_duration_sec=5.0)
        self.step(s, ns, self.scans.get(ns))

    def step(self, s: Sensing, stamp_ns: int, scan: SonarScan | None) -> None:
        self.pending = None
        self.stepped_ns = max(self.stepped_ns, stamp_ns)
        for k in [k for k in self.scans if k <= stamp_ns]:
            del self.scans[k]
        cmd = self.core.step(s, scan)
        self.diag.count("active ticks" if cmd.active else "inactive ticks")
        self.diag.count("ticks with sonar" if scan is not None else "ticks without sonar")
        self.diag.values["phase"] = self.core.phase
        self.diag.values["stuck events"] = str(self.core.stuck_events)
        self.last_cmd = command_msg(cmd, stamp_ns)
        self.cmd_pub.publish(self.last_cmd)
        if self.lockstep:
            self.apply_wanted()  # the lower layers' answers to this tick may all be in already


def main(args=None) -> int:
    return run_node(AvoidObstacleNode, args)


if __name__ == "__main__":
    sys.exit(main())
