"""Shared rendered frames for the cpt_vision tests (rendered once per session; ``cpt_vision.testing``)."""

import pytest

from cpt_vision import testing


@pytest.fixture(scope="session")
def frame_with_source():
    frame = testing.frame_with_source()
    assert frame.source_mask.any(), "the fixture must show the source"
    return frame


@pytest.fixture(scope="session")
def frame_plume_only():
    return testing.frame_plume_only()


@pytest.fixture(scope="session")
def frame_empty():
    frame = testing.frame_empty()
    assert not frame.source_mask.any(), "the empty seabed must not show the source"
    return frame
