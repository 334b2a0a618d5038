"""Hostile and damaged files (issue 19): one line and exit 2, or a read that names the damage — never a
traceback, a hang or gigabytes. Each failure mode the issue measured has a test here; the seeded
corruptions of the sample bag are in tests/test_fuzz_bags.py."""

from __future__ import annotations

import os
import shutil
import threading
from pathlib import Path

import pytest

from cpt_bag import BagReader, BagWriter
from cpt_bag.reader import MAGIC
from cpt_bringup.cli.main import main as cpt_main
from cpt_ros.waits import DEADLINE_S

SAMPLE = Path(__file__).resolve().parents[3] / "bags" / "paper_seed1.mcap"
METADATA_AT = 50  # the sample's cpt_scenario record (its summary's metadata index), before every chunk
#: the sample bag's messages (its summary says so; every test below loses none of them or says which)
SAMPLE_COUNT = BagReader(SAMPLE).message_count


def _metadata_end() -> int:
    """The byte after the sample's metadata record (the scenario YAML): the chunks come after it."""
    from mcap.reader import make_reader

    with open(SAMPLE, "rb") as f:
        (index,) = make_reader(f).get_summary().metadata_indexes
    return index.offset + index.length


def run(capsys, *args) -> tuple[int, str, str]:
    code = cpt_main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and len(err) < 420, err
    return code, out, err


def _sample_declaration(capsys) -> str:
    code, out, _ = run(capsys, "declare-offline", SAMPLE, "--json")
    assert code == 0
    return out


# -------------------------------------------------------------------------------- not a file
@pytest.mark.parametrize("cmd", [["bag", "info"], ["declare-offline"], ["verify"], ["bag", "repair"]])
def test_a_fifo_named_mcap_is_refused_at_once(tmp_path, capsys, cmd):
    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    extra = [tmp_path / "out.mcap"] if cmd == ["bag", "repair"] else []
    code, _, err = run(capsys, *cmd, fifo, *extra)
    assert code == 2 and "FIFO" in err  # refused by its type, never opened (a hang: pytest-timeout's)


def test_dev_zero_as_a_bag_or_a_scenario_is_one_line(capsys):
    code, _, err = run(capsys, "bag", "info", "/dev/zero")
    assert code == 2 and "device" in err
    code, _, err = run(capsys, "mission", "--scenario", "/dev/zero")
    assert code == 2 and "not a regular file" in err


def test_a_fifo_as_scenario_does_not_block(tmp_path, capsys):
    fifo = tmp_path / "s.yaml"
    os.mkfifo(fifo)
    done = []
    th = threading.Thread(target=lambda: done.append(run(capsys, "mission", "--scenario", fifo)), daemon=True)
    th.start()
    th.join(DEADLINE_S)  # a deadline for the hang this test is about
    assert done and done[0][0] == 2 and "not a regular file" in done[0][2]


# A folder where a file is expected (issue 24): every command that reads a scenario or another input
# file goes through one check (cpt_mission.files.open_regular), so each says so in one line, exit 2.
SCENARIO_COMMANDS = [
    ["mission"], ["montecarlo", "--runs", "1", "--executor", "pool", "--out", "{tmp}/mc"],
    ["sweep", "--grid", "declare.eps_t=4,6", "--runs", "1", "--out", "{tmp}/sw"],
    ["benchmark", "--runs", "1", "--out", "{tmp}/bm"], ["launch"], ["snapshot", "--png", "{tmp}/s.png"],
    ["record", "{tmp}/r.mcap"], ["declare-offline", str(SAMPLE)],
]


@pytest.mark.parametrize("cmd", SCENARIO_COMMANDS, ids=lambda c: c[0])
def test_a_folder_as_scenario_is_one_line(tmp_path, capsys, cmd):
    folder = tmp_path / "scenario.yaml"
    folder.mkdir()
    flag = "--scenarios" if cmd[0] == "benchmark" else "--scenario"
    code, _, err = run(capsys, *[c.format(tmp=tmp_path) for c in cmd], flag, folder)
    assert code == 2 and "is a folder" in err, err


@pytest.mark.parametrize("cmd", [["bag", "info"], ["declare-offline"], ["replay"], ["verify"],
                                 ["bag", "render", "--png", "{tmp}/r.png"], ["bag", "repair", "{tmp}/o.mcap"]],
                         ids=" ".join)
