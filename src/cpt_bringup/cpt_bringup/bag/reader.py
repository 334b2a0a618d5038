"""BagReader: read our (or rosbag2's) MCAP bags, including files cut short by a crash.

The reader scans records sequentially (it does not need the summary or footer), so a bag whose
recorder was killed reads up to its last complete chunk; ``recovery`` then says what was lost.
Messages come back in log_time order; ``deserialized`` decodes them with the installed rclpy
types, one cached class per type.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import qos as qos_mod
from .errors import BagError

__all__ = ["BagMessage", "BagReader", "Recovery", "Statistics", "TopicInfo", "MAGIC"]

MAGIC = b"\x89MCAP0\r\n"
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_REC = struct.Struct("<BQ")
_MSG = struct.Struct("<HIQQ")
_CHUNK = struct.Struct("<QQQI")
_STATS = struct.Struct("<QHIIIIQQ")
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_STATISTICS, OP_METADATA, OP_DATA_END = 0x0B, 0x0C, 0x0F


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


class _Incomplete(Exception):
    pass


def _str(buf: bytes, off: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    if off + n > len(buf):
        raise _Incomplete("string runs past its record")
    return bytes(buf[off:off + n]).decode("utf-8"), off + n


def _map(buf: bytes, off: int) -> tuple[dict[str, str], int]:
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    end = off + n
    out = {}
    while off < end:
        k, off = _str(buf, off)
        v, off = _str(buf, off)
        out[k] = v
    return out, end


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise BagError(f"unsupported chunk compression {compression!r}")


class BagReader:
    """Open an MCAP bag (profile ``ros2``) and index it. Raises BagError for anything unreadable.

    Attributes
    ----------
    profile, library : from the MCAP Header.
    topics : topic name → TopicInfo (counts from what was actually read).
    statistics : the Statistics record when the file is complete, else counted while scanning.
    has_summary : whether the file ends with a summary, Statistics and footer (closed cleanly).
    recovery : None for a complete file, else what a truncated one lost.
    metadata : MCAP Metadata records, name → dict.
    compression : chunk compressions used (e.g. {"zstd"}).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            buf = self.path.read_bytes()
        except OSError as exc:
            raise BagError(f"cannot read {self.path}: {exc.strerror}") from None
        self.size = len(buf)
        if not buf.startswith(MAGIC):
            raise BagError(f"{self.path} is not an MCAP file (no MCAP magic at its start)")
        self.profile = ""
        self.library = ""
        self.metadata: dict[str, dict[str, str]] = {}
        self.compression: set[str] = set()
        self.statistics: Statistics | None = None
        self.recovery: Recovery | None = None
        self.notes: list[str] = []  # one-line remarks for the user (e.g. an older message definition)
        self.has_summary = False
        self._schemas: dict[int, tuple[str, str, str]] = {}
        self._channels: dict[int, tuple[str, str, str, dict[str, str]]] = {}
        self._messages: list[tuple[int, int, int, int, bytes]] = []  # log, publish, channel, seq, data
        self._chunk_count = 0
        self._scan(buf)
        if self.profile != "ros2":
            raise BagError(f"{self.path}: MCAP profile is {self.profile!r}, not 'ros2' (not a rosbag2 bag)")
        logs = [m[0] for m in self._messages]
        if any(a > b for a, b in zip(logs, logs[1:], strict=False)):
            self._messages.sort(key=lambda m: m[0])  # stable: arrival order within equal log times
        self.topics = self._topic_infos()
        if self.statistics is None or self.recovery is not None:
            self.statistics = self._counted_statistics()
        self._classes: dict[str, Any] = {}

    # scanning -------------------------------------------------------------------------------
    def _scan(self, buf: bytes) -> None:
        off, end = len(MAGIC), len(buf)
        in_data = True
        last_log: int | None = None
        while True:
            if off == end:
                if in_data or not self.has_summary:
                    self._truncated("file ends without a footer", off, last_log)
                return
            if off + 9 > end:
                self._truncated("incomplete record header", off, last_log)
                return
            op, length = _REC.unpack_from(buf, off)
            body = off + 9
            if body + length > end:
                part = None
                if op == OP_CHUNK and body + 16 <= end:
                    part = struct.unpack_from("<QQ", buf, body)
                self._truncated(f"incomplete record (opcode 0x{op:02x})", off, last_log, part)
                return
            rec = buf[body:body + length]
            try:
                if op == OP_CHUNK:
                    t0, t1, usize, crc = _CHUNK.unpack_from(rec, 0)
                    comp, o = _str(rec, _CHUNK.size)
                    (clen,) = _U64.unpack_from(rec, o)
                    data = _decompress(rec[o + 8:o + 8 + clen], comp, usize)
                    if crc and zlib.crc32(data) != crc:
                        raise _Incomplete("chunk CRC mismatch")
                    self.compression.add(comp or "none")
                    self._chunk_count += 1
                    last_log = self._records(data, last_log)
                elif op == OP_FOOTER:
                    self.has_summary = True
                    if buf[body + length:] != MAGIC:
                        self._truncated("footer not followed by the closing magic", body + length, last_log)
                    return
                elif op == OP_DATA_END:
                    in_data = False
                elif op == OP_STATISTICS:
                    st = _STATS.unpack_from(rec, 0)
                    (n,) = _U32.unpack_from(rec, _STATS.size)
                    o = _STATS.size + 4
                    counts = {}
                    for _ in range(n // 10):
                        cid, c = struct.unpack_from("<HQ", rec, o)
                        counts[cid] = c
                        o += 10
                    self.statistics = Statistics(*st, counts)
                elif in_data:
                    last_log = self._records(rec, last_log, single=op)
            except BagError:
                raise
            except Exception as exc:  # noqa: BLE001 - any undecodable record ends the readable part
                self._truncated(f"corrupt record (opcode 0x{op:02x}: {exc})", off, last_log)
                return
            off = body + length

    def _truncated(self, reason: str, off: int, last_log: int | None,
                   partial: tuple[int, int] | None = None) -> None:
        if off <= len(MAGIC) and not self.profile:
            raise BagError(f"{self.path} is an MCAP file cut short before its header ({reason})")
        self.recovery = Recovery(reason, self.size, off, self.size - off, last_log,
                                 *(partial or (None, None)))

    def _records(self, data: bytes, last_log: int | None, single: int | None = None) -> int | None:
        """Parse Header/Schema/Channel/Message/Metadata records (a chunk's content, or one record)."""
        if single is not None:
            items = [(single, data)]
        else:
            items = self._split(data)
        msgs = self._messages
        for op, rec in items:
            if op == OP_MESSAGE:
                cid, seq, log, pub = _MSG.unpack_from(rec, 0)
                msgs.append((log, pub, cid, seq, bytes(rec[_MSG.size:])))
                if last_log is None or log > last_log:
                    last_log = log
            elif op == OP_SCHEMA:
                (sid,) = _U16.unpack_from(rec, 0)
                name, o = _str(rec, 2)
                enc, o = _str(rec, o)
                (n,) = _U32.unpack_from(rec, o)
                self._schemas[sid] = (name, enc, bytes(rec[o + 4:o + 4 + n]).decode("utf-8", "replace"))
            elif op == OP_CHANNEL:
                cid, sid = struct.unpack_from("<HH", rec, 0)
                topic, o = _str(rec, 4)
                enc, o = _str(rec, o)
                meta, o = _map(rec, o)
                self._channels[cid] = (topic, enc, sid, meta)
            elif op == OP_HEADER:
                self.profile, o = _str(rec, 0)
                self.library, o = _str(rec, o)
            elif op == OP_METADATA:
                name, o = _str(rec, 0)
                self.metadata[name], o = _map(rec, o)
        return last_log

    @staticmethod
    def _split(data: bytes) -> Iterator[tuple[int, bytes]]:
        off, end = 0, len(data)
        mv = memoryview(data)
        while off < end:
            op, length = _REC.unpack_from(data, off)
            body = off + 9
            if body + length > end:
                raise _Incomplete("record runs past its chunk")
            yield op, mv[body:body + length]
            off = body + length

    # description ----------------------------------------------------------------------------
    def _topic_infos(self) -> dict[str, TopicInfo]:
        counts: dict[int, int] = {}
        for m in self._messages:
            counts[m[2]] = counts.get(m[2], 0) + 1
        out = {}
        for cid, (topic, enc, sid, meta) in sorted(self._channels.items()):
            name, senc, text = self._schemas.get(sid, ("", "", ""))
            try:
                profiles = qos_mod.parse_offered_qos_profiles(meta.get("offered_qos_profiles", ""))
            except BagError as exc:
                raise BagError(f"{self.path}: topic {topic}: {exc}") from None
            out[topic] = TopicInfo(topic, name, counts.get(cid, 0), profiles, meta.get("topic_type_hash", ""),
                                   enc, senc, text, cid)
        return out

    def _counted_statistics(self) -> Statistics:
        counts: dict[int, int] = {}
        for m in self._messages:
            counts[m[2]] = counts.get(m[2], 0) + 1
        logs = [m[0] for m in self._messages]
        return Statistics(len(self._messages), len(self._schemas), len(self._channels), 0,
                          len(self.metadata), self._chunk_count, min(logs, default=0), max(logs, default=0),
                          counts)

    @property
    def message_count(self) -> int:
        return len(self._messages)

    @property
    def start_time(self) -> int:
        return self._messages[0][0] if self._messages else 0

    @property
    def end_time(self) -> int:
        return self._messages[-1][0] if self._messages else 0

    @property
    def duration(self) -> int:
        return self.end_time - self.start_time

    # messages -------------------------------------------------------------------------------
    def _select(self, topics: Iterable[str] | None) -> set[int] | None:
        if topics is None:
            return None
        wanted = set(topics)
        unknown = wanted - set(self.topics)
        if unknown:
            raise BagError(f"{self.path} has no topic {', '.join(sorted(unknown))} "
                           f"(topics: {', '.join(self.topics) or 'none'})")
        return {self.topics[t].channel_id for t in wanted}

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Messages of ``topics`` (default all) in log_time order."""
        cids = self._select(topics)
        chans = {cid: (topic, self._schemas.get(sid, ("",))[0]) for cid, (topic, _, sid, _) in self._channels.items()}
        for log, pub, cid, seq, data in self._messages:
            if cids is None or cid in cids:
                topic, typ = chans[cid]
                yield BagMessage(topic, typ, log, pub, data, seq)

    def message_class(self, topic: str):
        """The installed rclpy class of a topic's type; BagError naming the topic if not installed."""
        info = self.topics[topic]
        cls = self._classes.get(info.type)
        if cls is None:
            from cpt_bringup.core.msgtypes import get_message_class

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

    def _decoder(self, topic: str):
        """A function CDR bytes -> message: the installed class, or — if the bag recorded another
        definition of the type (an older cpt_interfaces) — a decoder built from the bag's own schema,
        whose messages have the recorded fields only (callers test new fields with hasattr)."""
        from rclpy.serialization import deserialize_message

        if not self.definition_changed(topic):
            cls = self.message_class(topic)
            return lambda data: deserialize_message(data, cls)
        from mcap_ros2._dynamic import generate_dynamic

        info = self.topics[topic]
        sid = self._channels[info.channel_id][2]
        name, _, text = self._schemas.get(sid, ("", "", ""))
        try:
            decode = generate_dynamic(name, text)[name]
        except Exception as exc:  # noqa: BLE001 - any schema problem: one line for the user
            raise BagError(f"topic {topic}: recorded with another definition of {info.type} whose schema "
                           f"cannot be decoded ({exc})") from None
        note = (f"{topic} was recorded with another definition of {info.type}; decoded with the bag's own "
                "schema (fields added since are missing)")
        if note not in self.notes:
            self.notes.append(note)
        return decode

    def deserialized(self, topics: Iterable[str] | None = None) -> Iterator[tuple[BagMessage, Any]]:
        """(BagMessage, message) in log_time order; the decoder is looked up once per topic."""
        cids = self._select(topics)
        wanted = [t for t, i in self.topics.items() if cids is None or i.channel_id in cids]
        decoders = {self.topics[t].channel_id: (t, self.topics[t].type, self._decoder(t)) for t in wanted}
        for log, pub, cid, seq, data in self._messages:
            c = decoders.get(cid)
            if c is not None:
                try:
                    msg = c[2](data)
                except Exception as exc:  # noqa: BLE001 - a corrupt record: name it, don't traceback
                    raise BagError(f"topic {c[0]}: message at log time {log / 1e9:.3f} s cannot be "
                                   f"decoded as {c[1]} ({str(exc).splitlines()[0]})") from None
                yield BagMessage(c[0], c[1], log, pub, data, seq), msg
