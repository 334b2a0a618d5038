"""Rendered camera frames for the `cpt verify` tests (``cpt_vision.testing``, once per session); the
peak memory of a call, for the hostile-input tests."""

import tracemalloc

import pytest

from cpt_vision import testing

frame_with_source = pytest.fixture(scope="session")(testing.frame_with_source)
frame_empty = pytest.fixture(scope="session")(testing.frame_empty)


@pytest.fixture
def peak_memory():
    """``measure(fn, *args)``: ``fn(*args)`` and the peak of the Python allocations it made, in bytes
    (tracemalloc): what a refused hostile input must not cost, where a wall-time bound would race."""

    def measure(fn, *args):
        tracemalloc.start()
        try:
            out = fn(*args)
            return out, tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    _, peak = measure(bytearray, 1 << 20)
    assert peak >= 1 << 20, "tracemalloc must see a 1 MiB allocation, or every bound below means nothing"
    return measure
