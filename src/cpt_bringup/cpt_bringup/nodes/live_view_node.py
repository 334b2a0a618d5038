"""cpt_live_view_node: the viz node and the Foxglove bridge in one process — what `cpt launch --foxglove` runs.

The bridge is a tap of the viz node (``VizNode.add_tap``): TF, the markers, the plume and the
navigation the viz node reads reach the Foxglove clients as message objects, with no middleware
hop, no second reader of the simulator's odometry and no /clock reader (the server's time is the
viz node's mission time: the newest navigation stamp). Topics the viz node does not have (the
guidance, the layers' commands, the fluorometer) the bridge subscribes to as it does on its own
(``cpt view``). Both nodes keep their names and parameters (``cpt_viz``, ``cpt_foxglove_bridge``),
one params file each; they share one executor, paced by the viz node's loop. The viz node is built
by its own executable's ``main``, as in a composed process (``cpt_bringup.composed``).
"""

from __future__ import annotations

import sys

#: the viz node's (ROS name, console script)
VIZ = ("cpt_viz", "cpt_viz_node")


def main(args=None) -> int:
    from cpt_bringup.composed import entries_for
    from cpt_bringup.nodes.foxglove_bridge_node import FoxgloveBridgeNode
    from cpt_ros.node import NodeEntry, run_nodes

    try:
        (viz_entry,) = entries_for([VIZ])
    except SystemExit as exc:
        print(exc.code, file=sys.stderr)
        return 2
    built: dict = {}

    def viz():
        built["viz"] = viz_entry.factory()
        return built["viz"]

    def bridge() -> FoxgloveBridgeNode:
        node = FoxgloveBridgeNode(now=built["viz"].mission_time_ns)
        built["viz"].add_tap(node.bridge)
        return node

    return run_nodes([NodeEntry(viz, body=viz_entry.body), NodeEntry(bridge)], args)


if __name__ == "__main__":
    sys.exit(main())
