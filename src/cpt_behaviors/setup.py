"""cpt_behaviors (ament_python): everything but its console scripts comes from package.xml (src/package_setup.py)."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from package_setup import setup_package  # noqa: E402 (the symlinked shared setup beside this file)

setup_package(__file__, (
    'cpt_find_plume_node = cpt_behaviors.nodes.find_plume_node:main',
    'cpt_maintain_plume_node = cpt_behaviors.nodes.maintain_plume_node:main',
    'cpt_reacquire_plume_node = cpt_behaviors.nodes.reacquire_plume_node:main',
    'cpt_plume_map_node = cpt_behaviors.nodes.plume_map_node:main',
    'cpt_avoid_obstacle_node = cpt_behaviors.nodes.avoid_obstacle_node:main',
    'cpt_arbiter_node = cpt_behaviors.nodes.arbiter_node:main',
    'cpt_geofence_node = cpt_behaviors.nodes.geofence_node:main',
))
