"""cpt_infotaxis_node: Infotaxis (``cpt_peers.core.infotaxis``) as a node; its reports from OUTPUTS."""

import sys

from cpt_peers.core.infotaxis import Infotaxis, InfotaxisParams
from cpt_ros.layer_node import ReportingLayerNode
from cpt_ros.node import run_node


def main(args=None) -> int:
    return run_node(lambda: ReportingLayerNode("infotaxis", Infotaxis, InfotaxisParams()), args)


if __name__ == "__main__":
    sys.exit(main())
