"""cpt_gym (ament_python): everything but its console scripts comes from package.xml (src/package_setup.py)."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from package_setup import setup_package  # noqa: E402 (the symlinked shared setup beside this file)

setup_package(__file__)
