"""The bag library on its own (no CLI): what BagWriter writes, BagReader reads back, also cut short.

The format in depth (every cpt type, independent readers, the CLI's one-line errors) is
tests/test_bag_format.py's."""

from __future__ import annotations

import pytest

from cpt_bag import BagError, BagReader, BagWriter
from cpt_bag import qos as bag_qos
from cpt_bag.msgtypes import get_message_class, split_type_name, type_name


def _write(path, n: int = 200):
    from std_msgs.msg import String

    with BagWriter(path, chunk_interval=0.5, compression="none") as w:
        for k in range(n):
            w.write_message("/chat", String(data=f"m{k}"), 10**9 + k * 10**8,
                            offered_qos_profiles=[bag_qos.profile(durability="volatile")])


def test_round_trip_keeps_order_times_and_topic_metadata(tmp_path):
    _write(tmp_path / "b.mcap")
    r = BagReader(tmp_path / "b.mcap")
    assert r.recovery is None and r.message_count == 200
    got = [m for m, _ in r.deserialized()]
    assert [m.log_time for m in got] == sorted(m.log_time for m in got)
    assert [msg.data for _, msg in r.deserialized()][:3] == ["m0", "m1", "m2"]
    assert got[0].type == "std_msgs/msg/String" and r.duration == 199 * 10**8


def test_a_cut_bag_reads_a_prefix_and_says_what_was_lost(tmp_path):
    _write(tmp_path / "b.mcap")
    data = (tmp_path / "b.mcap").read_bytes()
    (tmp_path / "t.mcap").write_bytes(data[: len(data) // 2])
    r = BagReader(tmp_path / "t.mcap")
    assert r.recovery is not None and 0 < r.message_count < 200
    full = [m.data for m in BagReader(tmp_path / "b.mcap").messages()]
    assert [m.data for m in r.messages()] == full[: r.message_count]


def test_not_a_bag_is_one_bag_error(tmp_path):
    (tmp_path / "x.mcap").write_text("hello")
    with pytest.raises(BagError):
        BagReader(tmp_path / "x.mcap")


def test_message_type_names():
    assert split_type_name("std_msgs/msg/String") == split_type_name("std_msgs/String") == ("std_msgs", "String")
    cls = get_message_class("std_msgs/msg/String")
    assert type_name(cls) == "std_msgs/msg/String"
    with pytest.raises(ValueError, match="not of the form"):
        split_type_name("String")


def test_a_header_stamp_is_read_from_the_bytes_as_deserialising_reads_it():
    """schema.header_stamp_ns: the stamp of any Header-first type, either CDR byte order, or None."""
    import random
    import struct

    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from cpt_bag.schema import header_stamp_ns

    rng = random.Random(7)
    for _ in range(200):
        o = Odometry()
        o.header.stamp.sec, o.header.stamp.nanosec = rng.randrange(-2**31, 2**31), rng.randrange(10**9)
        o.header.frame_id = "map" * rng.randrange(4)
        data = serialize_message(o)
        assert header_stamp_ns(data) == o.header.stamp.sec * 10**9 + o.header.stamp.nanosec
    big = b"\x00\x00\x00\x00" + struct.pack(">iI", 5, 7) + b"\x00" * 8  # a big-endian CDR message
    assert header_stamp_ns(big) == 5 * 10**9 + 7
    assert header_stamp_ns(data[:11]) is None  # too short for a stamp
    assert header_stamp_ns(b"\x00\x03" + data[2:]) is None  # not plain CDR
    assert header_stamp_ns(data[:8] + struct.pack("<I", 10**9) + data[12:]) is None  # nanosec of a second or more


def test_declare_offline_reads_the_odometry_stamps_without_decoding_it(monkeypatch):
    """Only t_start comes from /nav/odom: its earliest stamp, read from the bytes (the same value as
    decoding every message gave), so no odometry message is deserialised."""
    from pathlib import Path

    import rclpy.serialization

    from cpt_bag.offline import declare_offline

    bag = Path(__file__).resolve().parents[3] / "bags" / "paper_seed1.mcap"
    decoded = []
    real = rclpy.serialization.deserialize_message
    monkeypatch.setattr(rclpy.serialization, "deserialize_message",
                        lambda data, message_type: decoded.append(message_type.__name__) or real(data, message_type))
    res = declare_offline(bag)
    first = min(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                for _, m in BagReader(bag).deserialized(["/nav/odom"]))
    assert res.t_start_s == first / 1e9 and res.declared is not None
    assert decoded.count("Odometry") == BagReader(bag).topics["/nav/odom"].count  # only the reference pass
