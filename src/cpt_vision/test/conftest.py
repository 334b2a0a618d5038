"""The rendered frames of ``cpt_vision.testing``, once per session (each checks itself there)."""

import pytest

from cpt_vision import testing

frame_with_source = pytest.fixture(scope="session")(testing.frame_with_source)
frame_plume_only = pytest.fixture(scope="session")(testing.frame_plume_only)
frame_empty = pytest.fixture(scope="session")(testing.frame_empty)
