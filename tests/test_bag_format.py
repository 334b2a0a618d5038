"""Bag format: rosbag2-compatible MCAP that independent readers decode; round trips; truncation; bad input."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from cpt_bag import BagError, BagReader, BagWriter, schema
from cpt_bag import qos as bag_qos
from cpt_bringup.cli.main import main as cpt_main


def cpt_samples() -> dict[str, object]:
    """One message of every type cpt uses, keyed by topic, with non-default values."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PointStamped, TwistStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Image
    from std_msgs.msg import String

    import cpt_interfaces.msg as m

    odom = Odometry(child_frame_id="base_link")
    odom.header.frame_id, odom.header.stamp.sec = "map", 7
    odom.pose.pose.position.x, odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = 12.5, 0.6, 0.8
    odom.pose.covariance[0] = 0.01
    cur = TwistStamped()
    cur.header.stamp.sec, cur.twist.linear.x, cur.twist.linear.y = 7, 2.0, -0.1
    conc = m.Concentration(concentration=1.5e9, variance=0.25)
    conc.header.stamp.nanosec = 500
    guid = m.GuidanceCommand(behavior="maintain_plume", active=True, heading=-1.25, speed=2.0)
    lcdp = m.Lcdp()
    lcdp.header.stamp.sec, lcdp.point.x, lcdp.point.y = 42, 21.5, -0.75
    siz = m.SourceIdentificationZone(x_min=1.0, x_max=2.0, y_min=-1.0, y_max=1.0, diameter=2.236, eps_t=6.0,
                                     declared=True)
    siz.lcdps = [lcdp.point, lcdp.point]
    siz.source.x = 20.25
    pt = PointStamped()
    pt.header.frame_id, pt.point.x, pt.point.y = "map", 20.1, 0.3
    diag = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.WARN, name="sim", message="slow",
                                                    values=[KeyValue(key="rtf", value="0.9")])])
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 9, 100
    img = Image(height=2, width=3, encoding="rgb8", step=9, data=bytes(range(18)))
    ver = m.SourceVerification(verified=True, confidence=0.9, blob_area_px=1200)
    ver.pattern_rgb = [255, 60, 0]
    return {"/nav/odom": odom, "/sensors/current": cur, "/sensors/fluorometer": conc, "/cpt/guidance": guid,
            "/cpt/active_behavior": String(data="find_plume"), "/cpt/lcdp": lcdp, "/cpt/siz": siz,
            "/cpt/declared_source": pt, "/diagnostics": diag, "/clock": clock, "/camera/image_raw": img,
            "/cpt/verification": ver}


def write_samples(path: Path, repeats: int = 3, step_ns: int = 100_000_000, **kw) -> dict[str, object]:
    samples = cpt_samples()
    with BagWriter(path, **kw) as w:
        for k in range(repeats):
            for i, (topic, msg) in enumerate(samples.items()):
                qos = [bag_qos.profile(durability="transient_local" if topic == "/cpt/declared_source" else "volatile")]
                w.write_message(topic, msg, 10**9 + k * step_ns + i, offered_qos_profiles=qos)
    return samples


def test_every_cpt_message_type_round_trips_through_the_bag(tmp_path):
    samples = write_samples(tmp_path / "b.mcap")
    r = BagReader(tmp_path / "b.mcap")
    assert r.recovery is None and r.has_summary and r.profile == "ros2"
    got = {}
    for bm, msg in r.deserialized():
        got.setdefault(bm.topic, []).append(msg)
    assert set(got) == set(samples)
    for topic, msg in samples.items():
        assert got[topic] == [msg] * 3, topic
    assert r.statistics.message_count == 3 * len(samples) == r.message_count == sum(map(len, got.values()))


