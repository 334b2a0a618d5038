"""Progress lines: percentage and ETA from the rate so far, silent off a terminal."""

from __future__ import annotations

import io

from cpt_bringup.progress import Progress, format_eta


def test_eta_is_the_remaining_share_at_the_rate_so_far():
    now = [0.0]
    out = io.StringIO()
    p = Progress("replaying x", unit="msgs", stream=out, enabled=True, clock=lambda: now[0])
    now[0] = 10.0
    p(250, 1000)
    assert "25 % (250/1,000 msgs), 10 s, ETA 30 s" in out.getvalue()
    now[0] = 10.1
    p(260, 1000)  # within min_interval: not printed
    assert "260" not in out.getvalue()
    now[0] = 40.0
    p(1000, 1000)  # the end is always printed, with a newline
    assert out.getvalue().endswith("100 % (1,000/1,000 msgs), 40 s\n")


def test_without_a_total_it_reports_a_count_and_a_rate_then_closes_the_line():
    now = [0.0]
    out = io.StringIO()
    p = Progress("recording", unit="msgs", stream=out, enabled=True, clock=lambda: now[0])
    now[0] = 4.0
    p(2000)
    assert "recording: 2,000 msgs in 4 s (500 msgs/s)" in out.getvalue()
    p.close()
    assert out.getvalue().endswith("\n")


def test_silent_when_the_stream_is_not_a_terminal(monkeypatch):
    monkeypatch.delenv("CPT_PROGRESS", raising=False)
    out = io.StringIO()
    p = Progress("x", stream=out)
    p(1, 2)
    p(2, 2)
    p.close()
    assert out.getvalue() == ""


def test_eta_format():
    assert [format_eta(s) for s in (4.4, 65, 3725)] == ["4 s", "1 min 05 s", "1 h 02 min"]
