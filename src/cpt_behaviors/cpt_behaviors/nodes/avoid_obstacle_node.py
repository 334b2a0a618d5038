"""cpt_avoid_obstacle_node: Avoid-Obstacle (steer around sonar contacts, escape from kelp) as a node.

Its inputs are the core's declarations (``AvoidObstacle.INPUTS``): the tick's Sensing and sonar scan
(sonar/ranges, sensor_msgs/LaserScan -> ``SonarScan``), then after tick k-1 the lower layers' wish
(their commands on cpt/cmd/<name>, ``lower_layers``) and the guidance (cpt/guidance, which the
stuck detector needs). ``cpt_ros.layer_node`` subscribes and orders them, in lockstep with the
runner's order. A scan with unusable geometry is counted and the tick runs without sonar (REP-117
ranges: +inf / NaN = no return, -inf = closer than range_min).
"""

from __future__ import annotations

import sys

from cpt_behaviors.core.avoid_obstacle import AvoidObstacle, AvoidObstacleParams, SonarScan
from cpt_behaviors.core.types import Sensing
from cpt_ros.layer_node import LayerNode
from cpt_ros.node import run_node


class AvoidObstacleNode(LayerNode):
    def __init__(self):
        super().__init__("avoid_obstacle", AvoidObstacle, AvoidObstacleParams(),
                         decoders={"scan": lambda fields: SonarScan(*fields)})

    def after_step(self, s: Sensing, stamp_ns: int) -> None:
        super().after_step(s, stamp_ns)
        self.diag.values["stuck events"] = str(self.core.stuck_events)


def main(args=None) -> int:
    return run_node(AvoidObstacleNode, args)


if __name__ == "__main__":
    sys.exit(main())
