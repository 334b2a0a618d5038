"""cpt_sim_node: the simulated world as a node — it owns time.

The world side of each tick is ``cpt_sim.core.pipeline.SimMission``, the object the in-process
runner uses. Publishes clock, nav/odom (map -> base_link), sensors/current (water velocity, map
frame), sensors/fluorometer (cpt_interfaces/Concentration) every control tick, stamped with the
tick; follows cpt/guidance. Scoring takes the declaration, the completion, the LCDPs and an abort from
their topics (by their stamps) and the mission JSON goes out on sim/mission_result
(std_msgs/String, transient_local) when the mission ends. All topic names are relative.

lockstep (default in simulation): after publishing tick k the world does not advance until the
guidance for tick k has arrived; ``lockstep_guard`` wall seconds without it is a clear error
naming the silent arbiter — once the arbiter is gone (DDS liveliness, ``cpt_ros.qos.COMMANDS``);
an arbiter that is alive and behind (a loaded machine) is waited for up to ``lockstep_alive_wait`` s. Free-running: the world advances at ``realtime_factor`` x wall time
and follows the latest guidance (stop if it is older than ``guidance_timeout`` s).
The clock starts with the plume spin-up, so mission time 0 is ROS time ``spin_up_s``.

Obstacles (``obstacles_yaml``: the scenario's ``obstacles:`` list as YAML/JSON text, since ROS
parameters cannot hold nested lists; "" or "[]" = none): built as the in-process runner builds them
(``SimMission``: rocks block, kelp slows and traps, on the obstacles' own rng stream), every
tick publishes sonar/ranges (sensor_msgs/LaserScan, frame base_link, stamp = the tick, the
``sonar.*`` geometry, ranges from the *true* pose; +inf = no return) and the mission JSON counts
``collisions``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time

from geometry_msgs.msg import PointStamped, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Empty, Header, String, UInt32

from cpt_interfaces.msg import Concentration, GuidanceCommand, Lcdp
from cpt_ros import codec, topics
from cpt_ros.diagnostics import Diagnostics
from cpt_ros.liveliness import Liveliness
from cpt_ros.lockstep import SIM_ALIVE_WAIT_S
from cpt_ros.node import run_node, running
from cpt_ros.params import declare_dataclass, freeze_parameters
from cpt_ros.qos import COMMANDS, EVENTS, LATCHED, RELIABLE, TICKS
from cpt_ros.wire import from_ns, ns_to_stamp
from cpt_sim.core.obstacles import obstacles_from_yaml
from cpt_sim.core.pipeline import SimMission, SimParams, WorldTick


class SimNode(Node):
    def __init__(self):
        super().__init__("cpt_sim")
        p = self.declare_parameter
        params = declare_dataclass(self, SimParams(), "", skip=("obstacles",))
        self.lockstep = bool(p("lockstep", True, ParameterDescriptor(
            description="Wait for the guidance of each tick before advancing (deterministic).")).value)
        self.rtf = float(p("realtime_factor", 1.0, ParameterDescriptor(
            description="Free-running: simulated seconds per wall second (0 = as fast as possible).")).value)
        self.guard = float(p("lockstep_guard", 10.0, ParameterDescriptor(
            description="Lockstep: wall seconds to wait for cpt/guidance before giving up.")).value)
        self.alive_wait = float(p("lockstep_alive_wait", SIM_ALIVE_WAIT_S, ParameterDescriptor(
            description="Lockstep: wall seconds to wait for cpt/guidance while the arbiter is alive (behind, "
                        "not gone); longer than the layers' and the arbiter's own wait.")).value)
        self.guidance_timeout = float(p("guidance_timeout", 1.0, ParameterDescriptor(
            description="Free-running: guidance older than this (s, sim time) means stop.")).value)
        self.autostart = bool(p("autostart", True, ParameterDescriptor(
            description="Start at once; false: wait for a message on sim/start (the launcher sends it).")).value)
        obstacles_text = str(p("obstacles_yaml", "", ParameterDescriptor(
            description="The scenario's obstacles: list as YAML/JSON text (kind rock|kelp, center+radius or "
                        "vertices, kelp options); '' = none.")).value)
        freeze_parameters(self)
        try:
            self.sim = SimMission(dataclasses.replace(params, obstacles=_parse_obstacles(obstacles_text)))
        except ValueError as exc:
            raise SystemExit(f"cpt_sim: invalid parameters: {exc}") from None
        self.p = self.sim.p
        self.period = self.sim.period
        self.diag = Diagnostics(self)
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, TICKS)
        self.odom_pub = self.create_publisher(Odometry, topics.ODOM, TICKS)
        self.cur_pub = self.create_publisher(TwistStamped, topics.CURRENT, TICKS)
        self.conc_pub = self.create_publisher(Concentration, topics.FLUOROMETER, TICKS)
        self.result_pub = self.create_publisher(String, topics.MISSION_RESULT, LATCHED)
        self.sonar_pub = self.create_publisher(LaserScan, topics.SONAR, TICKS) if self.sim.field else None
        if self.p.camera.enabled:
            from sensor_msgs.msg import CameraInfo, Image

            from cpt_interfaces.msg import SourceVerification

            self.image_pub = self.create_publisher(Image, topics.CAMERA_IMAGE, RELIABLE)
            self.info_pub = self.create_publisher(CameraInfo, topics.CAMERA_INFO, RELIABLE)
            self.create_subscription(SourceVerification, topics.VERIFICATION,
                                     lambda m: self.sim.verify(bool(m.verified)), RELIABLE)
        self.guidance: GuidanceCommand | None = None
        self.tick_ns = -1  # the newest tick published
        self.started = self.autostart
        self.live = Liveliness()
        self.live.subscribe(self, "arbiter", GuidanceCommand, topics.GUIDANCE, self.on_guidance,
                            COMMANDS if self.lockstep else RELIABLE)
        self.create_subscription(PointStamped, topics.DECLARED_SOURCE, self.on_declared, LATCHED)
        self.create_subscription(Header, topics.MISSION_COMPLETE, self.on_complete, LATCHED)
        self.create_subscription(Lcdp, topics.LCDP, self.on_lcdp, EVENTS)
        self.create_subscription(Empty, topics.SIM_START, self.on_start, LATCHED)
        self.create_subscription(String, topics.ABORT, lambda m: self.sim.abort(m.data), LATCHED)
        self.degraded = 0  # lockstep: ticks the arbiter stepped with masked inputs
        self.create_subscription(UInt32, topics.DEGRADED_TICKS, lambda m: setattr(self, "degraded", int(m.data)),
                                 LATCHED)
        self.variance = self.p.world.sensors.fluorometer_noise_std ** 2

    # -- inputs -----------------------------------------------------------------------------------
    def on_guidance(self, msg: GuidanceCommand) -> None:
        self.live.heard("arbiter")
        if not (math.isfinite(msg.heading) and math.isfinite(msg.speed) and msg.speed >= 0.0):
            self.diag.count(f"rejected {topics.GUIDANCE}: non-finite or negative")
            self.get_logger().warning("rejected a non-finite/negative guidance command", throttle_duration_sec=2.0)
        elif codec.msg_ns(msg) > self.tick_ns:
            # the simulator is the clock: guidance for a tick it has not published would let the world
            # advance without waiting (lockstep) and follow it forever; never adopted
            self.diag.count(f"rejected {topics.GUIDANCE}: stamped ahead of the simulator's clock")
            self.get_logger().warning("rejected a guidance command stamped ahead of the simulator's clock",
                                      throttle_duration_sec=2.0)
        else:
            self.guidance = msg

    def on_declared(self, msg: PointStamped) -> None:
        ns, x, y = codec.point_from_msg(msg)
        self.sim.declare(from_ns(ns), x, y)

    def on_complete(self, msg: Header) -> None:
        self.sim.complete(from_ns(codec.time_ns(msg.stamp)))

    def on_lcdp(self, msg: Lcdp) -> None:
        emitted, lc = codec.lcdp_from_msg(msg)
        self.sim.lcdp(from_ns(emitted), lc.x, lc.y)

    def on_start(self, _msg: Empty) -> None:
        self.started = True

    # -- outputs ----------------------------------------------------------------------------------
    def publish_tick(self, tick: WorldTick) -> None:
        r, ns = tick.readings, tick.ns
        self.tick_ns = ns
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = ns_to_stamp(ns)
        self.clock_pub.publish(clock)
        self.odom_pub.publish(codec.odom_to_msg(ns, r.x, r.y, r.yaw, r.vx, r.vy))
        self.cur_pub.publish(codec.current_to_msg(ns, r.flow_u, r.flow_v))
        self.conc_pub.publish(codec.concentration_to_msg(r.concentration, self.variance, ns))
        if self.sonar_pub is not None:
            sp = self.p.sonar
            self.sonar_pub.publish(codec.scan_to_msg(ns, sp.angle_min, sp.angle_increment, tick.ranges.tolist(),
                                                     sp.range_min, sp.range_max, self.period))

    def publish_picture(self, tick: WorldTick) -> None:
        """The Source-Verification picture of this tick as image + camera_info."""
        from cpt_ros.images import camera_msgs
        from cpt_sim.core.camera import CameraParams, camera_info

        image, info = camera_msgs(tick.picture.image, camera_info(CameraParams()), tick.ns, "camera")
        self.info_pub.publish(info)
        self.image_pub.publish(image)
        self.get_logger().info(f"camera fired at t={tick.t:.1f} s")

    # -- the loop ---------------------------------------------------------------------------------
    def run(self, executor) -> dict:
        t_wall = time.monotonic()
        self.sim.spin_up()
        self.get_logger().info(f"spin-up of {self.sim.t0:.0f} s done in {time.monotonic() - t_wall:.2f} s; "
                               f"{'lockstep' if self.lockstep else f'free-running x{self.rtf:g}'}")
        guidance_topic = self.resolve_topic_name(topics.GUIDANCE)
        # a tick published before its readers matched would be lost: under cpt launch every endpoint of
        # the graph is matched before sim/start (``cpt_ros.matched``); the simulator checks its own too
        report = getattr(self, "ready_report", None)
        while running() and (not self.started or (report is not None and not report.ready)
                              or self.count_publishers(guidance_topic) < (1 if self.lockstep else 0)):
            executor.spin_once(timeout_sec=0.05)
        wall0, sim0 = time.monotonic(), self.sim.world.t
        self.get_logger().info("mission started")
        error = None
        while running():
            tick = self.sim.sense()
            if tick.picture is not None:
                self.publish_picture(tick)
            self.publish_tick(tick)
            self.diag.count("ticks")
            ns, t = tick.ns, tick.t
            if self.lockstep:
                began = time.monotonic()
                deadline, behind = began + self.guard, began + self.guard
                resend = began + 1.0
                while (self.guidance is None or codec.msg_ns(self.guidance) < ns) and running():
                    if time.monotonic() > resend:
                        # idempotent re-delivery: nodes answer a repeated tick by repeating their answer
                        self.diag.count("ticks re-published")
                        self.publish_tick(tick)
                        resend = time.monotonic() + 1.0
                    now = time.monotonic()
                    if now > deadline and self.live.alive("arbiter") and now - began < self.alive_wait:
                        if now > behind:  # alive and behind: wait, and say so every guard period
                            self.diag.count("lockstep waits for a live arbiter")
                            self.get_logger().warning(f"t={t:.2f} s: waiting {now - began:.0f} s for cpt/guidance "
                                                      f"(the arbiter is alive, behind; up to {self.alive_wait:g} s)")
                            behind = now + self.guard
                    elif now > deadline:
                        error = (f"no cpt/guidance for t={t:.2f} s within {now - began:.0f} s: "
                                 "cpt_arbiter (or the behaviors it waits for) is silent")
                        break
                    executor.spin_once(timeout_sec=0.5)
                if error:
                    break
            else:
                if self.rtf > 0:
                    ahead = (self.sim.world.t - sim0) / self.rtf - (time.monotonic() - wall0)
                    end = time.monotonic() + max(0.0, ahead)
                    while running():  # a slow factor's long wait still notices a stop
                        executor.spin_once(timeout_sec=max(0.0, min(0.2, end - time.monotonic())))
                        if time.monotonic() >= end:
                            break
                else:
                    executor.spin_once(timeout_sec=0.0)
            if self.sim.finished(t) and not self._settle(executor, t):
                break
            g = self.guidance
            if g is None or (not self.lockstep and t - from_ns(codec.msg_ns(g)) > self.guidance_timeout):
                heading, speed, behavior = tick.truth.yaw, 0.0, None
            else:
                heading, speed, behavior = g.heading, g.speed, g.behavior
            m = self.sim.advance(heading, speed, behavior)
            if m is not None and m.collided:
                self.diag.count("collisions")
                self.get_logger().warning(f"collision with a rock at ({m.x:.1f}, {m.y:.1f})")
        out = self.sim.result(error)
        if self.lockstep and self.degraded:
            out["degraded_ticks"] = self.degraded  # not the runner's mission: the launcher exits 1
        self.result_pub.publish(String(data=json.dumps(out)))
        (self.get_logger().error if error else self.get_logger().info)(
            f"mission ended: {out['outcome']}" + (f" ({error})" if error else ""))
        return out

    def _settle(self, executor, t: float) -> bool:
        """The result looks final at t: let in-flight declarations/LCDPs land; True if it changed."""
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        return not self.sim.finished(t)


def _parse_obstacles(text: str):
    """``obstacles_yaml`` -> Obstacles; a one-line exit on bad input (as a scenario's ``obstacles:``)."""
    try:
        return obstacles_from_yaml(text)
    except ValueError as exc:
        raise SystemExit(f"cpt_sim: obstacles_yaml: {exc}") from None


def _run(node: SimNode, executor) -> int:
    out = node.run(executor)
    node.exit_code = 1 if out.get("error") else 0  # what the process exits with when it is stopped
    while running():  # keep the latched result and diagnostics available until shut down
        executor.spin_once(timeout_sec=0.1)
    return node.exit_code


def main(args=None) -> int:
    return run_node(SimNode, args, body=_run)


if __name__ == "__main__":
    sys.exit(main())
