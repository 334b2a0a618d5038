"""cpt_surge_spiral_node: Surge-spiral (``cpt_peers.core.surge_spiral``) as a node; its reports from OUTPUTS."""

import sys

from cpt_peers.core.surge_spiral import SurgeSpiral, SurgeSpiralParams
from cpt_ros.layer_node import ReportingLayerNode
from cpt_ros.node import run_node


def main(args=None) -> int:
    return run_node(lambda: ReportingLayerNode("surge_spiral", SurgeSpiral, SurgeSpiralParams()), args)


if __name__ == "__main__":
    sys.exit(main())
