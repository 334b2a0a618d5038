"""cpt_peers (ament_python): everything but its console scripts comes from package.xml (src/package_setup.py)."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from package_setup import setup_package  # noqa: E402 (the symlinked shared setup beside this file)

setup_package(__file__, (
    'cpt_surge_cast_node = cpt_peers.nodes.surge_cast_node:main',
    'cpt_surge_spiral_node = cpt_peers.nodes.surge_spiral_node:main',
    'cpt_infotaxis_node = cpt_peers.nodes.infotaxis_node:main',
    'cpt_particle_filter_node = cpt_peers.nodes.particle_filter_node:main',
))
