"""Bags are read streaming: on a ~1 GB bag `cpt bag info` and `cpt declare-offline` stay under 300 MB
resident, give the same answers as on the same mission without its camera images, and a crash-cut
copy is still read up to its last complete chunk (slow). Quick tests: log_time order with and
without the file's index, topic filtering before anything is read or decoded, bounded memory.

Each command runs as a child of a fresh small interpreter, whose ``os.wait4`` gives the command's
own peak RSS (``ru_maxrss``).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from cpt_bringup import procs

RSS_LIMIT_MB = 300
IMAGE_W, IMAGE_H = 682, 512  # rgb8: 1 047 552 B per frame
N_IMAGES = 1000  # 2 Hz over 500 s: ~1 GB of images
TICK_S = 0.1  # sensors at 10 Hz
SETS = ["declare.eps_t=5.0"]  # stored in the bag, so reading its metadata matters


def _lcdp_points() -> list[tuple[float, float, float]]:
    """(T_last, x, y): four far-apart LCDPs, then a cluster near (22, 0) that tightens with time."""
    pts = [(20.0 + 20.0 * k, 70.0 - 10.0 * k, 5.0 * (-1) ** k) for k in range(4)]
    for k in range(12):
        r = 4.0 * 0.8 ** k
        pts.append((100.0 + 20.0 * k, 22.0 + r * math.cos(2.1 * k), r * math.sin(1.7 * k)))
    return pts


def _declaration(eps_t: float):
    from cpt_behaviors.core.types import Lcdp
    from cpt_declare.core.methods import DeclareParams, make_declarator

    d = make_declarator("siz_t", DeclareParams(eps_t=eps_t, n_dec=6))
    for t, x, y in _lcdp_points():
        if (res := d.add_lcdp(Lcdp(t, x, y), t + 0.5)) is not None:
            return res
    raise AssertionError("the synthetic LCDPs never declare: fix _lcdp_points")


def write_mission(big: Path, small: Path) -> dict:
    """The same mission into ``big`` (with 2 Hz 1 MiB camera images) and ``small`` (without).

    10 Hz /clock, /nav/odom (a zig-zag across a plume band |y| < 2), /sensors/current,
    /sensors/fluorometer, /cpt/guidance; 1 Hz /diagnostics; /cpt/lcdp every 20 s and the recorded
    /cpt/declared_source. Image pixels are random (incompressible, like camera noise), from a few
    blocks so that writing stays fast.
    """
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import PointStamped, TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Image

    from cpt_bag import BagWriter
    from cpt_bag.writer import SCENARIO_METADATA
    from cpt_interfaces.msg import Concentration, GuidanceCommand, Lcdp
    from cpt_mission.scenario import load_scenario

    n_pix = IMAGE_W * IMAGE_H * 3
    template = serialize_message(Image(height=IMAGE_H, width=IMAGE_W, encoding="rgb8", step=3 * IMAGE_W,
                                       data=bytes(n_pix)))
    assert template[-n_pix - 4:-n_pix] == struct.pack("<I", n_pix)  # data is the last field
    head, blocks = template[:-n_pix], [os.urandom(n_pix) for _ in range(4)]
    dec = _declaration(5.0)
    lcdps = {round(t / TICK_S): (t, x, y) for t, x, y in _lcdp_points()}
    scenario = yaml.safe_dump(load_scenario(None, SETS))
    ticks = N_IMAGES * 5
    with BagWriter(big) as wb, BagWriter(small) as ws:
        for w in (wb, ws):
            w.add_metadata(SCENARIO_METADATA, {"yaml": scenario})
        wb.add_topic("/camera/image_raw", "sensor_msgs/msg/Image")
        x, y, heading = 80.0, -12.0, math.pi / 2
        for k in range(ticks):
            t = TICK_S * k
            ns = int(round(t * 1e9))
            sec, nsec = divmod(ns, 1_000_000_000)
            if abs(y) > 12.0 and math.sin(heading) * y > 0:
                heading = -heading
            x -= TICK_S * 0.1
            y += TICK_S * 2.0 * math.sin(heading)
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = sec, nsec
            o = Odometry()
            o.header.stamp.sec, o.header.stamp.nanosec = sec, nsec
            o.pose.pose.position.x, o.pose.pose.position.y = x, y
            o.pose.pose.orientation.z, o.pose.pose.orientation.w = math.sin(heading / 2), math.cos(heading / 2)
            c = TwistStamped()
            c.header.stamp.sec, c.header.stamp.nanosec = sec, nsec
            c.twist.linear.x = 2.0
            f = Concentration(concentration=1e3 if abs(y) < 2.0 else 0.0)
            f.header.stamp.sec, f.header.stamp.nanosec = sec, nsec
            g = GuidanceCommand(behavior="maintain_plume", active=True, heading=heading, speed=2.0)
            g.header.stamp.sec, g.header.stamp.nanosec = sec, nsec
            batch = [("/clock", clock), ("/nav/odom", o), ("/sensors/current", c), ("/sensors/fluorometer", f),
                     ("/cpt/guidance", g)]
            if k % 10 == 0:
                batch.append(("/diagnostics", DiagnosticArray(status=[DiagnosticStatus(name="sim", message="ok")])))
            if k in lcdps:
                t_last, lx, ly = lcdps[k]
                m = Lcdp()
                m.header.frame_id = "map"
                m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
                m.point.x, m.point.y = lx, ly
                m.emitted.sec, m.emitted.nanosec = divmod(int(round((t_last + 0.5) * 1e9)), 10**9)
                m.flow.x, m.flow.y = 2.0, 0.1
                batch.append(("/cpt/lcdp", m))
                if abs(t_last + 0.5 - dec.t) < 1e-9:
                    p = PointStamped()
                    p.header.frame_id = "map"
                    p.point.x, p.point.y = dec.x, dec.y
                    batch.append(("/cpt/declared_source", p))
            for topic, msg in batch:
                for w in (wb, ws):
                    w.write_message(topic, msg, ns)
            if k % 5 == 0:
                frame = head[:4] + struct.pack("<iI", sec, nsec) + head[12:] + blocks[(k // 5) % len(blocks)]
                wb.write("/camera/image_raw", frame, ns + 1)
    return {"ticks": ticks, "declared": [dec.x, dec.y]}


# Runs ARGV[2:] and writes its peak RSS (KiB) to ARGV[1]. A child's ru_maxrss starts from the RSS of
# the process that forked it (Linux keeps the pre-exec high-water mark), so the command is started
# from this fresh ~10 MB interpreter, not from pytest, whose own RSS would be counted.
_MEASURE = """
import os, subprocess, sys
p = subprocess.Popen(sys.argv[2:])
_, status, usage = os.wait4(p.pid, 0)
with open(sys.argv[1], "w") as f:
    f.write(str(usage.ru_maxrss))