def test_channels_carry_rosbag2_metadata_schema_and_header_stamp(tmp_path):
    write_samples(tmp_path / "b.mcap")
    r = BagReader(tmp_path / "b.mcap")
    odom = r.topics["/nav/odom"]
    assert odom.type == "nav_msgs/msg/Odometry" and odom.message_encoding == "cdr"
    assert odom.schema_encoding == "ros2msg"
    assert odom.type_hash == "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"
    assert "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" in odom.definition
    assert odom.definition.startswith(schema._msg_text("nav_msgs/msg/Odometry"))  # comments kept
    assert odom.offered_qos_profiles[0]["reliability"] == "reliable"
    assert r.topics["/cpt/declared_source"].offered_qos_profiles[0]["durability"] == "transient_local"
    first = next(r.messages(["/nav/odom"]))
    assert first.publish_time == 7 * 10**9 and first.log_time == 10**9  # header stamp vs receipt
    clock = next(r.messages(["/clock"]))
    assert clock.publish_time == clock.log_time  # no header: publish_time = log_time


def test_offered_qos_profiles_yaml_is_jazzy_layout_and_parses_back():
    text = bag_qos.dump_offered_qos_profiles([bag_qos.profile(depth=5, durability="transient_local")])
    assert text.splitlines()[:4] == ["- history: keep_last", "  depth: 5", "  reliability: reliable",
                                     "  durability: transient_local"]
    assert "  deadline:\n    sec: 9223372036\n    nsec: 854775807" in text
    assert bag_qos.parse_offered_qos_profiles(text)[0]["durability"] == "transient_local"
    legacy = text.replace("keep_last", "1").replace("reliable", "1").replace("transient_local", "1")
    assert bag_qos.parse_offered_qos_profiles(legacy)[0]["durability"] == "transient_local"
    q = bag_qos.to_rclpy(bag_qos.parse_offered_qos_profiles(text)[0])
    assert q.depth == 5 and q.durability.name == "TRANSIENT_LOCAL"
    assert bag_qos.from_rclpy(q)["durability"] == "transient_local"


