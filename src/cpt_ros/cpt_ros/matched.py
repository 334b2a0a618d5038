"""Matched before it speaks: a node's own endpoints against the matches its graph expects.

Discovery (``count_publishers``, ``count_subscribers``) says that an endpoint exists somewhere in the
graph; it does not say that *this* writer and *that* reader have matched. Each participant discovers
the others on its own schedule, and a reliable volatile reader never gets what its writer sent before
the two matched: a tick, a replayed message or a first command published in that gap is lost, and
only lockstep's re-sent tick used to hide it. So a launcher gives each node the graph's expected
matches (the parameter ``expect_matched``: one ``TOPIC=WRITERS:READERS`` entry per topic, relative
names, resolved by each node with its own namespace and remaps), each node checks its own endpoints
(a publisher's matched readers, a subscription's matched writers) and reports what is still short on
``cpt/ready`` (``qos.EVENTS``: transient_local, so a late reader still gets every node's reports), and the
launcher starts the mission only once every node's report is empty. An endpoint that never matches
is named with its counts and, when a peer that *was* discovered offers or requests a QoS it cannot
match, with the policy (``qos_check_compatible``).

A node started by hand (a vehicle) has no ``expect_matched`` and reports nothing.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

__all__ = ["EXPECT_PARAMETER", "READY_TOPIC", "ReadyLog", "ReadyReport", "attach", "expect_argv", "format_table",
           "parse_table", "shortfalls"]

#: the parameter a launcher sets on every node it starts
EXPECT_PARAMETER = "expect_matched"
#: where a node reports what of its endpoints is not matched yet (std_msgs/String, JSON)
READY_TOPIC = "cpt/ready"
#: s of wall time between two checks while a node is not matched yet; checks stop once it is
CHECK_PERIOD_S = 0.05


def format_table(topics: dict[str, tuple[int, int]]) -> list[str]:
    """``{relative topic: (writers, readers)}`` -> the ``expect_matched`` entries."""
    return [f"{t}={w}:{r}" for t, (w, r) in sorted(topics.items())]


def expect_argv(topics: dict[str, tuple[int, int]]) -> list[str]:
    """``--ros-args`` words giving a node started by hand (a test, a script) its expected matches
    ``{relative topic: (writers, readers)}``, so it reports on ``cpt/ready`` as under ``cpt launch``."""
    return ["-p", f"{EXPECT_PARAMETER}:={json.dumps(format_table(topics))}"]


def parse_table(entries: list[str]) -> dict[str, tuple[int, int]]:
    """The ``expect_matched`` entries -> ``{topic: (writers, readers)}``; ValueError names a bad entry."""
    out: dict[str, tuple[int, int]] = {}
    for e in entries:
        if not e:
            continue
        topic, sep, counts = e.rpartition("=")
        w, sep2, r = counts.partition(":")
        if not (sep and sep2 and topic and w.isdigit() and r.isdigit()):
            raise ValueError(f"{EXPECT_PARAMETER}: {e!r} is not TOPIC=WRITERS:READERS (e.g. nav/odom=1:5)")
        out[topic] = (int(w), int(r))
    return out


@dataclass(frozen=True)
class _Short:
    topic: str
    side: str  # "readers" (a publisher of this node) or "writers" (a subscription of this node)
    have: int
    want: int


def _resolve(node, expect: dict[str, tuple[int, int]]) -> dict[str, tuple[int, int]]:
    out = {}
    for topic, counts in expect.items():
        try:
            out[node.resolve_topic_name(topic)] = counts
        except Exception:  # noqa: BLE001 - an unresolvable name is simply not one of this node's topics
            continue
    return out


def _shorts(node, expect: dict[str, tuple[int, int]], require_readers: bool) -> list[_Short]:
    out = []
    have_subs = set()
    for pub in node.publishers:
        want = expect.get(pub.topic_name, (0, 0))[1]
        if want and (n := pub.get_subscription_count()) < want:
            out.append(_Short(pub.topic_name, "readers", n, want))
    for sub in node.subscriptions:
        have_subs.add(sub.topic_name)
        want = expect.get(sub.topic_name, (0, 0))[0]
        if want and (n := sub.get_publisher_count()) < want:
            out.append(_Short(sub.topic_name, "writers", n, want))
    if require_readers:  # a recorder: one subscription per expected topic that has writers
        out += [_Short(t, "writers", 0, w) for t, (w, _r) in sorted(expect.items()) if w and t not in have_subs]
    return out


def _why(node, s: _Short) -> str:
    """Why a short endpoint is short, when the graph tells: a discovered peer whose QoS cannot match.
    Both profiles are taken from the graph, so both are in the same (rmw) form."""
    from rclpy.qos import QoSCompatibility, qos_check_compatible

    try:
        pubs = node.get_publishers_info_by_topic(s.topic)
        subs = node.get_subscriptions_info_by_topic(s.topic)
    except Exception:  # noqa: BLE001 - the graph query is only a hint
        return ""
    own = node.get_fully_qualified_name()

    def name(info) -> str:
        return f"{info.node_namespace.rstrip('/')}/{info.node_name}"

    mine, peers = (pubs, subs) if s.side == "readers" else (subs, pubs)
    for m in (i for i in mine if name(i) == own):
        for peer in (i for i in peers if name(i) != own):
            pair = (m, peer) if s.side == "readers" else (peer, m)
            compat, reason = qos_check_compatible(pair[0].qos_profile, pair[1].qos_profile)
            if compat == QoSCompatibility.ERROR:
                return f" (incompatible QoS with {name(peer)}: {reason.strip().rstrip(';')})"
    return ""


def shortfalls(node, expect: dict[str, tuple[int, int]], require_readers: bool = False) -> list[str]:
    """What of ``node``'s endpoints has fewer matches than ``expect`` (resolved topic names) asks, one
    phrase each ("/nav/odom: 3/5 readers matched"); [] when all are matched."""
    return [f"{s.topic}: {s.have}/{s.want} {s.side} matched{_why(node, s)}"
            for s in _shorts(node, expect, require_readers)]


class ReadyReport:
    """Checks a node's matches every ``CHECK_PERIOD_S`` of wall time and publishes each change on
    ``cpt/ready`` until all are matched (then the checks stop: a peer that dies later is the
    liveliness checks' business, ``cpt_ros.liveliness``)."""

    def __init__(self, node, expect: dict[str, tuple[int, int]], require_readers: bool = False):
        from rclpy.clock import Clock, ClockType
        from std_msgs.msg import String

        from cpt_ros.qos import EVENTS

        self.node = node
        self.expect = _resolve(node, expect)
        self.require_readers = require_readers
        self._String = String
        # EVENTS, not LATCHED: every node writes on this one topic, and a reader that keeps one message
        # (keep-last 1, an unkeyed type) loses the reports of all writers but the last one to arrive
        self.pub = node.create_publisher(String, READY_TOPIC, EVENTS)
        self.last: list[str] | None = None
        self.timer = node.create_timer(CHECK_PERIOD_S, self.check, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.check()

    @property
    def ready(self) -> bool:
        return self.last == []

    def check(self) -> None:
        if self.ready:
            return
        now = shortfalls(self.node, self.expect, self.require_readers)
        if now != self.last:
            self.last = now
            self.pub.publish(self._String(data=json.dumps({"node": self.node.get_fully_qualified_name(),
                                                           "short": now})))
        if not now:
            self.timer.cancel()


class ReadyLog:
    """The reader of the ``ReadyReport``s on ``cpt/ready``: each node's latest report of its own
    endpoints not matched yet (a malformed report is no report). The launcher waits on it before a
    mission starts; a test that sends one message into a node process does too (``wait``): the
    test's writer seeing the node's reader (``get_subscription_count``) says nothing of the reader
    having matched the writer, and a reliable volatile reader drops what came before its match."""

    def __init__(self) -> None:
        self.short: dict[str, list[str]] = {}

    @classmethod
    def subscribe(cls, node) -> ReadyLog:
        """A log fed by a subscription of ``node`` to its (relative) ``cpt/ready``."""
        from std_msgs.msg import String

        from cpt_ros.qos import EVENTS

        log = cls()
        node.create_subscription(String, READY_TOPIC, log, EVENTS)
        return log

    def __call__(self, msg) -> None:
        try:
            report = json.loads(msg.data)
            self.short[str(report["node"])] = [str(x) for x in report["short"]]
        except (json.JSONDecodeError, KeyError, TypeError):
            pass

    def of(self, node: str) -> list[str] | None:
        """What ``node`` (fully qualified, or its last part) last said is short; None before any report."""
        name = node if node in self.short else next((n for n in self.short if n.endswith("/" + node)), None)
        return None if name is None else list(self.short[name])

    def ready(self, node: str) -> bool:
        return self.of(node) == []

    def wait(self, node: str, step=None, **kw) -> None:
        """``cpt_ros.waits.wait_until`` ``ready(node)``."""
        from cpt_ros.waits import wait_until

        wait_until(lambda: self.ready(node), f"{node}'s expected endpoints matched", step,
                   detail=lambda: self.of(node) or "no report yet", **kw)


def attach(node, require_readers: bool = False) -> ReadyReport | None:
    """Declare ``expect_matched`` on ``node`` and, when it is set, start its ``ReadyReport``; SystemExit
    (a one-line error) for a malformed entry."""
    from cpt_ros.params import descriptor

    entries = node.declare_parameter(EXPECT_PARAMETER, [""], descriptor(
        EXPECT_PARAMETER, [""], "Set by cpt launch: the graph's expected matches, TOPIC=WRITERS:READERS per topic; "
        "the node reports on cpt/ready what of its own endpoints is not matched yet ([''] = no report).",
        None)).value
    try:
        expect = parse_table(list(entries))
    except ValueError as exc:
        raise SystemExit(f"{node.get_name()}: invalid parameter {exc}") from None
    return ReadyReport(node, expect, require_readers) if expect else None
