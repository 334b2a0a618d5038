"""Subsumption arbiter core: fixed priorities, input timeouts and locks (twist_mux-like).

Sec. II: the output of a higher layer suppresses the outputs of all lower layers. Each tick the
highest-priority *active*, *fresh* input wins; with none, the arbiter commands a safe stop. The same
core serves the in-process mission runner (all inputs stamped with the tick, so timeouts never fire)
and the ROS arbiter node (free-running: a behavior silent for longer than its timeout is masked, as
in ros-teleop/twist_mux).

The order of the layers (low → high) is data: the layer registry (``cpt_mission.layers``)
gives it to the runner and, as the ``inputs`` parameter, to the arbiter node.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from cpt_ros.fields import check, spec
from cpt_ros.types import MAX_SPEED, command_fault

from .types import Command

__all__ = [
    "STOP",
    "Arbiter",
    "ArbiterInput",
    "ArbiterLock",
    "ArbiterParams",
    "ArbiterResult",
]

#: Name of the safe-stop output.
STOP = "stop"


@dataclass(frozen=True)
class ArbiterInput:
    """One command input: behavior name, priority (higher wins) and timeout, s.

    Default timeout 0.5 s = 5 control periods at 10 Hz: tolerates jitter of a free-running graph
    while a dead behavior is masked within half a second (at 2 m/s, 1 m of travel).
    """

    name: str
    priority: int = spec(kind="int", lo=-1_000_000, hi=1_000_000)
    timeout: float = spec(0.5, lo=0.0, strict=True, allow_inf=True, unit="s")

    def __post_init__(self):
        check(self)


@dataclass(frozen=True)
class ArbiterLock:
    """A lock that, while engaged, masks every input with priority < ``priority`` (twist_mux).

    ``timeout``: s; an engaged lock not refreshed within it is released, unless
    ``engage_on_timeout`` (heartbeat mode: a silent lock publisher engages the lock, as twist_mux
    does), in which case a lock never refreshed within ``timeout`` is engaged.
    """

    name: str
    priority: int = spec(kind="int", lo=-1_000_000, hi=1_000_000)
    timeout: float = spec(math.inf, lo=0.0, strict=True, allow_inf=True, unit="s")
    engage_on_timeout: bool = spec(False)

    def __post_init__(self):
        check(self)


@dataclass(frozen=True)
class ArbiterParams:
    """Arbiter configuration: the inputs and locks (data, not code, as in twist_mux's YAML).

    ``max_speed``: m/s; an active command faster than this (or negative, or with a non-finite heading
    or speed) is rejected (``cpt_ros.types.command_fault``): the behaviors' declared speed bound.
    """

    inputs: tuple[ArbiterInput, ...] = ()
    locks: tuple[ArbiterLock, ...] = ()
    max_speed: float = spec(MAX_SPEED, lo=0.0, strict=True, hi=MAX_SPEED, unit="m/s")

    def __post_init__(self):
        check(self)

    @classmethod
    def from_order(
        cls,
        order: Iterable[str],
        timeout: float = 0.5,
        timeouts: Mapping[str, float] | None = None,
        locks: tuple[ArbiterLock, ...] = (),
        max_speed: float = MAX_SPEED,
    ) -> ArbiterParams:
        """Inputs from a low → high list of names, one default timeout and per-name overrides (s)."""
        timeouts = dict(timeouts or {})
        inputs = tuple(ArbiterInput(n, i, timeouts.get(n, timeout)) for i, n in enumerate(order))
        return cls(inputs=inputs, locks=locks, max_speed=max_speed)


@dataclass(frozen=True)
class ArbiterResult:
    """The winning command (``command.behavior`` = its name, or "stop") and the active behavior."""

    command: Command
    active_behavior: str


class Arbiter:
    """Fixed-priority arbiter with input timeouts and locks."""

    def __init__(self, params: ArbiterParams | None = None) -> None:
        self.params = params or ArbiterParams()
        names = [i.name for i in self.params.inputs]
        prios = [i.priority for i in self.params.inputs]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate arbiter input names: {names}")
        if len(set(prios)) != len(prios):
            raise ValueError(f"arbiter input priorities must be unique: {dict(zip(names, prios, strict=True))}")
        self._inputs = {i.name: i for i in self.params.inputs}
        # highest priority first
        self._order = sorted(self.params.inputs, key=lambda i: -i.priority)
        self._locks = {lk.name: lk for lk in self.params.locks}
        self.reset()

    def reset(self) -> None:
        self._latest: dict[str, tuple[Command, float]] = {}
        self._lock_state: dict[str, tuple[bool, float]] = {}
        self._last_heading = 0.0
        self.active_behavior = STOP
        self.rejected: Counter[str] = Counter()  # faulty commands by reason

    def update(self, command: Command, stamp: float) -> str | None:
        """Store the latest command of ``command.behavior``, stamped ``stamp`` (s, the tick it answers).

        A faulty active command (``command_fault``) is not stored: its reason is returned and counted
        in ``rejected``, and the input's previous command stays (it times out as usual)."""
        if command.behavior not in self._inputs:
            raise ValueError(f"unknown arbiter input {command.behavior!r}; configured: {sorted(self._inputs)}")
        fault = command_fault(command, self.params.max_speed)
        if fault is not None:
            self.rejected[fault] += 1
            return fault
        self._latest[command.behavior] = (command, float(stamp))
        return None

    def set_lock(self, name: str, engaged: bool, stamp: float) -> None:
        """Set lock ``name`` engaged/released at time ``stamp`` (s)."""
        if name not in self._locks:
            raise ValueError(f"unknown arbiter lock {name!r}; configured: {sorted(self._locks)}")
        self._lock_state[name] = (bool(engaged), float(stamp))

    def _lock_level(self, now: float) -> float:
        """Inputs with priority below the returned level are masked (−inf: no lock engaged)."""
        level = -math.inf
        for lk in self._locks.values():
            state = self._lock_state.get(lk.name)
            if state is None:
                engaged = lk.engage_on_timeout and math.isfinite(lk.timeout)
            else:
                on, stamp = state
                stale = now - stamp > lk.timeout
                engaged = True if (stale and lk.engage_on_timeout) else (on and not stale)
            if engaged:
                level = max(level, lk.priority)
        return level

    def arbitrate(self, now: float, yaw: float | None = None) -> ArbiterResult:
        """The winning command at time ``now`` (s); ``yaw`` (rad) is held by a safe stop."""
        level = self._lock_level(now)
        for inp in self._order:
            if inp.priority < level:
                break
            entry = self._latest.get(inp.name)
            if entry is None:
                continue
            cmd, stamp = entry
            if not cmd.active or now - stamp > inp.timeout:
                continue
            self._last_heading = cmd.heading
            self.active_behavior = inp.name
            return ArbiterResult(cmd, inp.name)
        # Nothing active (or everything locked/stale): stop, holding the current heading.
        heading = self._last_heading if yaw is None else float(yaw)
        self.active_behavior = STOP
        return ArbiterResult(Command(STOP, True, heading, 0.0), STOP)

    def step(self, now: float, commands: Iterable[Command], yaw: float | None = None) -> ArbiterResult:
        """In-process form: this tick's commands (all stamped ``now``), then arbitrate."""
        for c in commands:
            self.update(c, now)
        return self.arbitrate(now, yaw)
