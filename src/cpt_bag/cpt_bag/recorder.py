"""Recorder: discover topics on a node's graph and write every message received to a BagWriter.

Subscriptions are generic (``raw=True``: CDR bytes in, no deserialisation) and created with a QoS
compatible with all of a topic's publishers (``qos.adapt_request_to_offers``); the publishers'
offered profiles are stored as ``offered_qos_profiles`` so a replay offers the same QoS.
log_time is the node clock at receipt: sim time when the node uses ``use_sim_time`` and /clock runs.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable

from rclpy.event_handler import SubscriptionEventCallbacks

from . import qos as qos_mod
from .writer import BagWriter

__all__ = ["DEPTH", "Recorder"]

log = logging.getLogger(__name__)


#: subscription history per topic: how far the recorder, at a low CPU priority, may lag a stream
#: without losing a message (the simulator's tick streams keep as many: ``cpt_ros.qos.TICKS``)
DEPTH = 1000

class Recorder:
    """Record ``topics`` (None: every topic found, except hidden ``_``-prefixed ones) from ``node``.

    Call ``discover()`` periodically (new publishers, new topics); ``close()`` writes the summary.
    """

    def __init__(self, node, writer: BagWriter, topics: Iterable[str] | None = None,
                 exclude: Iterable[str] = (), depth: int = DEPTH) -> None:
        self.node = node
        self.writer = writer
        self.topics = None if topics is None else {self._absolute(t) for t in topics}
        self.exclude = {self._absolute(t) for t in exclude}
        self.depth = depth
        self._subs: dict[str, object] = {}
        self._warned: set[str] = set()
        self.received = 0

    def _absolute(self, topic: str) -> str:
        return topic if topic.startswith("/") else "/" + topic

    def discover(self) -> list[str]:
        """Subscribe to newly visible topics; returns the topics added."""
        from cpt_bag.msgtypes import get_message_class

        added = []
        own = self.node.get_fully_qualified_name()
        for name, types in self.node.get_topic_names_and_types():
            if name in self._subs or name in self.exclude:
                continue
            if self.topics is not None and name not in self.topics:
                continue
            if self.topics is None and any(part.startswith("_") for part in name.split("/")):
                continue
            infos = [i for i in self.node.get_publishers_info_by_topic(name)
                     if f"{i.node_namespace.rstrip('/')}/{i.node_name}" != own]
            if not infos:
                continue  # subscribers only: wait until a publisher offers its QoS
            type_name = types[0]
            if len(types) > 1 and name not in self._warned:
                self._warned.add(name)
                log.warning("topic %s has several types %s; recording %s", name, types, type_name)
            try:
                cls = get_message_class(type_name)
            except ValueError as exc:
                if name not in self._warned:
                    self._warned.add(name)
                    self.node.get_logger().warning(f"not recording {name}: {exc}")
                continue
            offers = [qos_mod.from_rclpy(i.qos_profile) for i in infos if i.topic_type == type_name]
            type_hash = next((str(i.topic_type_hash) for i in infos if i.topic_type == type_name), None)
            self.writer.add_topic(name, type_name, offers, type_hash=type_hash or None)
            request = qos_mod.to_rclpy(qos_mod.adapt_request_to_offers(offers, self.depth))
            # no QoS-event handlers: the request is adapted to the offers, and rclpy would add each
            # handler to the wait set on every wake-up of a node that wakes for every message
            self._subs[name] = self.node.create_subscription(
                cls, name, lambda data, topic=name: self._on_message(topic, data), request, raw=True,
                event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
            self.node.get_logger().info(f"recording {name} [{type_name}]")
            added.append(name)
        return added

    def _on_message(self, topic: str, data: bytes) -> None:
        if self.writer.closed:  # spun again after close (in-process use): the bag is complete
            return
        self.writer.write(topic, data, self.node.get_clock().now().nanoseconds)
        self.received += 1

    def close(self) -> None:
        """Write the bag's summary. The subscriptions stay: no callback runs once the spin has ended, and
        they go with the node (``cpt_ros.node.ros_session``, under its teardown watchdog), so a DDS call
        that hangs there never costs the bag."""
        self.writer.close()
