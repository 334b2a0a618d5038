"""BagReader: read our (or rosbag2's) MCAP bags in constant memory, also files cut short or damaged.

A cleanly closed bag is opened from its summary alone (schemas, channels, Statistics, chunk and
metadata indexes, read within its bounds and checked against the footer's CRC), whatever its size.
A bag without one — a recorder killed with ``kill -9`` leaves no summary, no closing magic and a partial chunk — is
walked once, record by record and one chunk in memory at a time, to rebuild that index up to the
last complete record; ``recovery`` then says what was lost. A corrupt record does not end the
readable part: reading resumes at the next whole chunk (found through the summary's chunk index
when there is one, else by scanning for a chunk whose header and CRC check out) and each skipped
stretch is a ``Gap``. Only regular files are opened, and no chunk is decompressed beyond
``Limits`` (its size and the pass's total against the file's size), so a FIFO, ``/dev/zero`` or a
decompression bomb costs one line, not a hang or gigabytes. Messages are generators in log_time
order: the index skips chunks without a wanted topic, each chunk is read and split (mcap's record
classes), its wanted messages sorted, and chunks whose log times overlap merged. Nothing is
decoded before the topic filter. A topic recorded with the installed definition decodes with the
installed rclpy class (C speed, messages equal to the recorded ones); one recorded with another
definition (an older cpt_interfaces) with ``mcap_ros2``'s ``DecoderFactory`` from the bag's own
``ros2msg`` schema, cached per schema, so old recordings still decode.

Long (~950 lines) on purpose: it is one class whose summary path, recovery walk and message readers
share the rebuilt index and one decompression budget; split, each part would reach into the others'.
"""

from __future__ import annotations

import dataclasses
import functools
import heapq
import io
import math
import operator
import os
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    Metadata,
    MetadataIndex,
    Schema,
)
from mcap.records import Statistics as McapStatistics
from mcap.stream_reader import MAGIC_SIZE
from mcap_ros2.decoder import DecoderFactory

from cpt_mission.files import NotAFile, open_regular

from . import qos as qos_mod
from . import schema
from .errors import BagError

__all__ = ["BagMessage", "BagReader", "Gap", "Limits", "Recovery", "Statistics", "TopicInfo", "MAGIC"]

