"""``stop_signals_noted``: inside the block SIGINT/SIGTERM are noted, after it raised (or left noted)."""

from __future__ import annotations

import os
import signal
import threading

import pytest

from cpt_ros.node import STOP, stop_signals_noted


def _handlers():
    return signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)


def test_a_signal_inside_the_block_is_noted_and_raised_after_it_with_the_handlers_back():
    assert threading.current_thread() is threading.main_thread()
    before = _handlers()
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with stop_signals_noted():
            os.kill(os.getpid(), signal.SIGTERM)
            reached.append(STOP.signum)  # the handler ran (the kill is delivered before kill returns) and did not raise
    assert reached == [signal.SIGTERM]
    assert _handlers() == before
    assert STOP.signum is None  # the raised exception carries it


def test_without_raise_after_the_signal_stays_noted_for_the_caller():
    before = _handlers()
    with stop_signals_noted(raise_after=False):
        os.kill(os.getpid(), signal.SIGINT)
    assert STOP.signum == signal.SIGINT and _handlers() == before
    with stop_signals_noted():  # a new block starts unset, and gives back the outer note if nothing came
        assert STOP.signum is None
    assert STOP.signum == signal.SIGINT
    STOP.signum = None


def test_a_quiet_block_raises_nothing():
    with stop_signals_noted():
        pass
    assert STOP.signum is None
