"""Child process for test_toolchain: publishes one instance of every cpt_interfaces message, repeatedly."""

import sys

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

import cpt_interfaces.msg as m
from cpt_ros import discovery


def sample_messages():
    """One message per type with non-default values in every field kind (the test checks them)."""
    c = m.Concentration(concentration=123.5, variance=0.25)
    g = m.GuidanceCommand(behavior="maintain_plume", active=True, heading=-1.25, speed=2.5)
    lc = m.Lcdp()
    lc.header.stamp.sec, lc.point.x, lc.point.y = 42, 21.5, -0.75
    z = m.SourceIdentificationZone(x_min=1.0, x_max=2.0, y_min=-1.0, y_max=1.0, diameter=2.236, eps_t=6.0, declared=True)
    z.lcdps = [lc.point, lc.point]
    z.source.x = 20.25
    v = m.SourceVerification(verified=True, confidence=0.9, matched_fraction=0.05, blob_area_px=1200, blob_u=320.0, blob_v=240.0)
    v.pattern_rgb = [255, 60, 0]
    for msg in (c, g, lc, z, v):
        msg.header.frame_id = "map"
    return [c, g, lc, z, v]


def main():
    discovery.init()
    node = rclpy.create_node("cpt_test_publisher")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [(node.create_publisher(type(msg), f"/cpt_test/{type(msg).__name__}", qos), msg) for msg in sample_messages()]

    def tick():
        for pub, msg in pubs:
            pub.publish(msg)

    node.create_timer(0.05, tick)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
