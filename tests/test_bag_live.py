"""Record and replay against live processes: cpt record closes cleanly on SIGINT and survives kill -9;
cpt replay republishes in order with the recorded QoS and drives /clock from log_time."""

from __future__ import annotations

import signal
import sys
import time

import pytest

from cpt_bag import BagError, BagReader, BagWriter
from cpt_bag import qos as bag_qos
from cpt_bag.offline import scenario_of
from cpt_bringup import procs
from cpt_ros.waits import DEADLINE_S, wait_until

PUBLISHER = """
import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from cpt_ros import discovery
discovery.init()
node = rclpy.create_node("cpt_test_bag_publisher")
seq = node.create_publisher(PointStamped, "/cpt_test/seq", QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
latched = node.create_publisher(String, "/cpt_test/latched", QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
latched.publish(String(data="latched"))
count = [0]
def tick():
    m = PointStamped()
    m.header.stamp = node.get_clock().now().to_msg()
    m.point.x = float(count[0])
    count[0] += 1
    seq.publish(m)
node.create_timer(0.02, tick)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""


#: the recorder's --chunk-interval (its default): s of log time after which it closes a chunk
CHUNK_INTERVAL_S = 1.0


def _record(spawn, tmp_path, *extra: str, messages: int = 40, chunks: int = 1):
    """A recorder on the publisher's topics, once the bag on disk holds more than ``messages`` of
    /cpt_test/seq in at least ``chunks`` complete chunks (what it has flushed: a stop loses none of it)."""
    bag = tmp_path / "live.mcap"
    spawn([sys.executable, "-c", PUBLISHER])
    log = open(tmp_path / "record.log", "w+")  # noqa: SIM115 - read back below
    rec = spawn([procs.executable("cpt"), "record", str(bag), "/cpt_test/seq", "/cpt_test/latched", "--wall-time",
                 "--discovery-period", "0.2", "--chunk-interval", str(CHUNK_INTERVAL_S), *extra],
                stdout=log, stderr=log)

    def said(*lines: str) -> bool:
        log.seek(0)
        text = log.read()
        return all(line in text for line in lines)

    wait_until(lambda: said("recording /cpt_test/seq", "recording /cpt_test/latched"), "the recorder subscribed",
               procs=[rec], detail=lambda: (log.seek(0), log.read())[1])
    wait_until(lambda: len(_flushed(bag)) > messages and len(_chunk_log_times(bag)) >= chunks,
               f"more than {messages} messages in {chunks} chunk(s) flushed to {bag.name}", lambda: time.sleep(0.2),
               procs=[rec])
    return bag, rec, log


def _counters(reader: BagReader) -> list[int]:
    return [int(m.point.x) for _, m in reader.deserialized(["/cpt_test/seq"])]


def _flushed(bag) -> list[int]:
    """The counters the bag on disk holds so far (its complete chunks: a recorder writes one at a time)."""
    try:
        return _counters(BagReader(bag))
    except BagError:  # not even the header yet
        return []


def _chunk_log_times(bag) -> list[list[int]]:
    """The log times of each complete chunk's messages, in file order (mcap's stream reader; the file's
    cut end, if any, ends the walk)."""
    from mcap.exceptions import McapError
    from mcap.reader import breakup_chunk
    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader

    out = []
    try:
        with open(bag, "rb") as f:
            for rec in StreamReader(f, emit_chunks=True).records:
                if isinstance(rec, Chunk):
                    out.append([m.log_time for m in breakup_chunk(rec) if isinstance(m, Message)])
    except (OSError, McapError):
        pass
    return out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_record_closes_the_bag_with_statistics_on_sigint_or_sigterm(spawn, tmp_path, sig):
    bag, rec, log = _record(spawn, tmp_path, "--scenario", "paper", "--set", "declare.eps_t=4.0")
    rec.send_signal(sig)
    assert rec.wait(timeout=DEADLINE_S) == 0
    r = BagReader(bag)
    assert r.recovery is None and r.has_summary
    assert r.statistics.message_count == r.message_count == sum(1 for _ in r.messages()) > 40
    seq = _counters(r)
    assert seq == list(range(seq[0], seq[0] + len(seq)))  # nothing dropped, in order
    assert [m.data for _, m in r.deserialized(["/cpt_test/latched"])] == ["latched"]
    assert r.topics["/cpt_test/latched"].offered_qos_profiles[0]["durability"] == "transient_local"
    assert r.topics["/cpt_test/seq"].offered_qos_profiles[0]["reliability"] == "reliable"
    assert r.topics["/cpt_test/seq"].type_hash.startswith("RIHS01_")
    assert scenario_of(r)["declare"]["eps_t"] == 4.0  # the scenario travels with the bag


def test_kill_9_of_the_recorder_loses_only_its_open_chunk_under_a_second_of_log_time(spawn, tmp_path):
    """A kill -9 loses the open chunk and nothing else: every message flushed before is read back, in
    order. The loss is bounded in the bag's own log time, not the wall's: each chunk the recorder
    closed holds, but for the message that closed it, less than --chunk-interval of log time after its
    first (it is closed by the first message logged that late, or earlier by the wall-time flush), so
    the open chunk it never closed held less than that too."""
    bag, rec, log = _record(spawn, tmp_path, chunks=2)
    before = _flushed(bag)
    rec.kill()
    rec.wait(timeout=DEADLINE_S)
    r = BagReader(bag)
    assert r.recovery is not None and not r.has_summary
    seq = _counters(r)
    assert len(seq) > 40 and seq == list(range(seq[0], seq[0] + len(seq)))
    assert seq[:len(before)] == before, r.recovery.describe()  # nothing it had flushed is lost
    chunks = _chunk_log_times(bag)
    assert len(chunks) >= 2 and sum(map(len, chunks)) == r.message_count, r.recovery.describe()
    for times in chunks:
        assert times == sorted(times)
        assert times[-2 if len(times) > 1 else -1] - times[0] < CHUNK_INTERVAL_S * 1e9, (times, r.recovery.describe())


def _replay_bag(path, n: int = 50, t0_s: float = 100.0):
    from geometry_msgs.msg import PointStamped
    from rosgraph_msgs.msg import Clock

    latched = [bag_qos.profile(depth=1, durability="transient_local")]
    with BagWriter(path) as w:
        src = PointStamped()
        src.point.x = 20.5
        w.write_message("/cpt/declared_source", src, int(t0_s * 1e9), offered_qos_profiles=latched)
        for k in range(n):
            t = int((t0_s + 0.02 * k) * 1e9)
            m = PointStamped()
            m.point.x = float(k)
            w.write_message("/cpt_test/seq", m, t, offered_qos_profiles=[bag_qos.profile(depth=10)])
            c = Clock()
            c.clock.sec = 1  # a recorded /clock that replay must replace with log_time
            w.write_message("/clock", c, t)
    return [int((t0_s + 0.02 * k) * 1e9) for k in range(n)]


def test_replay_publishes_in_order_with_recorded_qos_and_clock_from_log_time(ros_context, spawn, tmp_path):
    from geometry_msgs.msg import PointStamped
    from rclpy import create_node
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    log_times = _replay_bag(tmp_path / "r.mcap")
    node = create_node("cpt_test_replay_sub", context=ros_context)
    seq, clock, declared, offered = [], [], [], {}
    node.create_subscription(PointStamped, "/cpt_test/seq", lambda m: seq.append(m.point.x),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(PointStamped, "/cpt/declared_source", lambda m: declared.append(m.point.x),
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec),
                             QoSProfile(depth=100))
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    # the replay waits until this subscriber's two readers of the replayed topics have matched (no fixed
    # --delay: a fresh-clone suite's first graph tests once saw 3 s miss the first three messages)
    player = spawn([procs.executable("cpt"), "replay", str(tmp_path / "r.mcap"), "--rate", "1", "--wait-readers", "2",
                    "--wait-timeout", "120"])

    def step():
        ex.spin_once(timeout_sec=0.02)
        if not offered:
            for info in node.get_publishers_info_by_topic("/cpt/declared_source"):
                offered["durability"] = info.qos_profile.durability.name
                offered["reliability"] = info.qos_profile.reliability.name

    # the replay's end, and every message it sent received (a failed replay: its exit code says why)
    wait_until(lambda: player.poll() is not None and (len(seq) >= 50 or player.returncode != 0),
               "the replay's end and its 50 messages", step, deadline_s=120 + DEADLINE_S, detail=lambda: len(seq))
    node.destroy_node()
    assert player.returncode == 0, player.stderr.read()
    assert seq == [float(k) for k in range(50)], (player.stdout.read(), player.stderr.read())
    assert declared == [20.5]
    assert offered == {"durability": "TRANSIENT_LOCAL", "reliability": "RELIABLE"}
    assert clock and clock == sorted(clock) and set(clock) <= set(log_times)
    assert clock[0] == log_times[0] and clock[-1] == log_times[-1]