def test_rosbags_anyreader_decodes_every_message_from_the_bags_own_definitions(tmp_path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    samples = write_samples(tmp_path / "b.mcap")
    r = BagReader(tmp_path / "b.mcap")
    with AnyReader([tmp_path / "b.mcap"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as ar:
        assert "cpt_interfaces/msg/Lcdp" in ar.typestore.fielddefs  # learnt from the bag's ros2msg schema
        counts: dict[str, int] = {}
        for conn, _t, raw in ar.messages():
            msg = ar.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/cpt/lcdp":
                assert (msg.header.stamp.sec, msg.point.x) == (42, 21.5)
            if conn.topic == "/camera/image_raw":
                assert bytes(msg.data) == bytes(range(18))
        for t, info in r.topics.items():  # RIHS01 recomputed by rosbags from the text equals ours
            assert ar.typestore.hash_rihs01(info.type) == info.type_hash, t
    assert counts == {t: r.statistics.channel_message_counts[i.channel_id] for t, i in r.topics.items()}
    assert set(counts) == set(samples)


def test_mcap_ros2_reader_decodes_every_message(tmp_path):
    from mcap_ros2.reader import read_ros2_messages

    samples = write_samples(tmp_path / "b.mcap")
    r = BagReader(tmp_path / "b.mcap")
    n = 0
    for m in read_ros2_messages(str(tmp_path / "b.mcap")):
        n += 1
        if m.channel.topic == "/cpt/guidance":
            assert m.ros_msg.behavior == "maintain_plume" and m.ros_msg.heading == -1.25
        if m.channel.topic == "/nav/odom":
            assert m.ros_msg.pose.pose.position.x == 12.5
    assert n == r.statistics.message_count == 3 * len(samples)


def test_chunks_close_every_chunk_interval_of_log_time(tmp_path):
    write_samples(tmp_path / "b.mcap", repeats=50, step_ns=100_000_000, chunk_interval=1.0)  # 5 s of log time
    r = BagReader(tmp_path / "b.mcap")
    assert r.statistics.chunk_count >= 5


def _truncate(src: Path, dst: Path, size: int) -> Path:
    dst.write_bytes(src.read_bytes()[:size])
    return dst


def test_truncated_bag_reads_up_to_its_last_complete_chunk(tmp_path):
    write_samples(tmp_path / "b.mcap", repeats=50, chunk_interval=1.0, compression="none")
    full = BagReader(tmp_path / "b.mcap")
    data = (tmp_path / "b.mcap").read_bytes()
    cut = data.rfind(b"\x06", 0, int(len(data) * 0.7)) + 40  # inside some chunk record
    r = BagReader(_truncate(tmp_path / "b.mcap", tmp_path / "t.mcap", cut))
    assert r.recovery is not None and not r.has_summary
    assert 0 < r.message_count < full.message_count
    got = list(r.messages())
    assert len(got) == r.message_count  # counted while scanning = what can be read
    assert [m.data for m in got] == [m.data for m in full.messages()][: len(got)]  # a prefix, nothing invented
    # what is lost is the chunk the cut fell into (<= chunk_interval = 1 s of log time), nothing before it
    from mcap.reader import make_reader

    with open(tmp_path / "b.mcap", "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    cut_chunk = next(c for c in chunks if c.chunk_start_offset < cut <= c.chunk_start_offset + c.chunk_length)
    times = [m.log_time for m in full.messages()]
    gap = max(b - a for a, b in zip(times, times[1:], strict=False))
    assert 0 <= cut_chunk.message_end_time - r.end_time <= 1_000_000_000 + gap
    assert r.end_time < cut_chunk.message_start_time  # the chunks before the cut are all there
    assert r.recovery.lost_bytes == len(data[r.recovery.read_bytes:cut])
    assert "recovered everything up to" in r.recovery.describe()


def _write_raw_mcap(path: Path, profile: str) -> None:
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile=profile, library="test")
        sid = w.register_schema("foo", "jsonschema", b"{}")
        cid = w.register_channel("/x", "json", sid)
        w.add_message(cid, log_time=1, data=b"{}", publish_time=1)
        w.finish()


def test_bad_inputs_give_one_line_and_exit_code_2(tmp_path, capsys):
    write_samples(tmp_path / "b.mcap")
    (tmp_path / "text.mcap").write_text("not a bag\n")
    _truncate(tmp_path / "b.mcap", tmp_path / "cut.mcap", 12)
    _write_raw_mcap(tmp_path / "json.mcap", "")
    with BagWriter(tmp_path / "alien.mcap") as w:
        w.add_topic("/alien", "alien_msgs/msg/Thing", definition="int32 a\n")
        w.write("/alien", b"\x00\x01\x00\x00" + struct.pack("<i", 5), 1)
    cases = {
        "text.mcap": ["bag", "info"], "cut.mcap": ["bag", "info"], "json.mcap": ["bag", "info"],
        "alien.mcap": ["replay"], "missing.mcap": ["bag", "info"],
    }
    for name, cmd in cases.items():
        code = cpt_main([*cmd, str(tmp_path / name)])
        err = capsys.readouterr().err
        assert code == 2, (name, err)
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, (name, err)
    assert cpt_main(["bag", "info", str(tmp_path / "json.mcap")]) == 2
    assert "not 'ros2'" in capsys.readouterr().err
    assert cpt_main(["replay", str(tmp_path / "alien.mcap")]) == 2
    assert "alien_msgs/msg/Thing" in capsys.readouterr().err


def test_bag_info_prints_topics_counts_and_duration(tmp_path, capsys):
    samples = write_samples(tmp_path / "b.mcap")
    assert cpt_main(["bag", "info", str(tmp_path / "b.mcap")]) == 0
    out = capsys.readouterr().out
    assert "Storage id:        mcap" in out and f"Messages:          {3 * len(samples)}" in out
    assert "Topic: /cpt/lcdp | Type: cpt_interfaces/msg/Lcdp | Count: 3 | Serialization Format: cdr" in out
    assert "Duration:          0.200000011s" in out and "zstd" in out


def test_writer_rejects_a_type_without_definition(tmp_path):
    with BagWriter(tmp_path / "b.mcap") as w, pytest.raises(BagError, match="alien_msgs"):
        w.add_topic("/x", "alien_msgs/msg/Thing")


def test_bench_bag_reads_back_every_synthetic_message(tmp_path):
    from cpt_experiments.bench.bag import measure_record_overhead, read_all, write_synthetic_bag

    n = write_synthetic_bag(tmp_path / "b.mcap", 3000)
    assert n == 3000 and read_all(tmp_path / "b.mcap") == 3000
    assert measure_record_overhead(lambda record: 1.1 if record else 1.0) == pytest.approx(0.1)
