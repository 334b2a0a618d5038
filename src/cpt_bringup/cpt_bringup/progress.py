"""One-line progress with an ETA for long commands (record, replay, declare-offline, bag render).

Written to stderr with a carriage return, so it never mixes into stdout (JSON); silent unless stderr
is a terminal (pipes, logs and tests see nothing) or ``CPT_PROGRESS=1`` forces it. Throttled to two
updates a second, so it costs nothing on a fast loop.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Progress", "format_eta"]


def format_eta(seconds: float) -> str:
    """'42 s', '3 min 05 s', '1 h 02 min' (a human's precision)."""
    s = max(0, int(round(seconds)))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {(s % 3600) // 60:02d} min"


class Progress:
    """``progress(done, total)`` reports; ``total`` None = unknown (then a count and a rate, no ETA).

    ``label``: what is being done; ``unit``: what is counted ("msgs", "s of log time").
    """

    def __init__(self, label: str, unit: str = "", stream: TextIO | None = None, enabled: bool | None = None,
                 min_interval: float = 0.5, clock: Callable[[], float] = time.monotonic):
        self.label, self.unit = label, unit
        self.stream = stream if stream is not None else sys.stderr
        if enabled is None:
            enabled = os.environ.get("CPT_PROGRESS") == "1" or bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = enabled
        self.min_interval = min_interval
        self.clock = clock
        self.t0 = clock()
        self._last = -float("inf")
        self._open = False

    def line(self, done: float, total: float | None) -> str:
        """The report text (no carriage return)."""
        elapsed = self.clock() - self.t0
        unit = f" {self.unit}" if self.unit else ""
        if total:
            frac = min(max(done / total, 0.0), 1.0)
            text = f"{self.label}: {100 * frac:3.0f} % ({done:,.0f}/{total:,.0f}{unit}), {format_eta(elapsed)}"
            if 0 < frac < 1:
                text += f", ETA {format_eta(elapsed * (1 - frac) / frac)}"
            return text
        rate = done / elapsed if elapsed > 0 else 0.0
        return f"{self.label}: {done:,.0f}{unit} in {format_eta(elapsed)} ({rate:,.0f}{unit}/s)"

    def __call__(self, done: float, total: float | None = None) -> None:
        if not self.enabled:
            return
        now = self.clock()
        final = bool(total) and done >= total
        if not final and now - self._last < self.min_interval:
            return
        self._last = now
        self.stream.write("\r\033[K" + self.line(done, total) + ("\n" if final else ""))
        self.stream.flush()
        self._open = not final

    def close(self) -> None:
        """End the line (after a report without a total, or an interrupted one)."""
        if self.enabled and self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False