MAGIC = b"\x89MCAP0\r\n"
_LOG_TIME = operator.attrgetter("log_time")


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: CDR ``data``, times in ns (log_time = receipt, publish_time = stamp)."""

    topic: str
    type: str
    log_time: int
    publish_time: int
    data: bytes
    sequence: int = 0


@dataclass
class TopicInfo:
    """A recorded topic (an MCAP channel) as rosbag2 describes it."""

    name: str
    type: str
    count: int
    offered_qos_profiles: list[dict[str, Any]]
    type_hash: str
    message_encoding: str
    schema_encoding: str
    definition: str
    channel_id: int


@dataclass(frozen=True)
class Statistics:
    """The MCAP Statistics record (or the same figures counted while scanning)."""

    message_count: int
    schema_count: int
    channel_count: int
    attachment_count: int
    metadata_count: int
    chunk_count: int
    message_start_time: int
    message_end_time: int
    channel_message_counts: dict[int, int]


@dataclass(frozen=True)
class Recovery:
    """What a truncated bag lost: trailing bytes, and the incomplete chunk's time range if known.

    Messages still in the recorder's open chunk never reached the file; with the writer's default
    ``chunk_interval`` they span ≤ 1 s of log time after ``last_log_time``.
    """

    reason: str
    file_size: int
    read_bytes: int
    lost_bytes: int
    last_log_time: int | None
    partial_chunk_start: int | None = None
    partial_chunk_end: int | None = None

    def describe(self) -> str:
        what = f"{self.lost_bytes} trailing bytes unreadable ({self.reason})"
        if self.partial_chunk_start is not None and self.partial_chunk_end is not None:
            what += (f"; lost chunk held messages logged {self.partial_chunk_start / 1e9:.3f}"
                     f"..{self.partial_chunk_end / 1e9:.3f} s")
        if self.last_log_time is not None:
            what += f"; recovered everything up to log time {self.last_log_time / 1e9:.3f} s"
        return what


@dataclass(frozen=True)
class Gap:
    """A corrupt stretch of the file that was skipped: bytes ``start`` .. ``end`` and why.

    Reading resumes at ``end``, the next chunk that is whole (its CRC and records check out), so
    one bad record costs the messages in that stretch only, not the rest of the file.
    """

    start: int
    end: int
    reason: str

    def describe(self) -> str:
        return f"bytes {self.start}..{self.end} ({self.end - self.start} B) skipped: {self.reason[:100]}"


@dataclass(frozen=True)
class Limits:
    """How much a bag may decompress to, checked before anything is decompressed.

    ``max_ratio``: the chunks read in one pass over the file may decompress to at most this many
    times the file's size, or ``min_budget`` bytes for a small file (a zstd or lz4 "bomb" of a few
    MB would otherwise claim GBs);
    ``max_chunk_bytes``: one chunk's uncompressed size, so memory stays at one bounded chunk.
    Both from the environment (``CPT_BAG_MAX_RATIO``, ``CPT_BAG_MAX_CHUNK_MB``) so every command
    that reads a bag honours them; cpt's own bags decompress to ~4x their size, chunks of ~1 MiB.
    """

    max_ratio: float = 100.0
    max_chunk_bytes: int = 256 * 2**20
    min_budget: int = 16 * 2**20

    @classmethod
    def from_env(cls) -> Limits:
        out = {}
        for var, key, scale in (("CPT_BAG_MAX_RATIO", "max_ratio", 1.0), ("CPT_BAG_MAX_CHUNK_MB", "max_chunk_bytes", 2**20)):
            text = os.environ.get(var)
            if text is None:
                continue
            try:
                v = float(text)
            except ValueError:
                v = math.nan
            if not (math.isfinite(v) and v > 0):
                raise BagError(f"{var}={text!r}: expected a number > 0")
            out[key] = v * scale if key == "max_ratio" else int(v * scale)
        return cls(**out)


class _BadChunk(Exception):
    """A chunk that cannot be used (too large, does not decompress to its size, bad CRC or records)."""


class _BadFraming(_BadChunk):
    """A chunk record whose own lengths disagree: where the next record starts is unknown."""


class _Budget:
    """The bytes one pass may still decompress (``Limits.max_ratio`` x the file size)."""

    def __init__(self, limits: Limits, path: Path, size: int) -> None:
        self.limits, self.path, self.size = limits, path, size
        self.left = max(int(limits.max_ratio * size), limits.min_budget)

    def take(self, n: int) -> None:
        if n > self.left:
            raise BagError(
                f"{self.path}: its chunks decompress to more than {self.limits.max_ratio:g} x the file's size "
                f"({self.size} B; a decompression bomb?); raise CPT_BAG_MAX_RATIO to read it anyway")
        self.left -= n


_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_CHANNEL_ID = struct.Struct("<H")
_CHUNK_HEAD = struct.Struct("<BQQQQII")  # opcode, length, start, end, uncompressed size, crc, compression length
_RECORD_OPCODES = frozenset(int(o) for o in Opcode)
_COMPRESSIONS = ("", "none", "zstd", "lz4")
_SCAN_BLOCK = 1 << 20
_RECORD_CLASSES = {Opcode.HEADER: Header, Opcode.FOOTER: Footer, Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel,
                   Opcode.CHUNK: Chunk, Opcode.METADATA: Metadata, Opcode.DATA_END: DataEnd,
                   Opcode.STATISTICS: McapStatistics}


def _decompress(chunk: Chunk, limit: int) -> bytes:
    """The chunk's records, decompressed into at most ``limit`` bytes and exactly the size it claims."""
    n = chunk.uncompressed_size
    if n > limit:
        raise _BadChunk(f"chunk claims {n} B uncompressed, over the {limit} B limit (CPT_BAG_MAX_CHUNK_MB)")
    comp = chunk.compression
    try:
        if comp in ("", "none"):
            data = chunk.data
        elif comp == "zstd":
            import zstandard

            reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data), read_across_frames=True)
            parts, got = [], 0
            while got <= n:  # never more than the claimed size + 1: a lying size is caught, not obeyed
                part = reader.read(n + 1 - got)
                if not part:
                    break
                parts.append(part)
                got += len(part)
            data = b"".join(parts)
        elif comp == "lz4":
            import lz4.frame

            data = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=n + 1)
        else:
            raise _BadChunk(f"unknown chunk compression {comp[:20]!r}")
    except _BadChunk:
        raise
    except Exception as exc:  # noqa: BLE001 - zstd/lz4 errors on corrupt data
        raise _BadChunk(f"{comp} data does not decompress ({_first_line(exc)})") from None
    if len(data) != n:
        raise _BadChunk(f"chunk decompresses to more than the {n} B it claims" if len(data) > n else
                        f"chunk decompresses to {len(data)} B, not the {n} B it claims")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise _BadChunk("chunk crc mismatch")
    return data


def _chunk_records(data: bytes, counts: dict[int, int] | None = None) -> list[McapRecord]:
    """Schema, Channel and Message records of decompressed chunk data; each record must lie inside
    the chunk, and opcode 0 (reserved) means garbage, not a record to skip. Messages are cut from
    the buffer directly (their fixed 22-byte header, then the data); ``counts``: only count the
    messages per channel (a check pass), building none."""
    n = len(data)
    out: list[McapRecord] = []
    pos = 0
    try:
        while pos < n:
            if n - pos < 9:
                raise _BadChunk("a record cut short inside the chunk")
            op, length = _HEAD.unpack_from(data, pos)
            start = pos + 9
            pos = start + length
            if pos > n:
                raise _BadChunk(f"a record (opcode 0x{op:02x}) runs past the chunk's end")
            if op == Opcode.MESSAGE:
                if length < 22:
                    raise _BadChunk("a message record shorter than its header")
                if counts is not None:
                    (cid,) = _CHANNEL_ID.unpack_from(data, start)
                    counts[cid] = counts.get(cid, 0) + 1
                    continue
                cid, seq, log_time, publish_time = _MESSAGE_HEAD.unpack_from(data, start)
                out.append(Message(channel_id=cid, sequence=seq, log_time=log_time, publish_time=publish_time,
                                   data=data[start + 22:pos]))
            elif op in (Opcode.CHANNEL, Opcode.SCHEMA):
                out.append(_RECORD_CLASSES[op].read(ReadDataStream(io.BytesIO(data[start:pos]))))
            elif op == 0:
                raise _BadChunk("opcode 0x00 inside the chunk")
    except _BadChunk:
        raise
    except Exception as exc:  # noqa: BLE001 - struct/utf-8/EndOfFile errors inside garbage
        raise _BadChunk(f"unreadable record inside the chunk ({_first_line(exc)})") from None
    return out


