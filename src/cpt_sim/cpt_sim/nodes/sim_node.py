"""cpt_sim_node: the simulated world as a node — it owns time.

Publishes /clock, /nav/odom (map -> base_link), /sensors/current (water velocity, map frame),
/sensors/fluorometer (cpt_interfaces/Concentration) every control tick, stamped with the tick;
follows /cpt/guidance. Scores the mission from its truth with the same Scorer as the in-process
runner (declaration and completion by their stamps) and publishes the mission JSON on
/sim/mission_result (std_msgs/String, transient_local) when it ends.

lockstep (default in simulation): after publishing tick k the world does not advance until the
guidance for tick k has arrived; ``lockstep_guard`` wall seconds without it is a clear error
naming the silent arbiter. Free-running: the world advances at ``realtime_factor`` x wall time
and follows the latest guidance (stop if it is older than ``guidance_timeout`` s).
The clock starts with the plume spin-up, so mission time 0 is ROS time ``spin_up_s``.

Obstacles (``obstacles_yaml``: the scenario's ``obstacles:`` list as YAML/JSON text, since ROS
parameters cannot hold nested lists; "" or "[]" = none): built as the in-process runner builds them
(``ObstacleField`` with its own stream ``default_rng([seed, 8])``), the move of each tick is corrected
after the advance exactly as ``Mission.apply_obstacles`` (rocks block, kelp slows and traps), every
tick publishes /sonar/ranges (sensor_msgs/LaserScan, frame base_link, stamp = the tick, the
``sonar.*`` geometry, ranges from the *true* pose; +inf = no return) and the mission JSON counts
``collisions``.
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np
import rclpy
import yaml
from geometry_msgs.msg import PointStamped, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Empty, Header, String

from cpt_behaviors.core.wire import from_ns, ns_to_stamp, quaternion_from_yaw, stamp_to_ns, to_ns
from cpt_behaviors.nodes.common import (
    LATCHED,
    RELIABLE,
    Diagnostics,
    declare_dataclass,
    freeze_parameters,
    msg_ns,
    run_node,
)
from cpt_interfaces.msg import Concentration, GuidanceCommand, Lcdp
from cpt_sim.core.obstacles import ObstacleField, SonarParams, parse_obstacles, sonar_scan
from cpt_sim.core.params import WorldParams
from cpt_sim.core.scoring import Scorer, ScoringParams
from cpt_sim.core.verification import CameraTrigger, CameraTriggerParams, take_picture
from cpt_sim.core.world import World


class SimNode(Node):
    def __init__(self):
        super().__init__("cpt_sim")
        p = self.declare_parameter
        self.wp = declare_dataclass(self, WorldParams(), "world.")
        self.seed = int(p("seed", 1, ParameterDescriptor(description="Random seed of the world (numpy Generator).")).value)
        self.period = float(p("control_period", 0.1, ParameterDescriptor(
            description="Control period, s: sensors are published and guidance applied once per period.")).value)
        self.lockstep = bool(p("lockstep", True, ParameterDescriptor(
            description="Wait for the guidance of each tick before advancing (deterministic).")).value)
        self.rtf = float(p("realtime_factor", 1.0, ParameterDescriptor(
            description="Free-running: simulated seconds per wall second (0 = as fast as possible).")).value)
        self.guard = float(p("lockstep_guard", 10.0, ParameterDescriptor(
            description="Lockstep: wall seconds to wait for /cpt/guidance before giving up.")).value)
        self.guidance_timeout = float(p("guidance_timeout", 1.0, ParameterDescriptor(
            description="Free-running: guidance older than this (s, sim time) means stop.")).value)
        self.autostart = bool(p("autostart", True, ParameterDescriptor(
            description="Start at once; false: wait for a message on /sim/start (the launcher sends it).")).value)
        self.success_radius = float(p("success_radius", 10.0, ParameterDescriptor(
            description="Scoring: success if declared within this distance of the true source, m.")).value)
        self.t_max = float(p("t_max", 1000.0, ParameterDescriptor(
            description="Scoring: T_max, s; no declaration by then = over_time.")).value)
        self.wait_subscribers = int(p("wait_subscribers", 0, ParameterDescriptor(
            description="Before the first tick, wait until /nav/odom has this many matched subscriptions "
                        "(lockstep: a tick published before its readers match would be lost).")).value)
        self.camera = CameraTrigger(declare_dataclass(self, CameraTriggerParams(), "camera."))
        obstacles_text = str(p("obstacles_yaml", "", ParameterDescriptor(
            description="The scenario's obstacles: list as YAML/JSON text (kind rock|kelp, center+radius or "
                        "vertices, kelp options); '' = none.")).value)
        self.sonar = declare_dataclass(self, SonarParams(), "sonar.")
        freeze_parameters(self)
        self.obstacles = _parse_obstacles(obstacles_text)
        if self.seed < 0 or not (self.period > 0 and math.isfinite(self.period)):
            raise SystemExit(f"cpt_sim: invalid seed {self.seed} or control_period {self.period}")
        self.world = World(self.wp, np.random.default_rng(self.seed))
        # as the runner: its own stream, so obstacles never change the plume of the same seed
        self.field = ObstacleField(self.obstacles, np.random.default_rng([self.seed, 8])) if self.obstacles else None
        self.t0 = self.wp.spin_up_s
        self.scorer = Scorer(ScoringParams(source=self.wp.plume.source, success_radius=self.success_radius,
                                           t_max=self.t_max, t_hard=2.0 * self.t_max, flow_mean=self.wp.flow.mean),
                             t0=self.t0)
        self.diag = Diagnostics(self)
        self.clock_pub = self.create_publisher(Clock, "/clock", RELIABLE)
        self.odom_pub = self.create_publisher(Odometry, "/nav/odom", RELIABLE)
        self.cur_pub = self.create_publisher(TwistStamped, "/sensors/current", RELIABLE)
        self.conc_pub = self.create_publisher(Concentration, "/sensors/fluorometer", RELIABLE)
        self.result_pub = self.create_publisher(String, "/sim/mission_result", LATCHED)
        self.sonar_pub = self.create_publisher(LaserScan, "/sonar/ranges", RELIABLE) if self.field else None
        self.verified: bool | None = None
        if self.camera.p.enabled:
            from sensor_msgs.msg import CameraInfo, Image

            from cpt_interfaces.msg import SourceVerification

            self.image_pub = self.create_publisher(Image, "/camera/image_raw", RELIABLE)
            self.info_pub = self.create_publisher(CameraInfo, "/camera/camera_info", RELIABLE)
            self.create_subscription(SourceVerification, "/cpt/verification",
                                     lambda m: setattr(self, "verified", bool(m.verified)), RELIABLE)
        self.guidance: GuidanceCommand | None = None
        self.started = self.autostart
        self.lcdp_emitted: list[int] = []
        self.create_subscription(GuidanceCommand, "/cpt/guidance", self.on_guidance, RELIABLE)
        self.create_subscription(PointStamped, "/cpt/declared_source", self.on_declared, LATCHED)
        self.create_subscription(Header, "/cpt/mission_complete", self.on_complete, LATCHED)
        self.create_subscription(Lcdp, "/cpt/lcdp", self.on_lcdp, RELIABLE)
        self.create_subscription(Empty, "/sim/start", self.on_start, LATCHED)
        self.variance = self.wp.sensors.fluorometer_noise_std ** 2

    # -- inputs -----------------------------------------------------------------------------------
    def on_guidance(self, msg: GuidanceCommand) -> None:
        if math.isfinite(msg.heading) and math.isfinite(msg.speed) and msg.speed >= 0.0:
            self.guidance = msg
        else:
            self.diag.count("rejected /cpt/guidance: non-finite or negative")
            self.get_logger().warning("rejected a non-finite/negative guidance command", throttle_duration_sec=2.0)

    def on_declared(self, msg: PointStamped) -> None:
        if math.isfinite(msg.point.x) and math.isfinite(msg.point.y):
            self.scorer.declare(from_ns(msg_ns(msg)), msg.point.x, msg.point.y)

    def on_complete(self, msg: Header) -> None:
        self.scorer.complete(from_ns(stamp_to_ns(msg.stamp.sec, msg.stamp.nanosec)))

    def on_lcdp(self, msg: Lcdp) -> None:
        self.lcdp_emitted.append(stamp_to_ns(msg.emitted.sec, msg.emitted.nanosec) or msg_ns(msg))

    def on_start(self, _msg: Empty) -> None:
        self.started = True

    # -- outputs ----------------------------------------------------------------------------------
    def publish_tick(self, ns: int) -> None:
        r = self.world.readings()
        sec, nsec = ns_to_stamp(ns)
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = sec, nsec
        self.clock_pub.publish(clock)
        odom = Odometry()
        odom.header.stamp.sec, odom.header.stamp.nanosec = sec, nsec
        odom.header.frame_id, odom.child_frame_id = "map", "base_link"
        pos, q = odom.pose.pose.position, odom.pose.pose.orientation
        pos.x, pos.y = r.x, r.y
        q.x, q.y, q.z, q.w = quaternion_from_yaw(r.yaw)
        c, s = math.cos(r.yaw), math.sin(r.yaw)
        odom.twist.twist.linear.x = c * r.vx + s * r.vy  # REP-105: twist in the child frame
        odom.twist.twist.linear.y = -s * r.vx + c * r.vy
        self.odom_pub.publish(odom)
        cur = TwistStamped()
        cur.header.stamp.sec, cur.header.stamp.nanosec = sec, nsec
        cur.header.frame_id = "map"
        cur.twist.linear.x, cur.twist.linear.y = r.flow_u, r.flow_v
        self.cur_pub.publish(cur)
        conc = Concentration(concentration=r.concentration, variance=self.variance)
        conc.header.stamp.sec, conc.header.stamp.nanosec = sec, nsec
        conc.header.frame_id = "base_link"
        self.conc_pub.publish(conc)
        if self.sonar_pub is not None:
            self.sonar_pub.publish(self.scan_msg(sec, nsec))

    def scan_msg(self, sec: int, nsec: int) -> LaserScan:
        """The sonar at the true pose of this tick (as the runner's ``sonar_scan`` call)."""
        p = self.sonar
        st = self.world.vehicle_state()
        ranges = sonar_scan(self.obstacles, st.x, st.y, st.yaw, p)
        msg = LaserScan()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        msg.header.frame_id = "base_link"
        msg.angle_min = float(p.angle_min)
        msg.angle_increment = float(p.angle_increment)
        msg.angle_max = float(p.angle_min + (ranges.size - 1) * p.angle_increment)  # the last beam
        msg.scan_time = float(self.period)
        msg.range_min, msg.range_max = float(p.range_min), float(p.range_max)
        msg.ranges = ranges.tolist()  # float32 on the wire
        return msg

    def publish_picture(self, ns: int) -> None:
        """The Source-Verification picture: rendered now, published as image + camera_info."""
        from cpt_sim.core.camera import CameraParams, camera_info
        from cpt_vision.nodes.image_msgs import camera_msgs

        frame = take_picture(self.world, self.camera.p, self.seed)
        image, info = camera_msgs(frame.image, camera_info(CameraParams()), ns, "camera")
        self.info_pub.publish(info)
        self.image_pub.publish(image)
        self.get_logger().info(f"camera fired at t={from_ns(ns):.1f} s")

    def result(self, error: str | None = None) -> dict:
        d = self.scorer.declaration
        limit = to_ns(d[0]) if d is not None else None
        n = sum(1 for e in self.lcdp_emitted if limit is None or e <= limit)
        out = self.scorer.result(n, self.seed)
        out["verified"] = self.verified
        out["collisions"] = self.field.collisions if self.field is not None else 0
        if error:
            out["error"] = error
        return out

    # -- the loop ---------------------------------------------------------------------------------
    def run(self, executor) -> dict:
        t_wall = time.monotonic()
        self.world.spin_up()
        self.get_logger().info(f"spin-up of {self.t0:.0f} s done in {time.monotonic() - t_wall:.2f} s; "
                               f"{'lockstep' if self.lockstep else f'free-running x{self.rtf:g}'}")
        while rclpy.ok() and (not self.started or self.odom_pub.get_subscription_count() < self.wait_subscribers
                              or self.count_publishers("/cpt/guidance") < (1 if self.lockstep else 0)):
            executor.spin_once(timeout_sec=0.05)
        wall0, sim0 = time.monotonic(), self.world.t
        self.get_logger().info("mission started")
        error = None
        while rclpy.ok():
            ns = to_ns(self.t0 + self.world.t)
            t = from_ns(ns)
            truth = self.world.vehicle_state()
            self.scorer.observe(t, truth.x, truth.y)
            if self.camera.check(t, truth.x, truth.y, self.scorer.declaration):
                self.publish_picture(ns)
            self.publish_tick(ns)
            self.diag.count("ticks")
            if self.lockstep:
                deadline = time.monotonic() + self.guard
                resend = time.monotonic() + 1.0
                while (self.guidance is None or msg_ns(self.guidance) < ns) and rclpy.ok():
                    if time.monotonic() > resend:
                        # idempotent re-delivery: nodes answer a repeated tick by repeating their answer
                        self.diag.count("ticks re-published")
                        self.publish_tick(ns)
                        resend = time.monotonic() + 1.0
                    if time.monotonic() > deadline:
                        error = (f"no /cpt/guidance for t={t:.2f} s within {self.guard:.0f} s: "
                                 "cpt_arbiter (or the behaviors it waits for) is silent")
                        break
                    executor.spin_once(timeout_sec=0.5)
                if error:
                    break
            else:
                if self.rtf > 0:
                    ahead = (self.world.t - sim0) / self.rtf - (time.monotonic() - wall0)
                    end = time.monotonic() + max(0.0, ahead)
                    while True:
                        executor.spin_once(timeout_sec=max(0.0, end - time.monotonic()))
                        if time.monotonic() >= end:
                            break
                else:
                    executor.spin_once(timeout_sec=0.0)
            if self.scorer.finished(t) and not self._settle(executor, t):
                break
            g = self.guidance
            if g is None or (not self.lockstep and t - from_ns(msg_ns(g)) > self.guidance_timeout):
                self.world.set_command(truth.yaw, 0.0)
            else:
                self.world.set_command(g.heading, g.speed)
            self.world.advance(self.period)
            if self.field is not None:
                self.apply_obstacles(truth.x, truth.y)
        out = self.result(error)
        self.result_pub.publish(String(data=json.dumps(out)))
        (self.get_logger().error if error else self.get_logger().info)(
            f"mission ended: {out['outcome']}" + (f" ({error})" if error else ""))
        return out

    def apply_obstacles(self, x0: float, y0: float) -> None:
        """Rocks block and kelp slows/traps the move of the last tick (``Mission.apply_obstacles``)."""
        st = self.world.vehicle_state()
        m = self.field.constrain(x0, y0, st.x, st.y, st.yaw, self.period)
        if m.collided:
            self.diag.count("collisions")
            self.get_logger().warning(f"collision with a rock at ({m.x:.1f}, {m.y:.1f})")
        if (m.x, m.y) != (st.x, st.y):
            self.world.correct_pose(m.x, m.y, (m.x - x0) / self.period, (m.y - y0) / self.period)

    def _settle(self, executor, t: float) -> bool:
        """The result looks final at t: let in-flight declarations/LCDPs land; True if it changed."""
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        return not self.scorer.finished(t)


def _parse_obstacles(text: str):
    """``obstacles_yaml`` -> Obstacles; a one-line exit on bad input (as a scenario's ``obstacles:``)."""
    try:
        spec = yaml.safe_load(text) if text.strip() else None
        return parse_obstacles(spec)
    except yaml.YAMLError as exc:
        why = " ".join(str(x) for x in (getattr(exc, "context", None), getattr(exc, "problem", None)) if x)
        raise SystemExit(f"cpt_sim: obstacles_yaml is not valid YAML: {why or str(exc).splitlines()[0]}") from None
    except ValueError as exc:
        raise SystemExit(f"cpt_sim: obstacles_yaml: {exc}") from None


def _run(node: SimNode, executor) -> int:
    out = node.run(executor)
    while rclpy.ok():  # keep the latched result and diagnostics available until shut down
        executor.spin_once(timeout_sec=0.1)
    return 1 if out.get("error") else 0


def main(args=None) -> int:
    return run_node(SimNode, args, body=_run)


if __name__ == "__main__":
    sys.exit(main())
