"""cpt_find_plume_node: Find-Plume (cross-flow sweeps relative to the measured flow) as a node."""

import sys

from cpt_behaviors.core.find_plume import FindPlume, FindPlumeParams
from cpt_behaviors.nodes.behavior_node import BehaviorNode
from cpt_behaviors.nodes.common import run_node

RANGES = {"x_min": (-1e6, 1e6), "x_max": (-1e6, 1e6), "y_min": (-1e6, 1e6), "y_max": (-1e6, 1e6),
          "speed": (0.0, 20.0), "sweep_angle": (0.0, 1.5), "margin": (0.0, 1000.0), "flow_tau": (0.0, 100.0)}


def main(args=None) -> int:
    return run_node(lambda: BehaviorNode("find_plume", FindPlume, FindPlumeParams(), RANGES), args)


if __name__ == "__main__":
    sys.exit(main())