def _parse(op: int, body: bytes) -> McapRecord:
    """One record from its body bytes (so a broken record can never read past its own length)."""
    stream = ReadDataStream(io.BytesIO(body))
    if op == Opcode.MESSAGE:
        if len(body) < 22:
            raise ValueError("a message record shorter than its header")
        return Message.read(stream, len(body))
    return _RECORD_CLASSES[op].read(stream)


def topic_list(names, shown: int = 5) -> str:
    """Topic names for a one-line message: the first ``shown``, then how many more."""
    names = list(names)
    text = ", ".join(n[:60] for n in names[:shown])
    return text + (f" and {len(names) - shown} more" if len(names) > shown else "")


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    line = text.splitlines()[0] if text else type(exc).__name__
    return line[:160]


def _regular_file(path: Path) -> IO[bytes]:
    """Open ``path`` for reading if it is a regular file (cpt_mission.files: a FIFO, a device or a
    folder is refused without blocking on it or reading endless bytes from it)."""
    try:
        return open_regular(path)
    except NotAFile as exc:
        raise BagError(f"{path} is {exc.kind}, not a bag file") from None
    except OSError as exc:
        raise BagError(f"cannot read {path}: {exc.strerror or exc}") from None


class BagReader:
    """Open an MCAP bag (profile ``ros2``) and index it. Raises BagError for anything unreadable.

    Attributes
    ----------
    profile, library : from the MCAP Header.
    topics : topic name → TopicInfo (counts of the messages that can be read).
    statistics : the Statistics record when the file is complete, else counted while scanning.
    has_summary : whether the file ends with a footer and the closing magic (closed cleanly).
    recovery : None for a complete file, else what a truncated one lost.
    gaps : corrupt stretches skipped (reading resumed at the next whole chunk); found on opening,
        or while reading messages of a file indexed by its summary (``verify`` finds all).
    metadata : MCAP Metadata records, name → dict.
    compression : chunk compressions used (e.g. {"zstd"}).
    notes : one-line remarks for the user (e.g. a topic decoded with an older definition).
    limits : what the chunks may decompress to (``Limits.from_env()`` by default).
    """

    def __init__(self, path: str | Path, limits: Limits | None = None) -> None:
        self.path = Path(path)
        self.limits = limits or Limits.from_env()
        self.profile = ""
        self.library = ""
        self.metadata: dict[str, dict[str, str]] = {}
        self.compression: set[str] = set()
        self.statistics: Statistics | None = None
        self.recovery: Recovery | None = None
        self.gaps: list[Gap] = []
        self.notes: list[str] = []
        self.has_summary = False
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunks: list[ChunkIndex] = []
        self._hints: list[int] = []  # chunk offsets of a summary too damaged to use, for resyncing
        self._loose_messages = False  # messages outside chunks (not what rosbag2 or cpt write)
        self._in_order = True  # every message logged no earlier than the ones before it in the file
        self._last_log: int | None = None  # log time of the last message walked (for Recovery)
        self._factory = DecoderFactory()  # mcap_ros2: decoders from the bag's schemas, one per schema
        self._classes: dict[str, Any] = {}
        with _regular_file(self.path) as f:
            try:
                self.size = f.seek(0, io.SEEK_END)
                f.seek(0)
                if f.read(MAGIC_SIZE) != MAGIC:
                    raise BagError(f"{self.path} is not an MCAP file (no MCAP magic at its start)")
                if not self._open_from_summary(f):
                    self._scan(f)
            except OSError as exc:
                raise BagError(f"cannot read {self.path}: {exc.strerror or exc}") from None
        self.topics = self._topic_infos()

    # opening ---------------------------------------------------------------------------------
    def _check_profile(self, header: Header) -> None:
        self.profile, self.library = header.profile, header.library
        if self.profile != "ros2":
            raise BagError(f"{self.path}: MCAP profile is {self.profile[:40]!r}, not 'ros2' (not a rosbag2 bag)")

    def _gap(self, start: int, end: int, reason: str) -> None:
        if not any(g.start == start for g in self.gaps):
            self.gaps.append(Gap(start, end, reason))
            self.gaps.sort(key=lambda g: g.start)

    def _budget(self) -> _Budget:
        return _Budget(self.limits, self.path, self.size)

    def _summary(self, f: IO[bytes]) -> dict[str, Any] | None:
        """The summary section's records (schemas, channels, chunk and metadata indexes, statistics),
        read within its bounds and checked against the footer's CRC; None if absent or damaged."""
        footer_at = self.size - MAGIC_SIZE - 9 - 20
        if footer_at < MAGIC_SIZE:
            return None
        f.seek(footer_at)
        raw = f.read(9 + 20)
        op, length = _HEAD.unpack_from(raw)
        if op != Opcode.FOOTER or length != 20:
            return None
        start, _offsets, crc = struct.unpack_from("<QQI", raw, 9)
        if start == 0 or not MAGIC_SIZE <= start <= footer_at:
            return None
        f.seek(start)
        body = f.read(footer_at - start)
        if crc and zlib.crc32(raw[:-4], zlib.crc32(body)) != crc:
            return None
        out: dict[str, Any] = {"schemas": {}, "channels": {}, "chunk_indexes": [], "metadata_indexes": [],
                               "statistics": None}
        pos = 0
        while pos < len(body):
            if len(body) - pos < 9:
                return None
            op, length = _HEAD.unpack_from(body, pos)
            rec_body = body[pos + 9:pos + 9 + length]
            if len(rec_body) != length:
                return None
            stream = ReadDataStream(io.BytesIO(rec_body))
            try:
                if op == Opcode.SCHEMA:
                    r = Schema.read(stream)
                    out["schemas"][r.id] = r
                elif op == Opcode.CHANNEL:
                    r = Channel.read(stream)
                    out["channels"][r.id] = r
                elif op == Opcode.CHUNK_INDEX:
                    out["chunk_indexes"].append(ChunkIndex.read(stream))
                elif op == Opcode.METADATA_INDEX:
                    out["metadata_indexes"].append(MetadataIndex.read(stream))
                elif op == Opcode.STATISTICS:
                    out["statistics"] = McapStatistics.read(stream)
                elif op in (Opcode.CHUNK, Opcode.MESSAGE) or op == 0 or op not in _RECORD_OPCODES:
                    return None  # data in the summary section: not a summary
            except Exception:  # noqa: BLE001 - a damaged summary record
                return None
            pos += 9 + length
        return out

    def _open_from_summary(self, f: IO[bytes]) -> bool:
        """Index a cleanly closed file from its summary section only; False if it has no usable one."""
        f.seek(self.size - MAGIC_SIZE)
        if self.size < 2 * MAGIC_SIZE or f.read(MAGIC_SIZE) != MAGIC:
            return False
        summary = self._summary(f)
        if summary is None:
            return False
        self._hints = sorted(c.chunk_start_offset for c in summary["chunk_indexes"]
                             if MAGIC_SIZE <= c.chunk_start_offset < self.size)
        st = summary["statistics"]
        chunks = summary["chunk_indexes"]
        if (st is None or (st.message_count and not chunks)
                or not set(st.channel_message_counts) <= set(summary["channels"])
                or len(summary["metadata_indexes"]) != st.metadata_count
                or any(c.chunk_start_offset < MAGIC_SIZE or c.chunk_start_offset + c.chunk_length > self.size
                       for c in chunks)):
            return False  # not enough to describe the file without reading it
        try:
            header = self._record_at(f, MAGIC_SIZE, Opcode.HEADER)
        except Exception:  # noqa: BLE001 - a damaged header: the walk names it
            return False
        self._check_profile(header)
        for mi in summary["metadata_indexes"]:  # one damaged record costs that record only
            try:
                rec = self._record_at(f, mi.offset, Opcode.METADATA)
                self.metadata[rec.name] = dict(rec.metadata)
            except Exception as exc:  # noqa: BLE001 - garbage where the index points
                self._gap(mi.offset, mi.offset + mi.length,
                          f"metadata record {mi.name[:40]!r} unreadable ({_first_line(exc)})")
        self._schemas, self._channels = dict(summary["schemas"]), dict(summary["channels"])
        self._chunks = sorted(chunks, key=lambda c: c.chunk_start_offset)
        self.compression = {c.compression or "none" for c in self._chunks}
        self.statistics = self._stats(st)
        self.has_summary = True
        return True

    def _record_at(self, f: IO[bytes], offset: int, opcode: int) -> McapRecord:
        """The record of ``opcode`` at ``offset`` (ValueError if another or cut short)."""
        f.seek(offset)
        head = f.read(9)
        if len(head) < 9:
            raise ValueError("cut short")
        op, length = _HEAD.unpack(head)
        if op != opcode or length > self.size - offset - 9:
            raise ValueError(f"opcode 0x{op:02x}, length {length}")
        return _parse(op, f.read(length))

    def _chunk_at(self, f: IO[bytes], offset: int, budget: _Budget,
                  counts: dict[int, int] | None = None) -> tuple[Chunk, int, list[McapRecord]]:
        """(chunk, its end offset, its records) of the chunk record at ``offset``; _BadChunk if unusable.
        Its claimed size is charged to ``budget`` before anything is decompressed (resync trials too)."""
        f.seek(offset)
        head = f.read(9)
        if len(head) < 9:
            raise _BadChunk("chunk cut short")
        op, length = _HEAD.unpack(head)
        if op != Opcode.CHUNK or length > self.size - offset - 9:
            raise _BadFraming(f"no chunk record at offset {offset}")
        try:
            chunk = _parse(op, f.read(length))
        except Exception as exc:  # noqa: BLE001
            raise _BadFraming(f"unreadable chunk header ({_first_line(exc)})") from None
        if 8 * 3 + 4 + 4 + len(chunk.compression.encode()) + 8 + len(chunk.data) != length:
            raise _BadFraming("the chunk's lengths disagree")
        if chunk.uncompressed_size > self.limits.max_chunk_bytes:
            raise _BadChunk(f"chunk claims {chunk.uncompressed_size} B uncompressed, over the "
                            f"{self.limits.max_chunk_bytes} B limit (CPT_BAG_MAX_CHUNK_MB)")
        budget.take(chunk.uncompressed_size)  # before decompressing
        return chunk, offset + 9 + length, _chunk_records(_decompress(chunk, chunk.uncompressed_size), counts)

    def _plausible_chunk(self, buf: bytes, i: int, offset: int) -> bool:
        """Whether the bytes at ``buf[i:]`` (file ``offset``) can start a chunk record: its lengths
        agree, its compression is known and it ends inside the file. Cheap; the CRC decides."""
        if len(buf) - i < _CHUNK_HEAD.size:
            return False
        op, length, t0, t1, usize, _crc, clen = _CHUNK_HEAD.unpack_from(buf, i)
        if op != Opcode.CHUNK or clen > 4 or t0 > t1 or usize > self.limits.max_chunk_bytes:
            return False
        if length > self.size - offset - 9 or len(buf) - i < _CHUNK_HEAD.size + clen + 8:
            return False
        comp = bytes(buf[i + _CHUNK_HEAD.size:i + _CHUNK_HEAD.size + clen])
        (rlen,) = struct.unpack_from("<Q", buf, i + _CHUNK_HEAD.size + clen)
        return comp.decode("latin-1") in _COMPRESSIONS and length == 8 * 3 + 4 + 4 + clen + 8 + rlen

    def _record_starts(self, f: IO[bytes], offset: int) -> bool:
        """Whether a plausible record header (known opcode, length inside the file) is at ``offset``."""
        if offset == self.size:
            return True
        f.seek(offset)
        head = f.read(9)
        if len(head) < 9:
            return False
        op, length = _HEAD.unpack(head)
        return op in _RECORD_OPCODES and op != 0 and length <= self.size - offset - 9

    def _resync(self, f: IO[bytes], start: int, budget: _Budget) -> int | None:
        """Offset of the first whole chunk at or after ``start``: the summary's chunk index first
        when there is one, else the bytes scanned for a chunk opcode whose header and CRC check out."""
        for off in self._hints:
            if off >= start:
                try:
                    self._chunk_at(f, off, budget)
                    return off
                except _BadChunk:
                    continue
        pos = start
        while pos < self.size:
            f.seek(pos)
            buf = f.read(_SCAN_BLOCK + 64)
            i = buf.find(b"\x06")
            while 0 <= i < _SCAN_BLOCK:
                if self._plausible_chunk(buf, i, pos + i):
                    try:
                        self._chunk_at(f, pos + i, budget)
                        return pos + i
                    except _BadChunk:
                        pass
                i = buf.find(b"\x06", i + 1)
            pos += _SCAN_BLOCK
        return None

    def _walk(self, f: IO[bytes], budget: _Budget) -> Iterator[tuple[int, int, McapRecord, list[McapRecord] | None]]:
        """(offset, end, record, a chunk's records or None) of each readable record after the magic,
        in file order. A corrupt record is skipped up to the next whole chunk (a Gap); the walk ends
        at the footer or where the file is cut (``recovery``, set once)."""
        pos = MAGIC_SIZE
        while pos < self.size:
            f.seek(pos)
            head = f.read(9)
            if len(head) < 9:
                self._cut(f, "incomplete record header", pos)
                return
            op, length = _HEAD.unpack(head)
            end = pos + 9 + length
            problem = None
            if op not in _RECORD_OPCODES or op == 0:
                problem = f"no record at offset {pos} (opcode 0x{op:02x})"
            elif end > self.size:
                problem = f"record (opcode 0x{op:02x}) at offset {pos} runs {end - self.size} B past the end of the file"
            rec = inner = None
            framed = False  # the record's length can be trusted although its content cannot
            if problem is None and op == Opcode.CHUNK:
                try:
                    rec, _, inner = self._chunk_at(f, pos, budget)
                except _BadChunk as exc:
                    problem = f"chunk at offset {pos}: {exc}"
                    framed = not isinstance(exc, _BadFraming)
            elif problem is None and op in (Opcode.HEADER, Opcode.FOOTER, Opcode.SCHEMA, Opcode.CHANNEL,
                                            Opcode.MESSAGE, Opcode.METADATA, Opcode.DATA_END, Opcode.STATISTICS):
                try:
                    rec = _parse(op, f.read(length))
                except Exception as exc:  # noqa: BLE001 - garbage in a record (struct, utf-8, EndOfFile)
                    problem = f"record (opcode 0x{op:02x}) at offset {pos} unreadable ({_first_line(exc)})"
            if problem is not None:
                if pos == MAGIC_SIZE and not self.profile:
                    raise BagError(f"{self.path}: unreadable MCAP header ({problem})")
                nxt = end if framed and self._record_starts(f, end) else self._resync(f, pos + 1, budget)
                if nxt is None:
                    if end > self.size and op in _RECORD_OPCODES and op != 0:
                        self._cut(f, None, pos)  # a record cut by the end of the file: a crash
                    else:
                        self._cut(f, f"corrupt record ({problem})", pos)
                    return
                self._gap(pos, nxt, problem)
                pos = nxt
                continue
            if rec is not None:
                yield pos, end, rec, inner
            if op == Opcode.FOOTER:
                f.seek(end)
                if f.read(MAGIC_SIZE) != MAGIC:
                    self._cut(f, "footer not followed by the closing magic", end)
                return
            pos = end
        self._cut(f, "file ends without a footer", pos)

    def _scan(self, f: IO[bytes]) -> None:
        """Walk every record once (one chunk in memory at a time) and index what is readable."""
        counts: dict[int, int] = {}
        t_min: int | None = None
        t_max: int | None = None
        n_chunks = 0
        file_stats: McapStatistics | None = None
        in_data, footer = True, False

        def seen(m: Message) -> None:
            nonlocal t_min, t_max
            counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
            if t_max is not None and m.log_time < t_max:
                self._in_order = False
            t_min = m.log_time if t_min is None else min(t_min, m.log_time)
            t_max = m.log_time if t_max is None else max(t_max, m.log_time)

        self._last_log = None
        for pos, end, rec, inner in self._walk(f, self._budget()):
            if isinstance(rec, Header):
                self._check_profile(rec)
            elif not self.profile:
                raise BagError(f"{self.path}: no MCAP header before the first record")
            elif isinstance(rec, Chunk):
                cids: set[int] = set()
                for r in inner or []:
                    if isinstance(r, Message):
                        cids.add(r.channel_id)
                        seen(r)
                    else:
                        self._register(r)
                n_chunks += 1
                self.compression.add(rec.compression or "none")
                self._chunks.append(ChunkIndex(
                    message_start_time=rec.message_start_time, message_end_time=rec.message_end_time,
                    chunk_start_offset=pos, chunk_length=end - pos,
                    message_index_offsets=dict.fromkeys(sorted(cids), 0), message_index_length=0,
                    compression=rec.compression, compressed_size=len(rec.data),
                    uncompressed_size=rec.uncompressed_size))
            elif isinstance(rec, Message) and in_data:
                self._loose_messages = True
                seen(rec)
            elif isinstance(rec, Metadata):
                self.metadata[rec.name] = dict(rec.metadata)
            elif isinstance(rec, DataEnd):
                in_data = False
            elif isinstance(rec, McapStatistics):
                file_stats = rec
            elif isinstance(rec, Footer):
                footer = True
            elif in_data:
                self._register(rec)
            self._last_log = t_max
        if not self.profile:
            raise BagError(f"{self.path} is an MCAP file cut short before its header")
        if self.recovery is not None and self.recovery.last_log_time is None and t_max is not None:
            self.recovery = dataclasses.replace(self.recovery, last_log_time=t_max)
        self.has_summary = footer and self.recovery is None
        unknown = sum(n for cid, n in counts.items() if cid not in self._channels)
        if unknown:
            self.notes.append(f"{unknown} messages belong to channels whose record was lost (in a skipped stretch)")
        if file_stats is not None and self.recovery is None and not self.gaps:
            self.statistics = self._stats(file_stats)
        else:
            self.statistics = Statistics(sum(counts.values()), len(self._schemas), len(self._channels), 0,
                                         len(self.metadata), n_chunks, t_min or 0, t_max or 0, counts)

    def _register(self, rec: object) -> None:
        if isinstance(rec, Schema):
            self._schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            self._channels[rec.id] = rec

    def _cut(self, f: IO[bytes], reason: str | None, off: int) -> None:
        """Record what the bytes from ``off`` on held (once); ``reason`` None: a record cut short
        (read its opcode and, for a chunk, the time range its header announces)."""
        if self.recovery is not None:
            return
        part: tuple[int, int] | None = None
        if reason is None:
            f.seek(off)
            head = ReadDataStream(f)
            try:
                op = head.read1()
                head.read8()
                reason = f"incomplete record (opcode 0x{op:02x})"
                if op == Opcode.CHUNK:
                    part = (head.read8(), head.read8())
            except Exception:  # noqa: BLE001 - fewer bytes than a record header (EndOfFile, struct.error)
                reason = reason or "incomplete record header"
        self.recovery = Recovery(reason, self.size, off, self.size - off, self._last_log,
                                 *(part or (None, None)))

    @staticmethod
    def _stats(st: McapStatistics) -> Statistics:
        return Statistics(st.message_count, st.schema_count, st.channel_count, st.attachment_count,
                          st.metadata_count, st.chunk_count, st.message_start_time, st.message_end_time,
                          dict(st.channel_message_counts))

    def verify(self) -> dict[int, int]:
        """Read every chunk once (decompress, CRC, records) and record each bad one as a Gap; the
        messages per channel that can be read. A file opened from its summary is checked this way
        (``cpt bag info``); a scanned one was checked while scanning."""
        counts: dict[int, int] = {}
        with _regular_file(self.path) as f:
            budget = self._budget()
            for c in self._chunks:
                mine: dict[int, int] = {}
                try:
                    self._chunk_at(f, c.chunk_start_offset, budget, mine)
                except _BadChunk as exc:
                    self._gap(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length,
                              f"chunk at offset {c.chunk_start_offset}: {exc}")
                    continue
                for cid, k in mine.items():
                    counts[cid] = counts.get(cid, 0) + k
        if self.gaps and self.has_summary and self.statistics is not None:
            st = self.statistics
            self.statistics = dataclasses.replace(st, message_count=sum(counts.values()), channel_message_counts=counts)
            self.topics = self._topic_infos()
        return counts

    def corruption(self) -> str | None:
        """One line naming the corrupt stretches skipped (the first one's reason), or None."""
        if not self.gaps:
            return None
        g = self.gaps[0]
        n = len(self.gaps)
        lost = sum(x.end - x.start for x in self.gaps)
        more = f"; {n - 1} more: cpt bag info lists them" if n > 1 else ""
        return (f"{n} corrupt stretch{'es' if n != 1 else ''} skipped ({lost} B), first bytes {g.start}..{g.end}: "
                f"{g.reason[:90]}{more}")

    def damage(self, brief: bool = False) -> str | None:
        """One line naming what is wrong with the file (corrupt stretches, cut short), or None;
        ``brief``: the counts only (for an error line that says something else too)."""
        if brief:
            parts = [f"{len(self.gaps)} corrupt stretch{'es' if len(self.gaps) != 1 else ''} skipped" if self.gaps
                     else "", f"cut short at byte {self.recovery.read_bytes}" if self.recovery else ""]
        else:
            parts = [self.corruption() or "", f"truncated: {self.recovery.describe()}" if self.recovery else ""]
        return "; ".join(p for p in parts if p) or None

    # description ----------------------------------------------------------------------------
    def _topic_infos(self) -> dict[str, TopicInfo]:
        counts = self.statistics.channel_message_counts if self.statistics else {}
        out = {}
        for cid, ch in sorted(self._channels.items()):
            sch = self._schemas.get(ch.schema_id)
            try:
                profiles = qos_mod.parse_offered_qos_profiles(ch.metadata.get("offered_qos_profiles", ""))
            except BagError as exc:
                raise BagError(f"{self.path}: topic {ch.topic}: {exc}") from None
            out[ch.topic] = TopicInfo(
                ch.topic, sch.name if sch else "", counts.get(cid, 0), profiles, ch.metadata.get("topic_type_hash", ""),
                ch.message_encoding, sch.encoding if sch else "",
                sch.data.decode("utf-8", "replace") if sch else "", cid)
        return out

    def raw_qos(self, topic: str) -> str:
        """The channel's recorded ``offered_qos_profiles`` YAML, as it is in the file."""
        return self._channels[self.topics[topic].channel_id].metadata.get("offered_qos_profiles", "")

    @property
    def message_count(self) -> int:
        return self.statistics.message_count if self.statistics else 0

    @property
    def start_time(self) -> int:
        return self.statistics.message_start_time if self.statistics and self.message_count else 0

    @property
    def end_time(self) -> int:
        return self.statistics.message_end_time if self.statistics and self.message_count else 0

    @property
    def duration(self) -> int:
        return self.end_time - self.start_time

    # messages -------------------------------------------------------------------------------
    def require_topics(self, topics: Iterable[str] | None) -> list[str]:
        """``topics`` (default: all), each checked to be in the bag (BagError naming the missing)."""
        if topics is None:
            return list(self.topics)
        wanted = list(dict.fromkeys(topics))
        unknown = set(wanted) - set(self.topics)
        if unknown:
            raise BagError(f"{self.path} has no topic {topic_list(sorted(unknown))} "
                           f"(topics: {topic_list(self.topics) or 'none'})")
        return wanted

    def _records(self, topics: list[str]) -> Iterator[tuple[Channel, Message]]:
        """(channel, message) of ``topics`` in log_time order, read one chunk at a time; a chunk
        that turns out corrupt is skipped and named in ``gaps``."""
        wanted = set(topics)
        if not wanted or not self.message_count:
            return
        with _regular_file(self.path) as f:
            budget = self._budget()
            if not self._loose_messages:
                yield from self._indexed(f, wanted, budget)
                return
            found = self._file_order(f, wanted, budget)
            if not self._in_order:  # only a hand-made bag: unchunked and out of order
                found = iter(sorted(found, key=lambda cm: cm[1].log_time))
            yield from found

    def _indexed(self, f: IO[bytes], wanted: set[str], budget: _Budget) -> Iterator[tuple[Channel, Message]]:
        """Messages of the indexed chunks that may hold a wanted topic, in the order of mcap's
        SeekingReader (log_time, then file position), one chunk in memory at a time unless chunks
        overlap in log time; each chunk is sorted in C instead of through a Python-level heap."""
        cids = {cid for cid, ch in self._channels.items() if ch.topic in wanted}
        chunks = sorted((c for c in self._chunks
                         if not c.message_index_offsets or not cids.isdisjoint(c.message_index_offsets)),
                        key=lambda c: (c.message_start_time, c.chunk_start_offset))
        group: list[ChunkIndex] = []
        group_end = 0
        for c in chunks:
            if group and c.message_start_time > group_end:  # every later message is logged after the group's
                yield from self._merged(f, group, cids, budget)
                group = []
            group_end = max(group_end, c.message_end_time) if group else c.message_end_time
            group.append(c)
        if group:
            yield from self._merged(f, group, cids, budget)

    def _merged(self, f: IO[bytes], group: list[ChunkIndex], cids: set[int], budget: _Budget
                ) -> Iterator[tuple[Channel, Message]]:
        per_chunk = []
        for c in sorted(group, key=lambda c: c.chunk_start_offset):
            try:
                _, _, recs = self._chunk_at(f, c.chunk_start_offset, budget)
            except _BadChunk as exc:
                self._gap(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length,
                          f"chunk at offset {c.chunk_start_offset}: {exc}")
                continue
            msgs = [r for r in recs if isinstance(r, Message) and r.channel_id in cids]
            msgs.sort(key=_LOG_TIME)  # stable: file order among equal log times
            per_chunk.append(msgs)
        if not per_chunk:
            return
        chans = self._channels
        merged = per_chunk[0] if len(per_chunk) == 1 else heapq.merge(*per_chunk, key=_LOG_TIME)
        for m in merged:
            yield chans[m.channel_id], m

    def _file_order(self, f: IO[bytes], wanted: set[str], budget: _Budget) -> Iterator[tuple[Channel, Message]]:
        """Messages of an unchunked file in file order, up to the readable end, skipping the gaps."""
        for _, _, rec, inner in self._walk(f, budget):
            for r in (inner if inner is not None else [rec]):
                if isinstance(r, Message):
                    ch = self._channels.get(r.channel_id)
                    if ch is not None and ch.topic in wanted:
                        yield ch, r
            if isinstance(rec, DataEnd):
                return

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Messages of ``topics`` (default all) in log_time order, as a generator (constant memory)."""
        names = self.require_topics(topics)
        types = {t: self.topics[t].type for t in names}
        for ch, m in self._records(names):
            yield BagMessage(ch.topic, types[ch.topic], m.log_time, m.publish_time, m.data, m.sequence)

    def stamped(self, topic: str) -> bool:
        """Whether the topic's type starts with a std_msgs/Header (its recorded definition, else the
        installed class): then ``header_stamp_ns`` reads a message's stamp from its bytes."""
        info = self.topics[topic]
        if info.definition:
            return schema.has_header(info.definition)
        fields = list(getattr(self.message_class(topic), "_fields_and_field_types", {}).items())
        return bool(fields) and fields[0] == ("header", "std_msgs/Header")

    def message_class(self, topic: str):
        """The installed rclpy class of a topic's type; BagError naming the topic if not installed."""
        info = self.topics[topic]
        cls = self._classes.get(info.type)
        if cls is None:
            from cpt_bag.msgtypes import get_message_class

            if info.message_encoding != "cdr":
                raise BagError(f"topic {topic}: message encoding {info.message_encoding!r} is not cdr")
            try:
                cls = get_message_class(info.type)
            except ValueError as exc:
                raise BagError(f"topic {topic} has type {info.type!r}, which is not installed here ({exc})") from None
            self._classes[info.type] = cls
        return cls

    def definition_changed(self, topic: str) -> bool:
        """True if the topic was recorded with another definition of its type than the installed one
        (the recorded RIHS01 type hash differs; a bag without hashes is assumed to match)."""
        from .schema import type_hash

        info = self.topics[topic]
        installed = type_hash(info.type)
        return bool(info.type_hash and installed and info.type_hash != installed)

    def decoder(self, topic: str) -> Callable[[bytes], Any]:
        """CDR bytes → message for a topic. The type must be installed (BagError otherwise). If the
        bag recorded the installed definition, the installed rclpy class decodes (fast, and messages
        equal the recorded ones); if it recorded another (an older cpt_interfaces), mcap_ros2's
        decoder for the bag's own schema does, cached per schema, and its messages have the
        recorded fields only (callers test new fields with hasattr)."""
        info = self.topics[topic]
        ch = self._channels[info.channel_id]
        cls = self.message_class(topic)
        sch = self._schemas.get(ch.schema_id)
        if sch is None or not self.definition_changed(topic):
            from rclpy.serialization import deserialize_message

            return functools.partial(deserialize_message, message_type=cls)
        try:
            dec = self._factory.decoder_for(ch.message_encoding, sch)  # cached per schema id
        except Exception as exc:  # noqa: BLE001 - any schema problem: one line for the user
            raise BagError(f"topic {topic}: recorded with another definition of {info.type} whose schema "
                           f"cannot be decoded ({_first_line(exc)})") from None
        if dec is None:
            raise BagError(f"topic {topic}: recorded with another definition of {info.type} in a "
                           f"{sch.encoding!r} schema, which cannot be decoded (ros2msg can)")
        note = (f"{topic} was recorded with another definition of {info.type}; decoded with the bag's own "
                "schema (fields added since are missing)")
        if note not in self.notes:
            self.notes.append(note)
        return dec

    def deserialized(self, topics: Iterable[str] | None = None,
                     raw: Iterable[str] = ()) -> Iterator[tuple[BagMessage, Any]]:
        """(BagMessage, message) in log_time order, as a generator; only ``topics`` are decoded. The
        ``raw`` topics are read in the same pass but not decoded (message None): for a caller that
        needs only what the bytes say cheaply (``header_stamp_ns``)."""
        undecoded = set(self.require_topics(raw))
        names = self.require_topics([*(topics if topics is not None else self.topics), *undecoded])
        decoders = {t: (self.topics[t].type, None if t in undecoded else self.decoder(t)) for t in names}
        for ch, m in self._records(names):
            typ, decode = decoders[ch.topic]
            if decode is None:
                yield BagMessage(ch.topic, typ, m.log_time, m.publish_time, m.data, m.sequence), None
                continue
            try:
                msg = decode(m.data)
            except Exception as exc:  # noqa: BLE001 - a corrupt record: name it, don't traceback
                raise BagError(f"topic {ch.topic}: message at log time {m.log_time / 1e9:.3f} s cannot be "
                               f"decoded as {typ} ({_first_line(exc)})") from None
            yield BagMessage(ch.topic, typ, m.log_time, m.publish_time, m.data, m.sequence), msg

