"""cpt_reacquire_plume_node: Reacquire-Plume (cloverleaf casting) as a node."""

import sys

from cpt_behaviors.core.reacquire_plume import ReacquirePlume, ReacquirePlumeParams
from cpt_behaviors.nodes.behavior_node import BehaviorNode
from cpt_behaviors.nodes.common import run_node

RANGES = {"leaf_radius": (0.1, 1000.0), "n_segments": (2, 1000), "accept_radius": (0.01, 100.0),
          "max_duration": (0.0, 1e6), "speed": (0.0, 20.0), "flow_tau": (0.0, 100.0),
          "detection.": {"threshold": (0.0, 1e30), "lambda_s": (0.0, 1000.0)}}


def main(args=None) -> int:
    return run_node(lambda: BehaviorNode("reacquire_plume", ReacquirePlume, ReacquirePlumeParams(), RANGES), args)


if __name__ == "__main__":
    sys.exit(main())
