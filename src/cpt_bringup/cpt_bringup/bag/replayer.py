"""Replayer: republish a bag with its recorded QoS and drive /clock from its log_time.

Each topic's publisher offers the recorded ``offered_qos_profiles`` (``qos.adapt_offer_to_recorded_offers``,
as rosbag2 does), so e.g. the transient_local /cpt/declared_source stays latched. /clock follows
log_time, paced at ``rate`` × real time (0: as fast as possible, order kept), so live nodes with
``use_sim_time`` run on the bag's time. A recorded /clock topic is replaced by the generated one
unless ``clock`` is off.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterable

from . import qos as qos_mod
from .errors import BagError
from .reader import BagReader

__all__ = ["Replayer"]

CLOCK_TOPIC = "/clock"


class Replayer:
    """Publish the messages of ``reader`` (``topics``: a subset) from ``node``."""

    def __init__(self, node, reader: BagReader, rate: float = 1.0, topics: Iterable[str] | None = None,
                 clock: bool = True) -> None:
        if rate < 0:
            raise BagError("rate must be >= 0 (0: as fast as possible)")
        self.node, self.reader, self.rate, self.clock = node, reader, float(rate), clock
        self.topics = list(reader.topics) if topics is None else list(topics)
        reader.require_topics(self.topics)  # BagError for unknown topics
        if clock:
            self.topics = [t for t in self.topics if t != CLOCK_TOPIC]
        self.publishers = {}
        for t in self.topics:
            info = reader.topics[t]
            cls = reader.message_class(t)  # BagError if the type is not installed here
            if reader.definition_changed(t):
                raise BagError(f"{t} was recorded with another definition of {info.type} than the one "
                               "installed, so subscribers could not decode it; replay the other topics "
                               "(--topics) or re-record with this build (`cpt declare-offline` still reads it)")
            profile = qos_mod.adapt_offer_to_recorded_offers(info.offered_qos_profiles)
            self.publishers[t] = node.create_publisher(cls, t, qos_mod.to_rclpy(profile))
        self._clock_pub = None
        if clock:
            from rclpy.qos import QoSProfile
            from rosgraph_msgs.msg import Clock

            self._clock_msg = Clock
            self._clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, QoSProfile(depth=100))
        self.published = 0

    def publish_clock(self, t_ns: int) -> None:
        if self._clock_pub is None:
            return
        msg = self._clock_msg()
        msg.clock.sec, msg.clock.nanosec = divmod(int(t_ns), 1_000_000_000)
        self._clock_pub.publish(msg)

    def run(self, delay: float = 0.0, should_stop=lambda: False, progress=None) -> int:
        """Publish everything in log_time order; returns the number of messages published.

        ``delay``: s to wait after creating the publishers (discovery) before the first message;
        ``progress(done, total)``: called as messages go out (in s of log time), for an ETA.
        """
        msgs = self.reader.messages(self.topics) if self.topics else iter(())
        first = next(msgs, None)  # streamed: a bag of any size replays in constant memory
        if first is None:
            return 0
        t0 = first.log_time
        self.publish_clock(t0)
        if delay > 0:
            time.sleep(delay)
            self.publish_clock(t0)  # again, for subscribers matched during the delay
        wall0 = time.monotonic()
        last_clock = t0
        span = max(0, self.reader.end_time - t0) / 1e9  # the bag's log-time span (the messages are streamed)
        for m in itertools.chain([first], msgs):
            if should_stop():
                break
            if self.rate > 0:
                wait = wall0 + (m.log_time - t0) / 1e9 / self.rate - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
            if m.log_time > last_clock:
                self.publish_clock(m.log_time)
                last_clock = m.log_time
            self.publishers[m.topic].publish(m.data)
            self.published += 1
            if progress is not None:
                progress((m.log_time - t0) / 1e9, span)
        return self.published

    def wait_for_acks(self, timeout: float = 2.0) -> None:
        """Give reliable subscribers the chance to receive the last messages before we exit."""
        from rclpy.duration import Duration

        for pub in self.publishers.values():
            try:
                pub.wait_for_all_acked(Duration(seconds=timeout))
            except Exception:  # noqa: BLE001 - best effort publishers have nothing to ack
                pass
