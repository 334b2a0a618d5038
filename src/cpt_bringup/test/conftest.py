"""Rendered camera frames for the `cpt verify` tests (``cpt_vision.testing``, once per session)."""

import pytest

from cpt_vision import testing


@pytest.fixture(scope="session")
def frame_with_source():
    frame = testing.frame_with_source()
    assert frame.source_mask.any(), "the fixture must show the source"
    return frame


@pytest.fixture(scope="session")
def frame_empty():
    frame = testing.frame_empty()
    assert not frame.source_mask.any(), "the empty seabed must not show the source"
    return frame
