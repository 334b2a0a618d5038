"""Time sanity for one input stream: a future stamp is never adopted, and a stream always recovers.

A message is checked against a reference time: the node's clock (sim time or wall time) when it has
one, in lockstep the newest stamp the node accepted (the simulator's tick). A stamp more than
``max_ahead_ns`` ahead of it is rejected ("stamp ahead of the clock"): adopting it would make every
real message after it look old. "Stamp went backwards" compares with the last *accepted* stamp of
the stream; after ``resync_after`` such rejections in a row the stream is re-synchronised (the
source restarted its clock, a replay looped): the next stamp is accepted and the caller warns.
ROS-free: the node kit's sensor input and the arbiter keep one guard per stream.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

__all__ = ["StampGuard", "Verdict"]


class Verdict(Enum):
    """What to do with a message; the rejections' values are their diagnostics reasons (a fixed set)."""

    ACCEPT = "accept"
    REPEAT = "repeat"  # the same stamp as the last accepted one
    RESYNC = "resync"  # accepted after ``resync_after`` backward stamps in a row: warn
    AHEAD = "stamp ahead of the clock"
    BACKWARDS = "stamp went backwards"

    @property
    def accepted(self) -> bool:
        return self in (Verdict.ACCEPT, Verdict.RESYNC)


@dataclass
class StampGuard:
    """Stamps of one stream (ns). ``check`` returns the verdict and, if accepted, adopts the stamp."""

    max_ahead_ns: int
    resync_after: int
    last_ns: int = -1  # the last accepted stamp; -1 = none yet
    behind: int = 0  # backward stamps in a row

    def check(self, ns: int, ref_ns: int | None) -> Verdict:
        """``ref_ns``: the reference time (None = none known yet: only the order is checked)."""
        if ref_ns is not None and ns - ref_ns > self.max_ahead_ns:
            return Verdict.AHEAD
        if ns == self.last_ns:
            return Verdict.REPEAT
        verdict = Verdict.ACCEPT
        if ns < self.last_ns:
            self.behind += 1
            if self.behind < self.resync_after:
                return Verdict.BACKWARDS
            verdict = Verdict.RESYNC
        self.behind = 0
        self.last_ns = ns
        return verdict
