"""cpt_plume_map_node: Construct-Plume-Map (HMM odor-presence and source-likelihood maps) as a node.

Like the other behaviors it answers every tick on cpt/cmd/plume_map (active after Reacquire-Plume
has failed: steer to the most likely source cell). In addition it publishes both maps as
nav_msgs/OccupancyGrid, frame ``map``, every ``map_publish_period`` s of ROS time (the tick stamps
in lockstep, the node clock otherwise), latched (transient_local, depth 1) so a late viewer gets
the last map:

* cpt/plume_map — odor presence: cell value = round(100 · P(odor present in the cell)), 0..100.
* cpt/source_likelihood — source posterior, *relative*: round(100 · P(source in cell) / max over
  cells), 0..100, so the most likely cell is 100 (the absolute probabilities sum to 1 over
  ~1600 cells and would round to 0). The absolute maximum and the most likely cell are in
  /diagnostics (``source max p``, ``most likely source``).

Both grids: ``info.resolution`` = the map's ``cell`` (m), width × height = nx × ny cells, origin =
(x_min, y_min) (the corner of cell (0, 0)), row-major with x fastest (``data[iy * width + ix]``);
no cell is ever -1 (unknown): the prior covers the whole grid.
"""

from __future__ import annotations

import sys

from nav_msgs.msg import OccupancyGrid

from cpt_behaviors.core.plume_map import PlumeMap, PlumeMapBehavior, PlumeMapBehaviorParams
from cpt_behaviors.core.types import Sensing
from cpt_ros import codec, topics
from cpt_ros.layer_node import LayerNode
from cpt_ros.node import run_node
from cpt_ros.params import descriptor
from cpt_ros.qos import LATCHED
from cpt_ros.wire import to_ns


class PlumeMapNode(LayerNode):
    def __init__(self):
        super().__init__("plume_map", PlumeMapBehavior, PlumeMapBehaviorParams())
        period = self.declare_parameter("map_publish_period", 1.0, descriptor(
            "map_publish_period", 1.0, "s of ROS time between two publications of the maps "
            "(cpt/plume_map, cpt/source_likelihood); 0 = every tick.", (0.0, 1e6))).value
        self.map_period_ns = to_ns(float(period))
        self.presence_pub = self.create_publisher(OccupancyGrid, topics.PLUME_MAP, LATCHED)
        self.source_pub = self.create_publisher(OccupancyGrid, topics.SOURCE_LIKELIHOOD, LATCHED)
        self.last_map_ns: int | None = None
        g = self.core.map.grid_info
        self.get_logger().info(f"maps {g.width} x {g.height} cells of {g.resolution:g} m from "
                               f"({g.origin_x:g}, {g.origin_y:g}), every {float(period):g} s")

    def after_step(self, s: Sensing, stamp_ns: int) -> None:
        super().after_step(s, stamp_ns)
        if self.last_map_ns is not None and stamp_ns - self.last_map_ns < self.map_period_ns:
            return
        self.last_map_ns = stamp_ns
        self.publish_maps(stamp_ns)

    def publish_maps(self, stamp_ns: int) -> None:
        m = self.core.map
        self.presence_pub.publish(grid_msg(m, m.presence, stamp_ns))
        self.source_pub.publish(grid_msg(m, m.source, stamp_ns, relative=True))
        x, y, p = m.most_likely_source()
        self.diag.count("maps published")
        self.diag.values["source max p"] = f"{p:.4g}"
        self.diag.values["most likely source"] = f"({x:.1f}, {y:.1f})"
        self.diag.values["detections in map"] = str(m.n_detections)


def grid_msg(plume_map: PlumeMap, values, stamp_ns: int, relative: bool = False) -> OccupancyGrid:
    """One map as nav_msgs/OccupancyGrid (frame map): 0..100 per cell (see the module docstring)."""
    g = plume_map.grid_info
    msg = OccupancyGrid(header=codec.header(stamp_ns))
    msg.info.map_load_time = msg.header.stamp
    msg.info.resolution = float(g.resolution)
    msg.info.width, msg.info.height = int(g.width), int(g.height)
    msg.info.origin.position.x, msg.info.origin.position.y = float(g.origin_x), float(g.origin_y)
    msg.info.origin.orientation.w = 1.0
    data = PlumeMap.occupancy(values, relative=relative)
    msg.data = data.ravel().tolist()
    return msg


def main(args=None) -> int:
    return run_node(PlumeMapNode, args)


if __name__ == "__main__":
    sys.exit(main())
