"""cpt_find_plume_node: Find-Plume (cross-flow sweeps relative to the measured flow) as a node."""

import sys

from cpt_behaviors.core.find_plume import FindPlume, FindPlumeParams
from cpt_ros.layer_node import LayerNode
from cpt_ros.node import run_node


def main(args=None) -> int:
    return run_node(lambda: LayerNode("find_plume", FindPlume, FindPlumeParams()), args)


if __name__ == "__main__":
    sys.exit(main())
