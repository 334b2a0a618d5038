"""Waiting for a condition, never for a fixed time: the graph tests' one way to wait.

On a shared, loaded machine no fixed time stands for "discovered", "matched", "one diagnostics
period" or "the node is up": it is too short under load and wasted when idle. So a test waits for
the event itself (a match count reached, a reply received, a counter in the diagnostics) under a
generous deadline, and fails naming what never came. A negative check ("this did not happen") waits
first for a positive event that proves the input was processed (the counter that rejects it, the
next tick's answer), then asserts.

ROS-free: the caller passes its own ``step`` (an executor's ``spin_once``, a short sleep), so one
helper serves an rclpy executor, a child's log file and a scheduler file alike.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

__all__ = ["DEADLINE_S", "POLL_S", "DiagnosticsLog", "Lines", "wait_until"]

#: s a wait may take before it fails: far beyond what any awaited event takes on an idle machine
#: (discovery, a match, a diagnostics period: about a second), so only an event that never comes fails
DEADLINE_S = 60.0
#: s between two checks when the caller gives no ``step``
POLL_S = 0.02

T = TypeVar("T")


def wait_until(condition: Callable[[], T], what: str, step: Callable[[], Any] | None = None,
               deadline_s: float = DEADLINE_S, procs: Iterable[Any] = (),
               detail: Callable[[], Any] | None = None) -> T:
    """Check ``condition`` and ``step()`` in turn until ``condition()`` is true; return its value.

    AssertionError naming ``what`` (and ``detail()``) once ``deadline_s`` s of wall time have passed,
    or as soon as one of ``procs`` (``subprocess.Popen``) has exited: a dead process never brings it.
    ``step`` defaults to a ``POLL_S`` sleep.
    """
    end = time.monotonic() + deadline_s
    procs = tuple(procs)

    def more() -> str:
        return f" ({detail()})" if detail is not None else ""

    while True:
        value = condition()
        if value:
            return value
        for p in procs:
            if p.poll() is not None:
                raise AssertionError(f"{what}: never came, a process exited {p.returncode} ({p.args!r:.200})"
                                     + more())
        if time.monotonic() >= end:
            raise AssertionError(f"{what}: not within {deadline_s:g} s" + more())
        if step is None:
            time.sleep(POLL_S)
        else:
            step()


class DiagnosticsLog:
    """The callback of a ``diagnostics`` subscription: what each status (a node) published last.

    A node's counters are cumulative (``cpt_ros.diagnostics``), so its latest message holds them all;
    ``reached`` is the condition "the node has counted at least this", the positive event a test waits
    for before it asserts exact counts or the absence of a key.
    """

    def __init__(self) -> None:
        self.latest: dict[str, dict[str, str]] = {}
        self.received: Counter[str] = Counter()

    def __call__(self, array) -> None:
        for st in array.status:
            self.latest[st.name] = {kv.key: kv.value for kv in st.values}
            self.received[st.name] += 1

    def _name(self, node: str) -> str | None:
        return next((n for n in self.latest if n == node or n.endswith("/" + node)), None)

    def of(self, node: str) -> dict[str, str]:
        """The latest values of ``node`` (a status name, or its last part: "cpt_arbiter"); {} before any."""
        name = self._name(node)
        return dict(self.latest[name]) if name is not None else {}

    def messages(self, node: str) -> int:
        """How many diagnostics messages of ``node`` have arrived."""
        name = self._name(node)
        return self.received[name] if name is not None else 0

    def count(self, node: str, key: str) -> int:
        return int(self.of(node).get(key, 0))

    def reached(self, node: str, counts: dict[str, int]) -> bool:
        """Whether every counter of ``counts`` has reached its value in ``node``'s latest message."""
        return self._name(node) is not None and all(self.count(node, k) >= n for k, n in counts.items())

    def wait(self, node: str, counts: dict[str, int], step: Callable[[], Any] | None = None, **kw) -> dict[str, str]:
        """``wait_until`` ``reached(node, counts)``; the node's latest values."""
        wait_until(lambda: self.reached(node, counts), f"{node}'s diagnostics counting {counts}", step,
                   detail=lambda: self.of(node), **kw)
        return self.of(node)


class Lines:
    """A text stream's lines as they come (a child process's stderr), read on a thread of their own,
    so a test waits until a line has appeared (``has``) without blocking on the pipe."""

    def __init__(self, stream) -> None:
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            self.lines.append(line)

    def has(self, text: str) -> bool:
        return any(text in line for line in list(self.lines))

    @property
    def text(self) -> str:
        """What has been read so far."""
        return "".join(list(self.lines))

    def all(self, timeout: float = DEADLINE_S) -> str:
        """Everything, once the stream has ended (its process has exited); what was read by ``timeout``."""
        self._thread.join(timeout)
        return self.text
