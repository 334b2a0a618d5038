"""cpt_bringup (ament_python): everything but its console scripts comes from package.xml (src/package_setup.py)."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from package_setup import setup_package  # noqa: E402 (the symlinked shared setup beside this file)

setup_package(__file__, (
    'cpt = cpt_bringup.cli.main:main',
    'cpt_relay_node = cpt_bringup.nodes.relay_node:main',
    'cpt_recorder_node = cpt_bringup.nodes.recorder_node:main',
    'cpt_foxglove_bridge_node = cpt_bringup.nodes.foxglove_bridge_node:main',
    'cpt_live_view_node = cpt_bringup.nodes.live_view_node:main',
    'cpt_composed_node = cpt_bringup.composed:main',
    'cpt_layer_node = cpt_bringup.nodes.layer_node:main',
))
