"""An outside vehicle simulator, written apart from cpt (plain rclpy and std/geometry/nav messages only).

What an AUV integrator's own simulator looks like to cpt: its own steady plume and kinematics, its own
/clock at ``--rate`` x real time, and its drivers' message types and timing:

* /auv/odom — nav_msgs/Odometry at 10 Hz, **best effort** (sensor-data QoS);
* /auv/current — geometry_msgs/TwistStamped at 1 Hz, stamped at the measurement and published 0.3 s later;
* /auv/fluorometer — std_msgs/Float32 at 1 Hz, raw volts: 0.05 V dark offset + 1 mV per concentration
  unit + 2 mV noise, so background readings are negative half of the time after the offset is taken off.

It follows /cpt/guidance over ground (1 rad/s turn rate, 4 m/s), stops on guidance older than 1 s, and
once cpt/mission_state says complete or aborted it runs 3 s more and writes a JSON report (its true
track's end, the last guidance, the active behaviors seen, the steps it waited out) to ``--report``.

``--sync S``: a step waits (at most S s of wall time) for the controller's answer to it, a guidance
stamped at that step's clock, as a simulator in lockstep with its controller does (Gazebo's and
Stonefish's synchronous modes). Free-running faster than real time on a shared machine, the controller's
wall-time latency is multiplied by the clock's rate: at 8x beside CI's other work its answers came
seconds of sim time late, the vehicle stopped or overshot and a mission took 2-5x its idle sim time.
Meant for a controller ticking at the vehicle's 10 Hz step; before the first answer and after the
mission's end the vehicle free-runs.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import time

import rclpy
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float32, String

from cpt_interfaces.msg import GuidanceCommand
from cpt_ros import discovery

LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE)
SOURCE = (20.0, 0.0)
FLOW = (1.0, 0.0)  # m/s, towards +x
DT = 0.1  # s of sim time per step


def concentration(x: float, y: float) -> float:
    """A steady Gaussian plume from SOURCE down the +x flow, 0.5 m wide at the source, widening 0.15 m per m
    (above the threshold of 10 out to ~2 m either side near the source, ~14 m 60 m down-flow)."""
    d = x - SOURCE[0]
    if d <= 0.0:
        return 0.0
    sigma = 0.5 + 0.15 * d
    return 300.0 / sigma * math.exp(-0.5 * ((y - SOURCE[1]) / sigma) ** 2)


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rate", type=float, default=8.0, help="sim seconds per wall second")
    ap.add_argument("--start", type=float, nargs=2, default=(80.0, -30.0))
    ap.add_argument("--t-end", type=float, default=900.0, help="sim s at most")
    ap.add_argument("--sync", type=float, default=0.0, metavar="S",
                    help="wall s a step waits for its guidance (0: free-running)")
    ap.add_argument("--report", required=True)
    args = ap.parse_args()
    rng = random.Random(7)
    discovery.init()
    node = rclpy.create_node("outside_vehicle_sim")
    clock_pub = node.create_publisher(Clock, "/clock", 10)
    odom_pub = node.create_publisher(Odometry, "/auv/odom", qos_profile_sensor_data)
    cur_pub = node.create_publisher(TwistStamped, "/auv/current", RELIABLE)
    fl_pub = node.create_publisher(Float32, "/auv/fluorometer", RELIABLE)
    state = {"guidance": None, "g_t": -1.0, "g_stamp": -1, "mission_state": None, "active": []}

    def on_guidance(m: GuidanceCommand) -> None:
        state["guidance"] = m
        state["g_t"] = t
        state["g_stamp"] = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec

    node.create_subscription(GuidanceCommand, "/cpt/guidance", on_guidance, RELIABLE)
    node.create_subscription(String, "/cpt/mission_state", lambda m: state.update(mission_state=m.data), LATCHED)
    node.create_subscription(String, "/cpt/active_behavior", lambda m: state["active"].append((t, m.data)), LATCHED)
    x, y = args.start
    yaw = 0.5
    t0 = 100.0  # the vehicle's clock does not start at 0
    t = t0
    pending: list[tuple[float, TwistStamped]] = []  # current samples waiting out their latency
    end_at = None
    synced = unsynced = 0
    wall0 = wall_start = time.monotonic()
    k = 0
    while rclpy.ok() and t - t0 < args.t_end:
        ns = int(round(t * 1e9))
        c = Clock()
        c.clock.sec, c.clock.nanosec = divmod(ns, 1_000_000_000)
        clock_pub.publish(c)
        o = Odometry()
        o.header.stamp = c.clock
        o.header.frame_id, o.child_frame_id = "map", "base_link"
        o.pose.pose.position.x, o.pose.pose.position.y = x, y
        o.pose.pose.orientation.z, o.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        odom_pub.publish(o)
        if k % 10 == 0:  # 1 Hz sensors
            tw = TwistStamped()
            tw.header.stamp = c.clock
            tw.header.frame_id = "map"
            tw.twist.linear.x = FLOW[0] + rng.gauss(0.0, 0.05)
            tw.twist.linear.y = FLOW[1] + rng.gauss(0.0, 0.05)
            pending.append((t + 0.3, tw))
            volts = 0.05 + 0.001 * concentration(x, y) + rng.gauss(0.0, 0.002)
            fl_pub.publish(Float32(data=volts))
        while pending and pending[0][0] <= t + 1e-9:
            cur_pub.publish(pending.pop(0)[1])
        if args.sync > 0 and state["guidance"] is not None and end_at is None:  # the answer to this step
            give_up = time.monotonic() + args.sync
            while state["g_stamp"] < ns and time.monotonic() < give_up and rclpy.ok():
                rclpy.spin_once(node, timeout_sec=0.01)
            if state["g_stamp"] < ns:
                unsynced += 1
            else:
                synced += 1
        # follow the guidance over ground
        g = state["guidance"]
        if g is not None and t - state["g_t"] <= 1.0:
            err = wrap(g.heading - yaw)
            yaw = wrap(yaw + max(-DT, min(DT, err)))
            v = max(0.0, min(4.0, g.speed))
            x += v * DT * math.cos(yaw)
            y += v * DT * math.sin(yaw)
        if end_at is None and state["mission_state"] in ("complete", "aborted"):
            end_at = t + 3.0
        if end_at is not None and t >= end_at:
            break
        t += DT
        k += 1
        wake = wall0 + (t - t0) / args.rate
        if time.monotonic() > wake + DT / args.rate:
            # behind (this process waited for the CPU): slip, as a simulator below its real-time factor
            # does, rather than publish a burst of clock steps that would age every sample at once
            wall0 += time.monotonic() - wake
            wake = time.monotonic()
        while True:
            rclpy.spin_once(node, timeout_sec=max(0.0, min(0.005, wake - time.monotonic())))
            if time.monotonic() >= wake:
                break
    g = state["guidance"]
    report = {"x": x, "y": y, "yaw": yaw, "t_sim": t - t0, "wall_s": time.monotonic() - wall_start,
              "mission_state": state["mission_state"],
              "last_guidance": None if g is None else {"behavior": g.behavior, "heading": g.heading, "speed": g.speed},
              "active": [a for _, a in state["active"]], "synced_steps": synced, "unsynced_steps": unsynced}
    with open(args.report, "w") as f:
        json.dump(report, f)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
