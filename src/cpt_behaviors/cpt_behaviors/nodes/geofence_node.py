"""cpt_geofence_node: the operating area as the top layer; an abort goes out on cpt/abort.

The core is ``cpt_behaviors.core.geofence.Geofence``: inactive inside the area, the way back
outside the fence, and after ``abort_after`` s outside one abort (std_msgs/String, the reason,
transient_local) that the arbiter (hold), the simulator (the mission ends) and the launcher (the
mission JSON) observe.
"""

import sys

from std_msgs.msg import String

from cpt_behaviors.core.geofence import Geofence, GeofenceParams
from cpt_behaviors.core.types import Sensing
from cpt_ros import topics
from cpt_ros.layer_node import LayerNode
from cpt_ros.node import run_node
from cpt_ros.qos import LATCHED
from cpt_ros.wire import from_ns


class GeofenceNode(LayerNode):
    def __init__(self):
        super().__init__("geofence", Geofence, GeofenceParams())
        self.abort_pub = self.create_publisher(String, topics.ABORT, LATCHED)
        p = self.params
        self.get_logger().info(f"operating area x [{p.x_min:g}, {p.x_max:g}] m, y [{p.y_min:g}, {p.y_max:g}] m, "
                               f"fence {p.margin:g} m outside it, abort after {p.abort_after:g} s beyond it")

    def after_step(self, s: Sensing, stamp_ns: int) -> None:
        super().after_step(s, stamp_ns)
        reason = self.core.pop_abort()
        if reason is not None:
            self.abort_pub.publish(String(data=reason))
            self.diag.values["aborted"] = reason
            self.get_logger().error(f"t={from_ns(stamp_ns):.1f} s: mission aborted: {reason}")


def main(args=None) -> int:
    return run_node(GeofenceNode, args)


if __name__ == "__main__":
    sys.exit(main())
