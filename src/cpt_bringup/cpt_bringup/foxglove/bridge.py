"""FoxgloveBridge: a ROS 2 graph's topics as Foxglove WebSocket channels, with foxglove-sdk.

What foxglove_bridge does on a full ROS install, in the shape cpt's recorder has: topics are
discovered periodically; each becomes a channel with message encoding ``cdr`` and a ``ros2msg``
schema named ``pkg/msg/Type`` holding the complete definition (``bag.schema.definition``, what
rosbag2 and cpt's bags store), so the Foxglove app decodes it as it decodes a bag. A ROS
subscription (``raw=True``: the CDR bytes go out untouched, nothing is deserialised) exists only
while at least one client is subscribed to the channel; its QoS is adapted to the publishers'
offers (``bag.qos``), so latched (transient_local) topics — markers, tf_static, the declared
source — arrive when a client subscribes, and their last message is sent again to every later
subscriber. log_time is the node's clock (sim time under /clock) and the server broadcasts that
time (Capability.Time), so Foxglove's timeline follows the mission.

A live view refreshes at display rate: a stream (a volatile topic) goes to the clients at most
``max_rate`` times per wall second (the first message after each gap) — a lockstep mission at 25x real
time publishes odometry and /tf at 250 Hz, and each ``Channel.log`` costs ~0.13 ms (measured, this
machine), which the mission pays on a shared CPU. Latched topics (markers, the declared source) and
a stream's first message always go; ``--record`` is unaffected (its own subscriptions).

In-process topics (``offer`` / ``feed``): a node in the same process hands the bridge its messages
itself, so they cross no middleware. ``cpt launch --foxglove`` runs the bridge in the viz node's
process (``cpt_bringup.nodes.live_view_node``): TF, the markers, the plume and navigation (which the
viz node reads anyway) reach the clients without a second reader of the simulator's odometry, a
/clock reader or a process of their own; the time broadcast is then the viz node's mission time.

The Foxglove server calls the listener from its own thread; subscriptions are made and destroyed
in the ROS executor's thread (``reconcile``), which is what rclpy supports.
"""

from __future__ import annotations

import threading
from collections import Counter
from collections.abc import Callable, Iterable

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks

from cpt_bag import qos as qos_mod
from cpt_bag import schema as schema_mod
from cpt_bag.errors import BagError
from cpt_bringup.foxglove import DEFAULT_MAX_RATE

__all__ = ["FoxgloveBridge", "HIDDEN"]

#: never served: the ROS 2 plumbing topics every node has
HIDDEN = ("/rosout", "/parameter_events")


class _Listener:
    """foxglove.ServerListener: counts the clients subscribed to each channel (called from the server's thread)."""

    def __init__(self, bridge: FoxgloveBridge):
        self.bridge = bridge

    def on_subscribe(self, client, channel) -> None:
        with self.bridge.lock:
            self.bridge.wanted[channel.topic] += 1
            self.bridge.resend.add(channel.topic)

    def on_unsubscribe(self, client, channel) -> None:
        with self.bridge.lock:
            self.bridge.wanted[channel.topic] = max(0, self.bridge.wanted[channel.topic] - 1)


