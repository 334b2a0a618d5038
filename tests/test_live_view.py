"""The live view's one process (``cpt_live_view_node``): the Foxglove bridge is a tap of the viz node,
so TF, the markers and navigation reach a client with no middleware hop and no second reader of
odometry; topics fed in-process are never subscribed over ROS."""

from __future__ import annotations

import json
import struct
import threading

import pytest

from cpt_bringup import graph as G
from cpt_ros.waits import DEADLINE_S, wait_until

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")
OP_MESSAGE_DATA, OP_TIME = 0x01, 0x02


def test_the_bridge_runs_in_the_viz_process_when_both_are_in_the_graph(tmp_path):
    from cpt_mission.scenario import load_scenario

    scenario = load_scenario("paper", [])
    fox = ("127.0.0.1", 0)
    units = dict(G.Graph(scenario, 1, tmp_path, 111, foxglove=fox, record="x.mcap").units())
    assert units["viz"] == G.LIVE_VIEW and "foxglove" not in units and units["recorder"] == (G.RECORDER,)
    composed = dict(G.Graph(scenario, 1, tmp_path, 111, foxglove=fox, composed=True).units())
    assert composed["viz"] == G.LIVE_VIEW and "foxglove" not in composed
    alone = dict(G.Graph(scenario, 1, tmp_path, 111, foxglove=fox, viz=False).units())
    assert alone["foxglove"] == (G.FOXGLOVE,) and "viz" not in alone  # --no-viz --foxglove: the bridge alone
    assert "foxglove" not in dict(G.Graph(scenario, 1, tmp_path, 111).units())


class _Tap:
    def __init__(self):
        self.offered, self.fed, self.want = {}, [], set()

    def offer(self, topic, msg_type, latched):
        self.offered[topic] = (msg_type.__name__, latched)

    def wants(self, topic):
        return topic in self.want

    def watching(self):
        return bool(self.want)

    def feed(self, topic, msg):
        self.fed.append((topic, msg))


def _spin_until(executor, cond, what: str) -> None:
    """Spin until ``cond()`` under the shared deadline (``cpt_ros.waits``), failing with ``what``."""
    wait_until(cond, what, lambda: executor.spin_once(timeout_sec=0.05))


def test_a_viz_tap_gets_tf_and_navigation_only_while_it_wants_them(ros_context):
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from cpt_ros.qos import RELIABLE
    from cpt_viz.nodes.viz_node import VizNode

    viz = VizNode(context=ros_context)
    src = Node("nav_source", context=ros_context)
    pub = src.create_publisher(Odometry, "nav/odom", RELIABLE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(viz)
    ex.add_node(src)
    tap = _Tap()
    try:
        viz.add_tap(tap)
        assert tap.offered["/tf"] == ("TFMessage", False) and tap.offered["/nav/odom"] == ("Odometry", False)
        assert tap.offered["/tf_static"] == ("TFMessage", True) and tap.offered["/cpt/markers"] == ("MarkerArray", True)
        assert {t for t, _ in tap.fed} == {"/tf_static", "/cpt/markers"}  # the latched state at once
        viz.watch()
        assert viz.nav_sub is None  # nobody watches: no reader of navigation at all
        tap.want = {"/tf", "/nav/odom"}
        viz.watch()
        assert viz.nav_sub is not None
        _spin_until(ex, lambda: viz.nav_sub.get_publisher_count() > 0, "the navigation reader matched")
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = "map", "base_link"
        msg.header.stamp.sec, msg.header.stamp.nanosec = 130, 500_000_000
        msg.pose.pose.position.x, msg.pose.pose.position.y = 12.5, -3.25
        msg.pose.pose.orientation.w = 1.0
        tap.fed.clear()
        pub.publish(msg)
        _spin_until(ex, lambda: {"/tf", "/nav/odom"} <= {t for t, _ in tap.fed}, "/tf and /nav/odom fed to the tap")
        fed = dict(tap.fed)
        tf = fed["/tf"].transforms[0]
        assert (tf.header.frame_id, tf.child_frame_id) == ("map", "base_link")
        assert (tf.transform.translation.x, tf.transform.translation.y) == (12.5, -3.25)
        assert fed["/nav/odom"].pose.pose.position.x == 12.5
        assert viz.mission_time_ns() == 130_500_000_000  # the bridge's clock: the newest navigation stamp
        tap.want = set()
        viz.watch()
        assert viz.nav_sub is None
    finally:
        ex.shutdown()
        viz.destroy_node()
        src.destroy_node()


def test_the_bridge_serves_fed_topics_without_a_ros_subscription(ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String
    from websockets.sync.client import connect

    from cpt_bringup.foxglove.bridge import FoxgloveBridge

    node = Node("bridge_test", context=ros_context)
    bridge = FoxgloveBridge(node, port=0, now=lambda: 123 * 10**9, max_rate=0)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    bridge.offer("/state", String, latched=True)
    bridge.offer("/stream", String)
    bridge.feed("/state", String(data="latched"))
    bridge.feed("/stream", String(data="nobody wants me"))
    assert bridge.sent == 1  # the latched one (kept for later clients); the stream had no client
    got: dict[str, list] = {"data": [], "time": []}
    stop = threading.Event()

    def client():
        with connect(f"ws://127.0.0.1:{bridge.port}", subprotocols=["foxglove.sdk.v1"], open_timeout=5) as ws:
            channels = {}
            while not {"/state", "/stream"} <= channels.keys():
                msg = json.loads(ws.recv(timeout=DEADLINE_S))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            assert channels["/stream"]["schemaName"] == "std_msgs/msg/String"
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": channels["/state"]["id"]}, {"id": 2, "channelId": channels["/stream"]["id"]}]}))
            while not stop.is_set():
                try:
                    frame = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                if isinstance(frame, bytes) and frame[0] == OP_MESSAGE_DATA:
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    got["data"].append((sub, log_time, frame[13:]))
                elif isinstance(frame, bytes) and frame[0] == OP_TIME:
                    got["time"].append(struct.unpack_from("<Q", frame, 1)[0])

    th = threading.Thread(target=client, daemon=True)
    th.start()
    try:
        _spin_until(ex, lambda: bridge.wants("/stream") and bridge.wants("/state"), "the client subscribed")
        _spin_until(ex, lambda: any(s == 1 for s, _, _ in got["data"]), "the latched state resent")
        bridge.feed("/stream", String(data="hello"))
        _spin_until(ex, lambda: any(s == 2 for s, _, _ in got["data"]) and got["time"], "the stream and the time")
        assert not bridge.subs  # fed in-process: no ROS subscription was made for either
        from rclpy.serialization import deserialize_message

        stream = [deserialize_message(d, String).data for s, _, d in got["data"] if s == 2]
        assert stream == ["hello"] and all(t == 123 * 10**9 for _, t, _ in got["data"])
        assert set(got["time"]) == {123 * 10**9}
    finally:
        stop.set()
        th.join(5)
        bridge.close()
        ex.shutdown()
        node.destroy_node()

