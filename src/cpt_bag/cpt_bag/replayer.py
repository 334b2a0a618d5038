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

    @staticmethod
    def plan(reader: BagReader, topics: Iterable[str] | None = None, clock: bool = True) -> list[tuple]:
        """``(topic, message class, recorded QoS offer)`` of each topic to replay, checked without ROS:
        BagError (one line) for an unknown topic, a type not installed here, or a definition other
        than the installed one — before any DDS participant exists."""
        names = list(reader.topics) if topics is None else list(topics)
        reader.require_topics(names)  # BagError for unknown topics
        if clock:
            names = [t for t in names if t != CLOCK_TOPIC]
        out = []
        for t in names:
            info = reader.topics[t]
            cls = reader.message_class(t)  # BagError if the type is not installed here
            if reader.definition_changed(t):
                raise BagError(f"{t} was recorded with another definition of {info.type} than the one "
                               "installed, so subscribers could not decode it; replay the other topics "
                               "(--topics) or re-record with this build (`cpt declare-offline` still reads it)")
            out.append((t, cls, qos_mod.adapt_offer_to_recorded_offers(info.offered_qos_profiles)))
        return out

    def __init__(self, node, reader: BagReader, rate: float = 1.0, topics: Iterable[str] | None = None,
                 clock: bool = True) -> None:
        if rate < 0:
            raise BagError("rate must be >= 0 (0: as fast as possible)")
        self.node, self.reader, self.rate, self.clock = node, reader, float(rate), clock
        planned = self.plan(reader, topics, clock)
        self.topics = [t for t, _cls, _qos in planned]
        self.publishers = {t: node.create_publisher(cls, t, qos_mod.to_rclpy(profile)) for t, cls, profile in planned}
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

    def unmatched(self, min_readers: int) -> list[str]:
        """What still stands before the first message, a phrase each ([] = go): fewer than
        ``min_readers`` readers matched over the replayed topics (/clock not counted), or a reader that
        this node's graph has discovered on one of its topics but that has not matched yet (a volatile
        reader gets nothing sent before it matched; ``cpt_ros.matched``)."""
        from cpt_ros.matched import shortfalls

        pubs = [*self.publishers.values(), *([self._clock_pub] if self._clock_pub is not None else [])]
        expect = {p.topic_name: (0, self.node.count_subscribers(p.topic_name)) for p in pubs}
        out = shortfalls(self.node, expect)
        have = sum(p.get_subscription_count() for p in self.publishers.values())
        if have < min_readers:
            out.insert(0, f"{have}/{min_readers} readers matched on the replayed topics")
        return out

    def wait_for_readers(self, min_readers: int = 1, timeout: float = 30.0, should_stop=lambda: False) -> list[str]:
        """Wait until ``unmatched(min_readers)`` is empty, at most ``timeout`` s; returns what was still
        unmatched then ([] when matched). Matches are made by the middleware's own threads: nothing to spin."""
        end = time.monotonic() + timeout
        while (left := self.unmatched(min_readers)) and time.monotonic() < end and not should_stop():
            time.sleep(0.02)
        return left

    def run(self, delay: float = 0.0, should_stop=lambda: False, progress=None) -> int:
        """Publish everything in log_time order; returns the number of messages published.

        ``delay``: s to wait before the first message, after ``wait_for_readers`` (which is what makes
        a replay lossless; a delay only adds time); ``progress(done, total)``: called as messages go
        out (in s of log time), for an ETA.
        """
        msgs = self.reader.messages(self.topics) if self.topics else iter(())
        first = next(msgs, None)  # streamed: a bag of any size replays in constant memory
        if first is None:
            return 0
        t0 = first.log_time
        self.publish_clock(t0)
        if delay > 0:
            time.sleep(delay)  # the user's own pause (--delay), not a stand-in for matching
            self.publish_clock(t0)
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
