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
