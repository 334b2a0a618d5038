"""cpt_surge_cast_node: Surge-cast (``cpt_peers.core.surge_cast``) as a node; its reports from OUTPUTS."""

import sys

from cpt_peers.core.surge_cast import SurgeCast, SurgeCastParams
from cpt_ros.layer_node import ReportingLayerNode
from cpt_ros.node import run_node


def main(args=None) -> int:
    return run_node(lambda: ReportingLayerNode("surge_cast", SurgeCast, SurgeCastParams()), args)


if __name__ == "__main__":
    sys.exit(main())