def test_a_folder_as_bag_or_image_is_one_line(tmp_path, capsys, cmd):
    folder = tmp_path / "in.mcap"
    folder.mkdir()
    args = [c.format(tmp=tmp_path) for c in cmd]
    args = args[:2] + [str(folder)] + args[2:] if cmd[0] == "bag" else args + [str(folder)]
    code, _, err = run(capsys, *args)
    assert code == 2 and "is a folder" in err, err


def test_a_folder_or_fifo_as_image_is_one_line(tmp_path, capsys):
    (tmp_path / "in.png").mkdir()
    os.mkfifo(tmp_path / "pipe.png")
    for name, kind in (("in.png", "a folder"), ("pipe.png", "a FIFO")):
        code, _, err = run(capsys, "verify", tmp_path / name)
        assert code == 2 and f"is {kind}, not an image file" in err, err


def test_a_resumed_store_whose_table_is_a_folder_is_one_line(tmp_path, capsys):
    from cpt_experiments import sweep as sw

    sw.open_run("sweep", tmp_path / "run", False, "paper", [], ["declare.n_dec=4,6"], 1, 0)
    table = tmp_path / "run" / "store" / "missions.csv"
    table.unlink()
    table.mkdir()
    code, _, err = run(capsys, "sweep", "--resume", tmp_path / "run", "--workers", "1")
    assert code == 2 and "is a folder" in err, err