class FoxgloveBridge:
    """Serve the topics ``node`` sees on a Foxglove WebSocket server at ``host:port`` (0 = any free port).

    ``namespace``: only topics under it (e.g. "/auv1"); ``exclude``: topics never served; ``now``:
    the time (ns) messages are logged at and broadcast (default: the node's clock; 0 = not yet known).
    Raises RuntimeError if the server cannot bind.
    """

    def __init__(self, node, host: str = "127.0.0.1", port: int = 8765, namespace: str = "",
                 exclude: Iterable[str] = (), discovery_period: float = 0.5, depth: int = 10,
                 max_rate: float = DEFAULT_MAX_RATE, now: Callable[[], int] | None = None) -> None:
        import foxglove
        from foxglove.websocket import Capability

        self.node = node
        self.namespace = "/" + namespace.strip("/") if namespace.strip("/") else ""
        self.exclude = set(HIDDEN) | {t if t.startswith("/") else "/" + t for t in exclude}
        self.depth = depth
        self.lock = threading.Lock()
        self.wanted: Counter[str] = Counter()
        self.resend: set[str] = set()
        self.channels: dict[str, object] = {}
        self.latched: set[str] = set()
        self.last: dict[str, bytes] = {}
        self.subs: dict[str, object] = {}
        self.types: dict[str, str] = {}
        self.skipped: set[str] = set()
        self.local: set[str] = set()  # fed in-process (``feed``), never subscribed over ROS
        self.now = now or (lambda: node.get_clock().now().nanoseconds)
        self.sent = 0
        self.throttled = 0
        self.min_gap_ns = int(1e9 / max_rate) if max_rate > 0 else 0
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._sent_at: dict[str, int] = {}
        self._foxglove = foxglove
        self.context = foxglove.Context()
        self.server = foxglove.start_server(
            name="cpt", host=host, port=int(port), context=self.context, server_listener=_Listener(self),
            capabilities=[Capability.Time], supported_encodings=["cdr"])
        self.port = self.server.port
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.discover()
        node.create_timer(discovery_period, self.discover, clock=wall)
        node.create_timer(0.05, self.reconcile, clock=wall)

    # -- channels -----------------------------------------------------------------------------------
    def discover(self) -> list[str]:
        """Advertise newly visible topics (that have a publisher and a type installed here)."""
        added = []
        own = self.node.get_fully_qualified_name()
        for name, types in self.node.get_topic_names_and_types():
            if name in self.channels or name in self.exclude or name in self.skipped:
                continue
            if self.namespace and not name.startswith(self.namespace + "/"):
                continue
            if any(part.startswith("_") for part in name.split("/")):
                continue
            infos = [i for i in self.node.get_publishers_info_by_topic(name)
                     if f"{i.node_namespace.rstrip('/')}/{i.node_name}" != own]
            if not infos:
                continue
            offers = [qos_mod.from_rclpy(i.qos_profile) for i in infos]
            if self._advertise(name, schema_mod.normalize_type(types[0]),
                               all(o["durability"] == "transient_local" for o in offers)):
                added.append(name)
        return added

    def _advertise(self, name: str, type_name: str, latched: bool) -> bool:
        from cpt_bag.msgtypes import get_message_class

        try:
            get_message_class(type_name)
            definition = schema_mod.definition(type_name)
        except (ValueError, BagError) as exc:
            self.skipped.add(name)
            self.node.get_logger().warning(f"not serving {name}: {exc}")
            return False
        schema = self._foxglove.Schema(name=type_name, encoding="ros2msg", data=definition.encode())
        self.channels[name] = self._foxglove.Channel(name, schema=schema, message_encoding="cdr", context=self.context)
        self.types[name] = type_name
        if latched:
            self.latched.add(name)
        return True

    # -- in-process topics -------------------------------------------------------------------------------
    def offer(self, topic: str, msg_type, latched: bool = False) -> None:
        """``topic`` (fully qualified) is produced in this process: advertised now, fed by ``feed``."""
        from cpt_bag.msgtypes import type_name

        self.local.add(topic)
        if topic not in self.channels:
            self._advertise(topic, type_name(msg_type), latched)
        elif latched:
            self.latched.add(topic)

    def wants(self, topic: str) -> bool:
        """A client is subscribed to ``topic``."""
        return self.wanted[topic] > 0

    def watching(self) -> bool:
        """Any client is subscribed to anything (so the mission's time is wanted too)."""
        return any(n > 0 for n in self.wanted.values())

    def feed(self, topic: str, msg) -> None:
        """An in-process message (an rclpy message object): serialised only if it will be sent or kept."""
        from rclpy.serialization import serialize_message

        if topic not in self.channels:
            return
        if topic in self.latched:
            self._on_message(topic, serialize_message(msg))
        elif self.wants(topic) and self._due(topic):
            self._send(topic, serialize_message(msg))

    # -- subscriptions (executor thread) ---------------------------------------------------------------
    def reconcile(self) -> None:
        """Subscribe to the topics clients want, drop the rest, resend latched state, broadcast time."""
        from cpt_bag.msgtypes import get_message_class

        with self.lock:
            wanted = {t for t, n in self.wanted.items() if n > 0}
            resend, self.resend = self.resend, set()
        for topic in wanted - set(self.subs) - self.local:
            if topic not in self.channels:
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            offers = [qos_mod.from_rclpy(i.qos_profile) for i in infos]
            # a stream (volatile, one publisher: odometry, /tf, the filaments) keeps its newest message
            # only, so a paced spin (``cpt_ros.node.spin_paced``) takes one per wake-up however fast it goes;
            # a topic many nodes publish (diagnostics) keeps ``depth``
            # (best effort: the writer keeps no acknowledgement state for a view)
            stream = self.min_gap_ns and len(infos) == 1 and topic not in self.latched
            request = qos_mod.adapt_request_to_offers(offers, 1 if stream else self.depth)
            if stream:
                request["reliability"] = "best_effort"
            request = qos_mod.to_rclpy(request)
            self.subs[topic] = self.node.create_subscription(
                get_message_class(self.types[topic]), topic, lambda data, t=topic: self._on_message(t, data),
                request, raw=True, event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
            resend.discard(topic)  # a new transient_local subscription gets the latched sample itself
        for topic in set(self.subs) - wanted:
            self.node.destroy_subscription(self.subs.pop(topic))
        now = self.now()
        for topic in resend:
            if topic in self.last:
                self.channels[topic].log(self.last[topic], log_time=now)
        if now > 0:
            self.server.broadcast_time(now)

    def _due(self, topic: str) -> bool:
        """A stream's message may go now (``max_rate``); counts the ones that may not."""
        if not self.min_gap_ns:
            return True
        now = self._wall.now().nanoseconds
        if now - self._sent_at.get(topic, -self.min_gap_ns) < self.min_gap_ns:
            self.throttled += 1
            return False
        self._sent_at[topic] = now
        return True

    def _on_message(self, topic: str, data: bytes) -> None:
        if topic in self.latched:
            self.last[topic] = data
        elif not self._due(topic):
            return
        self._send(topic, data)

    def _send(self, topic: str, data: bytes) -> None:
        self.channels[topic].log(data, log_time=self.now())
        self.sent += 1

    def close(self) -> None:
        for sub in self.subs.values():
            self.node.destroy_subscription(sub)
        self.subs.clear()
        self.server.stop()
