"""cpt_reacquire_plume_node: Reacquire-Plume (cloverleaf casting) as a node."""

import sys

from cpt_behaviors.core.reacquire_plume import ReacquirePlume, ReacquirePlumeParams
from cpt_ros.layer_node import LayerNode
from cpt_ros.node import run_node


def main(args=None) -> int:
    return run_node(lambda: LayerNode("reacquire_plume", ReacquirePlume, ReacquirePlumeParams()), args)


if __name__ == "__main__":
    sys.exit(main())
