"""cpt_maintain_plume_node: Maintain-Plume (Track-In / Track-Out) as a node; publishes LCDPs.

Its core declares ``OUTPUTS = ("lcdp",)``, so ``ReportingLayerNode`` publishes each LCDP on cpt/lcdp
*before* the tick's command (``cpt_ros.codec.lcdp_to_msg``: header.stamp = T_last, ``emitted`` = the
tick at which contact had been lost for λ s), as every peer that emits LCDPs does.
"""

import sys

from cpt_behaviors.core.maintain_plume import MaintainPlume, MaintainPlumeParams
from cpt_ros.layer_node import ReportingLayerNode
from cpt_ros.node import run_node


class MaintainPlumeNode(ReportingLayerNode):
    def __init__(self):
        super().__init__("maintain_plume", MaintainPlume, MaintainPlumeParams())


def main(args=None) -> int:
    return run_node(MaintainPlumeNode, args)


if __name__ == "__main__":
    sys.exit(main())
