"""cpt_maintain_plume_node: Maintain-Plume (Track-In / Track-Out) as a node; publishes LCDPs.

Each LCDP goes out on /cpt/lcdp *before* the tick's command: header.stamp = T_last, ``emitted``
= the tick at which contact had been lost for λ s (Declare-Source's declaration time).
"""

import math
import sys

from cpt_behaviors.core.maintain_plume import MaintainPlume, MaintainPlumeParams
from cpt_behaviors.core.types import Sensing
from cpt_behaviors.core.wire import ns_to_stamp, to_ns
from cpt_behaviors.nodes.behavior_node import BehaviorNode
from cpt_behaviors.nodes.common import RELIABLE, run_node
from cpt_interfaces.msg import Lcdp

RANGES = {"beta": (0.0, 1.5708), "beta_out": (0.0, 1.5708), "counter_turn_delay": (0.0, 100.0),
          "speed": (0.0, 20.0), "flow_tau": (0.0, 100.0),
          "detection.": {"threshold": (0.0, 1e30), "lambda_s": (0.0, 1000.0)}}


class MaintainPlumeNode(BehaviorNode):
    def __init__(self):
        super().__init__("maintain_plume", MaintainPlume, MaintainPlumeParams(), RANGES)
        self.lcdp_pub = self.create_publisher(Lcdp, "/cpt/lcdp", RELIABLE)

    def after_step(self, s: Sensing, stamp_ns: int) -> None:
        lcdp = self.core.pop_lcdp()
        if lcdp is None:
            return
        msg = Lcdp()
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns_to_stamp(to_ns(lcdp.t_last))
        msg.header.frame_id = "map"
        msg.point.x, msg.point.y = float(lcdp.x), float(lcdp.y)
        msg.flow.x = float(lcdp.flow_u) if math.isfinite(lcdp.flow_u) else math.nan
        msg.flow.y = float(lcdp.flow_v) if math.isfinite(lcdp.flow_v) else math.nan
        msg.emitted.sec, msg.emitted.nanosec = ns_to_stamp(stamp_ns)
        if math.isfinite(lcdp.t_first):
            msg.first_detection.sec, msg.first_detection.nanosec = ns_to_stamp(to_ns(lcdp.t_first))
        self.lcdp_pub.publish(msg)
        self.diag.count("lcdps")
        self.get_logger().info(f"LCDP ({lcdp.x:.2f}, {lcdp.y:.2f}) T_last={lcdp.t_last:.2f} s")


def main(args=None) -> int:
    return run_node(MaintainPlumeNode, args)


if __name__ == "__main__":
    sys.exit(main())