sys.exit(os.waitstatus_to_exitcode(status))
"""


def run_measured(args: list[str], tmp: Path) -> tuple[subprocess.CompletedProcess, float, float]:
    """Run ``cpt ARGS``: (result, peak RSS in MB of that process alone, wall time in s)."""
    rss = tmp / "rss"
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", _MEASURE, str(rss), procs.executable("cpt"), *args],
                         capture_output=True, text=True, timeout=600)
    return res, int(rss.read_text()) / 1024, time.perf_counter() - t0


@pytest.fixture(scope="module")
def big_bag(tmp_path_factory):
    d = tmp_path_factory.mktemp("bag_streaming")
    free = shutil.disk_usage(d).free
    if free < 3 * 2**30:
        pytest.skip(f"needs 3 GiB free for the 1 GB bag, {d} has {free / 2**30:.1f} GiB")
    t0 = time.perf_counter()
    expected = write_mission(d / "big.mcap", d / "small.mcap")
    expected["write_s"] = time.perf_counter() - t0
    yield d, expected
    shutil.rmtree(d, ignore_errors=True)


@pytest.mark.slow
def test_a_1gb_bag_is_inspected_and_redeclared_in_bounded_memory(big_bag):
    from cpt_bag.info import bag_info
    from cpt_bag.offline import declare_offline

    d, expected = big_bag
    big, small = d / "big.mcap", d / "small.mcap"
    size = big.stat().st_size
    assert size > 10**9
    report = [f"bag {size / 1e9:.2f} GB written in {expected['write_s']:.1f} s"]
    ref_info = bag_info(small)
    runs = {
        "bag info": ["bag", "info", str(big), "--json"],
        "declare-offline": ["declare-offline", str(big), "--json"],
        "declare-offline --from-sensors": ["declare-offline", str(big), "--from-sensors", "--json"],
    }
    got, rss = {}, {}
    for name, args in runs.items():
        res, rss[name], wall = run_measured(args, d)
        report.append(f"{name}: peak RSS {rss[name]:.0f} MB, {wall:.1f} s")
        assert res.returncode == 0, (name, res.stderr)
        assert res.stderr == "", (name, res.stderr)  # complete bag, installed definitions: no warning, no note
        got[name] = json.loads(res.stdout)

    # a crash-cut copy (in place: no second GB) has no summary, so it is scanned to the last complete chunk
    os.truncate(big, int(size * 0.9))
    for name, args in (("bag info (cut at 90 %)", ["bag", "info", str(big), "--json"]),
                       ("declare-offline (cut at 90 %)", ["declare-offline", str(big), "--json"])):
        res, rss[name], wall = run_measured(args, d)
        report.append(f"{name}: peak RSS {rss[name]:.0f} MB, {wall:.1f} s")
        assert res.returncode == 0, (name, res.stderr)
        got[name] = (json.loads(res.stdout), res.stderr)
    print("\n".join(report))
    for name, mb in rss.items():
        assert mb < RSS_LIMIT_MB, (name, mb, report)

    info = got["bag info"]
    assert info["complete"] is True and info["recovery"] is None
    assert [t for t in info["topics"] if t["name"] != "/camera/image_raw"] == ref_info["topics"]
    assert {t["name"]: t["count"] for t in info["topics"]}["/camera/image_raw"] == N_IMAGES
    assert info["message_count"] == ref_info["message_count"] + N_IMAGES
    assert info["metadata"] == ["cpt_scenario"] and info["compression"] == ["zstd"]
    assert (info["start_ns"], info["end_ns"]) == (ref_info["start_ns"], ref_info["end_ns"]) == (0, 499_900_000_000)

    for name, from_sensors in (("declare-offline", False), ("declare-offline --from-sensors", True)):
        ref = declare_offline(small, from_sensors=from_sensors).as_dict()
        assert got[name] == {**ref, "bag": str(big)}, name  # the images change nothing
    assert got["declare-offline"]["declared"] == expected["declared"]
    assert got["declare-offline"]["matches_recorded"] is True and got["declare-offline"]["eps_t"] == 5.0
    assert got["declare-offline --from-sensors"]["lcdp_count"] >= 10  # one per crossing of the band

    cut, _ = got["bag info (cut at 90 %)"]
    assert cut["complete"] is False and "recovered everything up to log time" in cut["recovery"]
    assert "lost chunk held messages logged" in cut["recovery"]
    lost_s = (info["end_ns"] - cut["end_ns"]) / 1e9
    assert 0.08 * ref_info["duration_s"] < lost_s < 0.12 * ref_info["duration_s"]  # ~ the 10 % cut off
    assert 0 < info["message_count"] - cut["message_count"] < 0.12 * info["message_count"]
    redeclared, warning = got["declare-offline (cut at 90 %)"]
    assert redeclared["declared"] == expected["declared"] and redeclared["truncated"] == cut["recovery"]
    assert warning.splitlines() == [f"cpt declare-offline: warning: truncated bag: {cut['recovery']}"]


# -- quick ----------------------------------------------------------------------------------------
POINT = "geometry_msgs/msg/PointStamped"


def _log_time(k: int) -> int:
    return 10**9 + (7 * k % 20) * 10**6  # out of order, each time three times


def _raw_bag(path: Path, n: int = 60, **writer_options) -> None:
    """A ros2-profile bag written with mcap's Writer directly, with options cpt's BagWriter never uses
    (no chunking, no summary, tiny chunks); message k has point.x = k."""
    from geometry_msgs.msg import PointStamped
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message

    from cpt_bag import schema

    with open(path, "wb") as f:
        w = Writer(f, **writer_options)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(POINT, "ros2msg", schema.definition(POINT).encode())
        cids = [w.register_channel(t, "cdr", sid, {"topic_type_hash": schema.type_hash(POINT)}) for t in ("/a", "/b")]
        for k in range(n):
            m = PointStamped()
            m.point.x = float(k)
            w.add_message(cids[k % 2], log_time=_log_time(k), data=serialize_message(m), publish_time=0)
        w.finish()


_NO_SUMMARY = {"index_types": 0, "repeat_schemas": False, "repeat_channels": False, "use_statistics": False,
               "use_summary_offsets": False}


@pytest.mark.parametrize("options", [
    {"chunk_size": 200}, {"chunk_size": 200, **_NO_SUMMARY}, {"use_chunking": False},
    {"use_chunking": False, **_NO_SUMMARY}], ids=["indexed", "no-summary", "unchunked", "unchunked-no-summary"])
def test_messages_come_in_log_time_order_with_or_without_the_files_index(tmp_path, options):
    from mcap.writer import IndexType

    from cpt_bag import BagReader

    options = {k: IndexType.NONE if k == "index_types" else v for k, v in options.items()}
    _raw_bag(tmp_path / "b.mcap", **options)
    r = BagReader(tmp_path / "b.mcap")
    assert r.recovery is None and r.has_summary and r.message_count == 60
    expected = sorted(range(60), key=_log_time)  # stable: file order among equal log times
    assert [int(m.point.x) for _, m in r.deserialized()] == expected
    assert [int(m.point.x) for _, m in r.deserialized(["/b"])] == [k for k in expected if k % 2]
    assert {t: i.count for t, i in r.topics.items()} == {"/a": 30, "/b": 30}
    assert (r.start_time, r.end_time) == (10**9, 10**9 + 19 * 10**6)

    data = (tmp_path / "b.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    data_end = data.rindex(b"\x0f" + struct.pack("<Q", 4))  # the DataEnd record
    cut.write_bytes(data[: data_end // 2 + 3])  # mid-record, half of the messages gone
    c = BagReader(cut)
    n = c.message_count
    assert c.recovery is not None and 0 < n < 60
    assert [int(m.point.x) for _, m in c.deserialized()] == sorted(range(n), key=_log_time)  # a prefix, ordered


def test_topics_not_asked_for_are_neither_read_nor_decoded(tmp_path):
    """/a sits in the first chunk with an uninstalled type's garbage; /b's chunk is corrupt. Reading /a
    touches neither; reading /b skips that chunk and names the damage in one line (``gaps``)."""
    from geometry_msgs.msg import PointStamped
    from mcap.reader import make_reader

    from cpt_bag import BagError, BagReader, BagWriter

    bag = tmp_path / "b.mcap"
    with BagWriter(bag, compression="none") as w:
        w.add_topic("/alien", "alien_msgs/msg/Thing", definition="int32 a\n")
        for k in range(5):
            w.write_message("/a", PointStamped(), k)
            w.write("/alien", b"not cdr at all", k)
        w.flush()
        for k in range(5):
            w.write_message("/b", PointStamped(), 10 + k)
    with open(bag, "rb") as f:
        second = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)[1]
    data = bytearray(bag.read_bytes())
    pos = second.chunk_start_offset + second.chunk_length - 30
    data[pos:pos + 8] = b"\xff" * 8
    bag.write_bytes(bytes(data))
    r = BagReader(bag)
    assert r.recovery is None  # opened from the summary: the damage is found only when /b is read
    assert len(list(r.deserialized(["/a"]))) == 5
    assert not r.gaps and list(r.messages(["/b"])) == []
    assert len(r.gaps) == 1 and "crc" in r.gaps[0].reason and "\n" not in r.damage()
    with pytest.raises(BagError, match="alien_msgs/msg/Thing"):
        list(r.deserialized(["/alien"]))


def test_reading_holds_about_one_chunk_in_memory(tmp_path):
    """48 MB of 512 KiB images: opening, iterating and scanning a cut copy each allocate a few MB."""
    import tracemalloc

    from sensor_msgs.msg import Image

    from cpt_bag import BagReader, BagWriter

    n_pix = 512 * 1024
    bag = tmp_path / "b.mcap"
    with BagWriter(bag) as w:
        for k in range(96):
            w.write_message("/camera/image_raw", Image(height=512, width=1024, encoding="mono8", step=1024,
                                                       data=os.urandom(n_pix)), k * 10**8)
    size = bag.stat().st_size
    cut = tmp_path / "cut.mcap"
    with open(bag, "rb") as f, open(cut, "wb") as g:
        g.write(f.read(size - n_pix // 2))
    tracemalloc.start()
    try:
        r = BagReader(bag)
        n = sum(len(m.data) for _, m in r.deserialized())
        _, peak_read = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        c = BagReader(cut)
        _, peak_scan = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert size > 48 * 10**6 and n == 96 * n_pix
    assert c.recovery is not None and 90 <= c.message_count < 96
    assert peak_read < 12 * 2**20 and peak_scan < 12 * 2**20, (peak_read, peak_scan)
