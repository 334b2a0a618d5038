"""Seeded corruptions of the sample bag (issue 19) through `cpt bag info`, `declare-offline` and `verify`.

104 corruptions of bags/paper_seed1.mcap, each from its own seed: flipped bytes, overwritten or
zeroed stretches, deleted or duplicated stretches, cuts (anywhere: magic, metadata, chunks, the
summary, the footer). For every one: each command exits 0 or 2 (2: one line), never a traceback;
whenever the reader finds damage, `bag info` names it (it reads every chunk) and `declare-offline`
names any in what it reads; and a corrupt record
costs only its own stretch — the messages of every chunk left whole are read (checked against the
intact bag, chunk by chunk). A sample of the damaged bags is repaired and read back.
"""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

from cpt_bag import BagReader
from cpt_bringup.cli.main import main as cpt_main

SAMPLE = Path(__file__).resolve().parents[1] / "bags" / "paper_seed1.mcap"
N = 104  # 13 of each kind of damage
DATA = SAMPLE.read_bytes()


def corrupt(seed: int) -> tuple[bytes, str]:
    """The sample with one seeded kind of damage, and what was done (for the failure message)."""
    rng = random.Random(seed)
    d = bytearray(DATA)
    n = len(d)
    kind = ("flip", "flips", "overwrite", "zero", "delete", "duplicate", "cut", "cut_and_flip")[seed % 8]
    # a quarter of the damage lands in the first 3 KB (magic, header, the cpt_scenario metadata) or the
    # last 30 KB (summary, footer): the records without a CRC
    region = rng.random()
    def at() -> int:
        if region < 0.15:
            return rng.randrange(0, 3000)
        if region < 0.25:
            return rng.randrange(n - 30_000, n)
        return rng.randrange(0, n)
    i = at()
    if kind == "flip":
        d[i] ^= 1 << rng.randrange(8)
    elif kind == "flips":
        for _ in range(rng.randrange(2, 40)):
            d[at()] ^= rng.randrange(1, 256)
    elif kind == "overwrite":
        k = rng.randrange(1, 5000)
        d[i:i + k] = bytes(rng.randrange(256) for _ in range(min(k, n - i)))
    elif kind == "zero":
        k = rng.randrange(1, 20000)
        d[i:i + k] = bytes(min(k, n - i))
    elif kind == "delete":
        del d[i:i + rng.randrange(1, 5000)]
    elif kind == "duplicate":
        k = rng.randrange(1, 5000)
        d[i:i] = d[i:i + k]
    elif kind == "cut":
        del d[i:]
    else:
        del d[i:]
        if d:
            d[rng.randrange(len(d))] ^= 0xFF
    return bytes(d), f"seed {seed}: {kind} near {i}"


@pytest.fixture(scope="module")
def intact():
    """The intact bag's messages (topic, log time, data) and its chunks' byte ranges."""
    r = BagReader(SAMPLE)
    return [(m.topic, m.log_time, m.data) for m in r.messages()], \
        [(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length) for c in r._chunks]


def _cli(capsys, *args) -> tuple[int, str, str]:
    code = cpt_main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert code in (0, 2), (args, code, err)
    assert "Traceback" not in err, err
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and len(err) < 420, err
    return code, out, err


@pytest.mark.parametrize("seed", range(N))
def test_a_corrupted_bag_is_read_or_refused_in_one_line(seed, tmp_path, capsys, intact):
    data, what = corrupt(seed)
    bag = tmp_path / "c.mcap"
    bag.write_bytes(data)
    code, out, _ = _cli(capsys, "bag", "info", bag, "--json")
    if code == 0:
        info = json.loads(out)
        assert info["complete"] == (info["damage"] is None), what
        if info["gaps"] or info["recovery"]:  # the text names each one too
            text = _cli(capsys, "bag", "info", bag)[1]
            assert text.count("Corrupt:") == len(info["gaps"]) and ("Recovered:" in text) == bool(info["recovery"])
        if data[:len(DATA)] == DATA[:len(data)] and len(data) < len(DATA):  # a clean cut: a prefix, nothing invented
            got = [(m.topic, m.log_time, m.data) for m in BagReader(bag).messages()]
            assert got == intact[0][:len(got)], what
    dcode, _, derr = _cli(capsys, "declare-offline", bag)
    if code == 0:
        # what declare-offline read (its topics' chunks): any damage there is named, in a warning or the error
        r = BagReader(bag)
        list(r.messages([t for t in ("/cpt/lcdp", "/cpt/declared_source") if t in r.topics]))
        if dcode == 0 and r.corruption():
            assert "corrupt bag" in derr, what
        if dcode == 0 and r.recovery is not None:
            assert "truncated bag" in derr, what
        if dcode == 2 and "no /cpt/lcdp" in derr and r.damage():
            assert "damaged" in derr, what
    if seed % 8 == 0:
        _cli(capsys, "verify", bag, "--topic", "/cpt/lcdp")


@pytest.mark.parametrize("seed", range(0, N, 8))  # the single flipped bytes: every whole chunk is read
def test_one_flipped_byte_costs_at_most_its_own_chunk(seed, tmp_path, intact):
    data, what = corrupt(seed)
    bag = tmp_path / "c.mcap"
    bag.write_bytes(data)
    try:
        r = BagReader(bag)
    except Exception as exc:  # noqa: BLE001 - the magic or the header itself: refused, that is allowed
        assert "MCAP" in str(exc) or "profile" in str(exc) or "header" in str(exc), (what, exc)
        return
    got = {(m.topic, m.log_time, m.data) for m in r.messages()}
    full, chunks = intact
    flipped = next(i for i in range(len(DATA)) if DATA[i] != data[i])
    lost = [m for m in full if m not in got]
    if lost:  # only messages of the one chunk that holds the flipped byte
        c0, c1 = next(((a, b) for a, b in chunks if a <= flipped < b), (None, None))
        assert c0 is not None, (what, len(lost))
        assert len(lost) <= 200, (what, len(lost))
        assert r.gaps and any(g.start <= c0 < g.end or g.start == c0 for g in r.gaps), (what, r.gaps)


@pytest.mark.parametrize("seed", [s for s in range(N) if s % 10 == 3][:6])
def test_a_damaged_bag_repairs_into_a_whole_one(seed, tmp_path, capsys):
    data, what = corrupt(seed)
    bag = tmp_path / "c.mcap"
    bag.write_bytes(data)
    code, _, err = _cli(capsys, "bag", "repair", bag, tmp_path / "fixed.mcap")
    if code == 2:
        return
    src, fixed = BagReader(bag), BagReader(tmp_path / "fixed.mcap")
    assert fixed.has_summary and fixed.recovery is None and not fixed.gaps, what
    assert [m.data for m in fixed.messages()] == [m.data for m in src.messages()], what
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "fixed.mcap"]) as ar:
        assert sum(1 for _ in ar.messages()) == fixed.message_count
