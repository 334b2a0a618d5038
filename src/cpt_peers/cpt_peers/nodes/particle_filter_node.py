"""cpt_particle_filter_node: Particle-filter source estimation (``cpt_peers.core.particle_filter``) as a node; its reports from OUTPUTS."""

import sys

from cpt_peers.core.particle_filter import ParticleFilter, ParticleFilterParams
from cpt_ros.layer_node import ReportingLayerNode
from cpt_ros.node import run_node


def main(args=None) -> int:
    return run_node(lambda: ReportingLayerNode("particle_filter", ParticleFilter, ParticleFilterParams()), args)


if __name__ == "__main__":
    sys.exit(main())