# -------------------------------------------------------------------------- decompression bombs
def _bomb(path: Path, compression: str, n: int = 256 * 2**20, claim: int | None = None) -> Path:
    """A bag whose one chunk is ``n`` zero bytes compressed (a few KB), claiming ``claim`` bytes."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import Chunk, Header

    block = b"\0" * 2**20
    if compression == "zstd":
        import zstandard

        c = zstandard.ZstdCompressor().compressobj()
        data = b"".join(c.compress(block) for _ in range(n // 2**20)) + c.flush()
    else:
        import lz4.frame

        c = lz4.frame.LZ4FrameCompressor()
        data = c.begin() + b"".join(c.compress(block) for _ in range(n // 2**20)) + c.flush()
    b = RecordBuilder()
    Header(profile="ros2", library="bomb").write(b)
    Chunk(compression=compression, data=data, message_start_time=0, message_end_time=1,
          uncompressed_size=n if claim is None else claim, uncompressed_crc=0).write(b)
    path.write_bytes(MAGIC + b.end())
    return path


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
@pytest.mark.parametrize("honest", [True, False])
def test_a_decompression_bomb_is_refused_without_decompressing_it(tmp_path, capsys, compression, honest,
                                                                  peak_memory):
    """An honest size is refused before decompressing (ratio to the file); a lying one is caught
    once the output passes the size it claims (at most that + 1 byte is ever produced)."""
    bag = _bomb(tmp_path / "bomb.mcap", compression, claim=None if honest else 4096)
    assert bag.stat().st_size < 2 * 2**20
    (code, out, err), peak = peak_memory(run, capsys, "bag", "info", bag)
    assert peak < 64 * 2**20, peak  # never decompressed (what that saves in time is a figure, not a claim here)
    if honest:
        assert code == 2 and "decompression bomb" in err and "CPT_BAG_MAX_RATIO" in err
    else:
        assert code == 0 and "Corrupt:" in out and "more than the 4096 B it claims" in out


def test_the_ratio_is_configurable(tmp_path, capsys, monkeypatch):
    bag = _bomb(tmp_path / "bomb.mcap", "zstd", n=32 * 2**20)
    assert run(capsys, "bag", "info", bag)[0] == 2
    monkeypatch.setenv("CPT_BAG_MAX_RATIO", "1e6")
    code, out, _ = run(capsys, "bag", "info", bag)
    assert code == 0 and "opcode 0x00" in out  # decompressed now: zeros are no records
    monkeypatch.setenv("CPT_BAG_MAX_RATIO", "lots")
    assert run(capsys, "bag", "info", bag)[2].strip().endswith("expected a number > 0")


# ------------------------------------------------------------------------- corrupt records
def _flipped(tmp_path: Path, offset: int, name: str = "flip.mcap") -> Path:
    data = bytearray(SAMPLE.read_bytes())
    data[offset] ^= 0xFF
    out = tmp_path / name
    out.write_bytes(bytes(data))
    return out


@pytest.mark.parametrize("offset", [METADATA_AT + 1, METADATA_AT + 9, METADATA_AT + 30, METADATA_AT + 2000])
def test_one_flipped_byte_in_the_metadata_loses_no_message(tmp_path, capsys, offset):
    """Issue 19 measured all 33,022 messages of the sample bag then lost to one byte in the (CRC-less)
    metadata record."""
    bag = _flipped(tmp_path, offset)
    r = BagReader(bag)
    assert r.message_count == SAMPLE_COUNT and len(list(r.messages(["/cpt/lcdp"]))) == 12
    code, out, err = run(capsys, "declare-offline", bag)
    assert code in (0, 2)
    if code == 0:
        assert "LCDPs:     12" in out
    if r.gaps:  # the record is unreadable: said so, and by bag info too
        assert "corrupt bag" in err or "metadata" in err
        assert "Corrupt:" in run(capsys, "bag", "info", bag)[1]


def test_a_corrupt_chunk_is_skipped_and_every_later_chunk_read(tmp_path, capsys):
    with open(SAMPLE, "rb") as f:
        from mcap.reader import make_reader

        chunks = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    mid = chunks[len(chunks) // 2]
    bag = _flipped(tmp_path, mid.chunk_start_offset + mid.chunk_length // 2)
    for summary in (True, False):  # indexed by its summary, and the same bytes without one
        if not summary:
            data = bag.read_bytes()
            bag = tmp_path / "nosummary.mcap"
            bag.write_bytes(data[:chunks[-1].chunk_start_offset + chunks[-1].chunk_length])
        code, out, _ = run(capsys, "bag", "info", bag)
        assert code == 0 and out.count("Corrupt:") == 1 and f"bytes {mid.chunk_start_offset}.." in out
        r = BagReader(bag)
        n = sum(1 for _ in r.messages())
        assert SAMPLE_COUNT - 200 < n < SAMPLE_COUNT and r.gaps  # one chunk (~93 messages) lost, nothing else


def test_bag_info_quick_trusts_the_summary_and_says_nothing_of_integrity(tmp_path, capsys):
    with open(SAMPLE, "rb") as f:
        from mcap.reader import make_reader

        c = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)[5]
    bag = _flipped(tmp_path, c.chunk_start_offset + c.chunk_length // 2)
    quick = run(capsys, "bag", "info", bag, "--quick")[1]
    assert "Corrupt:" not in quick and "Integrity:" not in quick and f"Messages:          {SAMPLE_COUNT}" in quick
    full = run(capsys, "bag", "info", bag)[1]
    assert "Corrupt:" in full and f"Messages:          {SAMPLE_COUNT}" not in full
    assert "Integrity:" in run(capsys, "bag", "info", SAMPLE)[1]


def test_declare_offline_names_the_corruption_when_the_lcdps_are_gone(tmp_path, capsys):
    """A bag whose /cpt/lcdp channel record is lost: the error says the bag is damaged."""
    data = bytearray(SAMPLE.read_bytes())
    bag = tmp_path / "cut.mcap"
    for i in range(_metadata_end() + 100, len(data) // 2, 997):  # wreck the first half's chunks (channel records too)
        data[i] ^= 0x55
    bag.write_bytes(bytes(data[:len(data) * 3 // 4]))
    code, out, err = run(capsys, "declare-offline", bag)
    assert code in (0, 2)
    assert "corrupt" in err or "damaged" in err or "truncated" in err


# ------------------------------------------------------------------------- hostile metadata
def _with_scenario(tmp_path: Path, yaml_text: str) -> Path:
    """The sample's LCDPs and declaration in a bag whose cpt_scenario metadata is ``yaml_text``."""
    src = BagReader(SAMPLE)
    bag = tmp_path / "meta.mcap"
    with BagWriter(bag) as w:
        for t in ("/cpt/lcdp", "/cpt/declared_source"):
            info = src.topics[t]
            w.add_topic(t, info.type, src.raw_qos(t), type_hash=info.type_hash, definition=info.definition)
        w.add_metadata("cpt_scenario", {"yaml": yaml_text})
        for m in src.messages(["/cpt/lcdp", "/cpt/declared_source"]):
            w.write(m.topic, m.data, m.log_time, m.publish_time)
    return bag


LAUGHS = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True))


