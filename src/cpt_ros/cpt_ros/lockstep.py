"""One lockstep gate for every node: step tick k once its declared inputs are in, in the runner's order.

Messages from different topics are not ordered, so a lockstep node gates on stamps. Each input is
declared with a tick offset (``cpt_ros.types.Input``):

* offset 0 (every tick): stamped with tick k; tick k is stepped once all of them are in;
* offset -1 (every tick): produced at tick k-1 (e.g. the guidance, the lower layers' commands);
  tick k also waits for them (stamped with the tick stepped before), and they are handed to the
  step as ``prev`` — the in-process runner gives them after tick k-1, before step k;
* offset -1 events (``every_tick=False``, e.g. an LCDP): never waited for; applied once the node
  has stepped the tick that produced them (at once if it already has).

An input still missing after ``wait`` wall seconds is named in a warning and masked (not waited
for) until it arrives again, and the tick is stepped without it, so a lockstep graph never hangs
on one dead node — unless its writer is alive (``alive``: the DDS liveliness of the subscription,
``cpt_ros.qos.COMMANDS``): a node that is alive and behind, on a loaded machine, is waited for up to
``alive_wait`` s, so load slows a lockstep mission down instead of changing it. ROS-free: the
nodes feed it from their subscriptions.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import Any

from cpt_ros.types import Input

__all__ = ["ALIVE_WAIT_S", "LockstepGate", "SIM_ALIVE_WAIT_S"]

#: wall seconds a lockstep node waits for an input whose writer is alive (behind, not gone): a
#: node starved of CPU that long is taken for hung (its DDS threads alive, its Python not)
ALIVE_WAIT_S = 60.0
#: the simulator's wait for the guidance of a live arbiter: longer than a chain of those waits (a
#: lower layer, the layer above it, the arbiter), so the first to give up is the node nearest the cause
SIM_ALIVE_WAIT_S = 3 * ALIVE_WAIT_S


class LockstepGate:
    """See the module docstring.

    Parameters
    ----------
    inputs : the node's declared inputs (names unique).
    step : ``step(k_ns, now, prev)``: ``now`` = the offset-0 values of tick k by name, ``prev`` = the
        offset -1 every-tick values of the tick stepped before (absent if masked or first tick).
    apply : ``apply(name, ns, value)`` for an event input, once its tick has been stepped.
    wait : wall seconds before a missing input is masked.
    on_masked : ``on_masked(k_ns, names)`` when inputs are masked (log, count).
    alive : ``alive(name)``: True while the input's writer is alive (then it is waited for up to
        ``alive_wait`` s); None = no liveliness known for any input.
    on_behind : ``on_behind(k_ns, names, seconds)`` at each check while alive inputs are waited for.
    """

    def __init__(self, inputs: Iterable[Input], step: Callable[[int, dict, dict], None],
                 apply: Callable[[str, int, Any], None] | None = None, wait: float = 1.0,
                 on_masked: Callable[[int, list[str]], None] | None = None,
                 clock: Callable[[], float] = time.monotonic, alive: Callable[[str], bool] | None = None,
                 alive_wait: float = ALIVE_WAIT_S, on_behind: Callable[[int, list[str], float], None] | None = None):
        self.inputs = {i.name: i for i in inputs}
        self.now_names = [n for n, i in self.inputs.items() if i.offset == 0]
        self.prev_names = [n for n, i in self.inputs.items() if i.offset == -1 and i.every_tick]
        self.event_names = [n for n, i in self.inputs.items() if i.offset == -1 and not i.every_tick]
        self._step, self._apply, self.wait, self._on_masked, self._clock = step, apply, wait, on_masked, clock
        self._alive, self.alive_wait, self._on_behind = alive, max(alive_wait, wait), on_behind
        self.stepped = -1  # the last tick stepped, ns
        self.pending: dict[int, dict[str, Any]] = {}  # offset-0 values per tick
        self.prev: dict[str, dict[int, Any]] = {n: {} for n in self.prev_names}  # per stamp
        self.events: dict[str, list[tuple[int, Any]]] = {n: [] for n in self.event_names}
        self.silent: set[str] = set()
        self.waiting_since: float | None = None
        self.incomplete = 0  # ticks stepped with a masked input

    def put(self, name: str, ns: int, value: Any) -> bool:
        """One input message stamped ``ns``; False if it is late (its tick was already stepped) or a repeat."""
        self.silent.discard(name)
        if name in self.events:
            if ns <= self.stepped:
                self._apply(name, ns, value)
            else:
                self.events[name].append((ns, value))
            return True
        if name in self.prev:
            if ns < self.stepped or ns in self.prev[name]:
                return False
            self.prev[name][ns] = value
        else:
            if ns <= self.stepped:
                return False
            self.pending.setdefault(ns, {})[name] = value
            if self.waiting_since is None:
                self.waiting_since = self._clock()
        self._try()
        return True

    def missing(self) -> list[str]:
        """Inputs the oldest pending tick still waits for."""
        if not self.pending:
            return []
        k = min(self.pending)
        got = self.pending[k]
        out = [n for n in self.now_names if n not in got and n not in self.silent]
        if self.stepped >= 0:
            out += [n for n in self.prev_names if self.stepped not in self.prev[n] and n not in self.silent]
        return out

    def check(self) -> None:
        """Call from a wall timer: mask inputs missing for longer than ``wait`` (``alive_wait`` while
        their writer is alive) and step without them."""
        if self.waiting_since is None:
            return
        waited = self._clock() - self.waiting_since
        if waited < self.wait:
            return
        missing = self.missing()
        behind = [n for n in missing if self._alive is not None and waited < self.alive_wait and self._alive(n)]
        gone = [n for n in missing if n not in behind]
        if gone:
            self.silent.update(gone)
            if self._on_masked is not None:
                self._on_masked(min(self.pending), gone)
        if behind:
            if self._on_behind is not None:
                self._on_behind(min(self.pending), behind, waited)
            self._try()
            return
        self._try(force=True)

    def _try(self, force: bool = False) -> None:
        while self.pending:
            k = min(self.pending)
            # a newer tick has begun: the older one can no longer complete (lockstep never overlaps ticks)
            stale = len(self.pending) > 1
            if self.missing() and not (force or stale):
                return
            if self.missing():
                self.incomplete += 1
            now = self.pending.pop(k)
            prev = {n: self.prev[n][self.stepped] for n in self.prev_names if self.stepped in self.prev[n]}
            self._step(k, now, prev)
            self.stepped = k
            for n in self.prev_names:
                for old in [s for s in self.prev[n] if s < k]:
                    del self.prev[n][old]
            for n, queued in self.events.items():
                ready = [e for e in queued if e[0] <= k]
                if ready:
                    self.events[n] = [e for e in queued if e[0] > k]
                    for ns, value in ready:
                        self._apply(n, ns, value)
            self.waiting_since = self._clock() if self.pending else None
            force = False
