"""The rendered frames of ``cpt_vision.testing``, once per session (each checks its premise there or here)."""

import pytest

from cpt_vision import testing

frame_with_source = pytest.fixture(scope="session")(testing.frame_with_source)


@pytest.fixture(scope="session")
def frame_plume_only():
    """The plume without its source: what the verifier must not confirm."""
    out = testing.frame_plume_only()
    assert not out.source_mask.any(), "the plume-only frame must not show the source"
    return out


frame_empty = pytest.fixture(scope="session")(testing.frame_empty)
