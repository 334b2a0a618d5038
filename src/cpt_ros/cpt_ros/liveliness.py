"""Which writers of the lockstep chain are alive: the DDS liveliness of a node's subscriptions.

A subscription with ``cpt_ros.qos.COMMANDS`` is told (``SubscriptionEventCallbacks.liveliness``)
when its writers' lease (``LIVELINESS_LEASE_S``) lapses or is renewed. The participant asserts it
from its own threads, so a node whose Python is starved of CPU stays alive while a killed or stopped
one is gone within the lease — unlike the ROS graph (``count_publishers``), which keeps a SIGKILLed
node's endpoints for ~20 s. ``cpt_ros.lockstep.LockstepGate`` waits for alive inputs.

A reader that has just matched hears the first liveliness assertion only at the writer's next
renewal (measured: up to ~4 s); until then a message from the writer within the lease says it is
alive (``heard``), and so does a matched writer not yet heard at all: a layer slow on its first tick
(imports, JIT) at mission start is waited for, not masked.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.event_handler import SubscriptionEventCallbacks

from cpt_ros.qos import LIVELINESS_LEASE_S

__all__ = ["Liveliness", "behind_reporter"]


class Liveliness:
    """``callbacks(name)`` for a subscription, ``heard(name)`` on each of its messages; ``alive(name)``:
    True while one of its writers is alive. ``now``: the wall clock a message's age is read on
    (seconds; a test passes a clock of its own)."""

    def __init__(self, lease: float = LIVELINESS_LEASE_S, now: Callable[[], float] = time.monotonic):
        self._alive: dict[str, int] = {}
        self._heard: dict[str, float] = {}
        self._subs: dict[str, object] = {}
        self.lease = lease
        self._now = now

    def callbacks(self, name: str) -> SubscriptionEventCallbacks:
        def changed(info) -> None:
            self._alive[name] = int(info.alive_count)

        return SubscriptionEventCallbacks(liveliness=changed)

    def subscribe(self, node, name: str, msg_type, topic: str, callback, qos):
        """``node.create_subscription`` with its liveliness tracked as ``name``."""
        sub = node.create_subscription(msg_type, topic, callback, qos, event_callbacks=self.callbacks(name))
        self._subs[name] = sub
        return sub

    def heard(self, name: str) -> None:
        self._heard[name] = self._now()

    def alive(self, name: str) -> bool:
        if name in self._alive:
            return self._alive[name] > 0
        if name in self._heard:
            return self._now() - self._heard[name] < self.lease
        sub = self._subs.get(name)
        return sub is not None and sub.get_publisher_count() > 0


def behind_reporter(node, diag, alive_wait: float):
    """``LockstepGate``'s ``on_behind`` for a node: count the wait, say it (throttled) with the inputs."""
    from cpt_ros.wire import from_ns

    def report(k_ns: int, names: list[str], waited: float) -> None:
        diag.count("lockstep waits for a live input")
        node.get_logger().warning(f"t={from_ns(k_ns):.2f} s: waiting {waited:.0f} s for {', '.join(names)} "
                                  f"(alive, behind; up to {alive_wait:g} s)", throttle_duration_sec=5.0)

    return report