@pytest.mark.parametrize("text, ok", [
    ("- a\n- list\n", False),
    ("name: ../../etc/passwd\ndeclare: {eps_t: 6}\n", True),
    ("name: [1, 2]\n", True),
    ("declare:\n" + "  " * 0 + "  x: " + "[" * 500 + "]" * 500 + "\n", False),
    ("a: " + "{b: " * 200 + "1" + "}" * 200 + "\n", False),
    (LAUGHS, False),
    ("declare: {eps_t: 1e3}\n", True),
    ("declare: {eps_t: -4}\n", False),
    ("\x00\x01 not yaml: [\n", False),
])
def test_hostile_cpt_scenario_metadata_is_validated_like_a_scenario_file(tmp_path, capsys, text, ok):
    bag = _with_scenario(tmp_path, text)
    code, out, err = run(capsys, "declare-offline", bag, "--json")
    assert code == (0 if ok else 2), err
    if ok:
        import json

        doc = json.loads(out)
        assert doc["scenario"] == "bag" and doc["lcdp_total"] == 12
    assert not list(tmp_path.glob("**/passwd*"))


# ------------------------------------------------------------------------------- verify
def test_verify_on_undecodable_image_messages_warns_per_frame(tmp_path, capsys):
    from sensor_msgs.msg import Image

    bag = tmp_path / "img.mcap"
    with BagWriter(bag) as w:
        w.write_message("/camera/image_raw", Image(height=2, width=2, encoding="rgb8", step=6, data=bytes(12)), 1)
        w.write("/camera/image_raw", b"\x00\x01\x00\x00 garbage, not CDR", 2)
        w.write("/camera/image_raw", b"", 3)
    code, out, err = run(capsys, "verify", bag)
    assert code == 0 and "3 frames" in out and "2 unreadable" in out
    assert err.count("warning") == 2 and "cannot be decoded" in err


# -------------------------------------------------------------------------------- repair
def _rosbags_count(bag: Path) -> int:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as r:
        return sum(1 for _ in r.messages())


def _mcap_ros2_count(bag: Path, limit: int = 500) -> int:
    from mcap_ros2.reader import read_ros2_messages

    n = 0
    for _ in read_ros2_messages(str(bag)):
        n += 1
        if n == limit:
            break
    return n


def test_a_crash_cut_bag_is_repaired_into_one_rosbags_and_mcap_ros2_open(tmp_path, capsys):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(SAMPLE.read_bytes()[:int(SAMPLE.stat().st_size * 0.6)])
    with pytest.raises(Exception):  # noqa: B017 - the issue: "File end magic is invalid" and the like
        _rosbags_count(cut)
    r = BagReader(cut)
    assert r.recovery is not None
    code, out, _ = run(capsys, "bag", "repair", cut, tmp_path / "fixed.mcap")
    assert code == 0 and f"{r.message_count} messages" in out and "truncated" in out
    fixed = BagReader(tmp_path / "fixed.mcap")
    assert fixed.has_summary and fixed.recovery is None and not fixed.gaps
    assert fixed.message_count == r.message_count and fixed.metadata == r.metadata
    assert [m.data for m in fixed.messages()] == [m.data for m in r.messages()]
    assert {t: (i.type, i.type_hash, i.count) for t, i in fixed.topics.items()} == \
        {t: (i.type, i.type_hash, i.count) for t, i in r.topics.items()}
    assert _rosbags_count(tmp_path / "fixed.mcap") == r.message_count
    assert _mcap_ros2_count(tmp_path / "fixed.mcap") == 500


def test_repair_of_a_corrupt_bag_keeps_every_readable_message(tmp_path, capsys):
    bag = _flipped(tmp_path, METADATA_AT + 1)
    code, out, _ = run(capsys, "bag", "repair", bag, tmp_path / "fixed.mcap")
    assert code == 0
    assert BagReader(tmp_path / "fixed.mcap").message_count == SAMPLE_COUNT
    assert _rosbags_count(tmp_path / "fixed.mcap") == SAMPLE_COUNT
    assert run(capsys, "bag", "repair", bag, tmp_path / "fixed.mcap")[0] == 2  # exists: --force
    assert run(capsys, "bag", "repair", bag, tmp_path / "fixed.txt")[0] == 2
    assert run(capsys, "bag", "repair", bag, tmp_path / "nope" / "f.mcap")[0] == 2


def test_a_whole_bag_repairs_to_the_same_messages(tmp_path, capsys):
    shutil.copy(SAMPLE, tmp_path / "s.mcap")
    assert run(capsys, "bag", "repair", tmp_path / "s.mcap", tmp_path / "r.mcap")[0] == 0
    a, b = BagReader(tmp_path / "s.mcap"), BagReader(tmp_path / "r.mcap")
    assert [(m.topic, m.log_time, m.data) for m in a.messages()] == [(m.topic, m.log_time, m.data) for m in b.messages()]
    assert a.metadata == b.metadata
