"""BagWriter: rosbag2-compatible MCAP, chunked, closed by size *and* log time for crash safety.

A chunk is only readable once complete, so a recorder killed with ``kill -9`` loses its open chunk.
Closing a chunk at least every ``chunk_interval`` seconds of log time (and, via ``flush_if_due``, of
wall time while nothing arrives) bounds that loss to ≤ ``chunk_interval`` of mission time.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from . import qos as qos_mod
from . import schema
from .errors import BagError

__all__ = ["BagWriter", "SCENARIO_METADATA"]

#: MCAP metadata record that carries the scenario of a mission recorded via cpt (key "yaml").
SCENARIO_METADATA = "cpt_scenario"
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE,
                "": CompressionType.NONE}


def _library() -> str:
    try:
        from importlib.metadata import version

        return f"cpt-{version('cpt_bag')}; mcap-{version('mcap')}"
    except Exception:  # noqa: BLE001 - the library string is informative only
        return "cpt"


class BagWriter:
    """Write one MCAP bag in the rosbag2 (Jazzy) layout.

    Parameters
    ----------
    path : output file (``.mcap``); its directory must exist.
    chunk_size : bytes, a chunk is closed once its uncompressed records exceed this.
    chunk_interval : s of log time (and of wall time in ``flush_if_due``) after which the open chunk
        is closed; 0 disables time-based closing.
    compression : "zstd" (rosbag2's default) | "lz4" | "none".
    """

    def __init__(self, path: str | Path, *, chunk_size: int = 1 << 20, chunk_interval: float = 1.0,
                 compression: str = "zstd") -> None:
        if compression not in _COMPRESSION:
            raise BagError(f"compression {compression!r} is not one of zstd, lz4, none")
        self.path = Path(path)
        try:
            self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise BagError(f"cannot write {self.path}: {exc.strerror}") from None
        self._mcap = Writer(self._file, chunk_size=chunk_size, compression=_COMPRESSION[compression])
        self._mcap.start(profile="ros2", library=_library())
        self._interval_ns = int(chunk_interval * 1e9)
        self._interval_wall = float(chunk_interval)
        self._channels: dict[str, tuple[int, bool]] = {}  # topic -> (channel id, stamp in header)
        self._schemas: dict[str, int] = {}
        self._chunk_t0: int | None = None  # log time of the open chunk's first message
        self._chunk_wall0 = 0.0
        self.message_count = 0
        self.closed = False

    # topics ---------------------------------------------------------------------------------
    def add_topic(self, topic: str, type_name: str, offered_qos_profiles: list[dict[str, Any]] | str = (),
                  *, type_hash: str | None = None, definition: str | None = None) -> int:
        """Register a topic (idempotent); returns its channel id.

        ``definition`` defaults to the installed ``ros2msg`` text, ``type_hash`` to the installed
        RIHS01 hash ("" if unknown, as rosbag2 does).
        """
        if topic in self._channels:
            return self._channels[topic][0]
        type_name = schema.normalize_type(type_name)
        if type_name not in self._schemas:
            text = schema.definition(type_name) if definition is None else definition
            self._schemas[type_name] = self._mcap.register_schema(type_name, "ros2msg", text.encode())
        text = schema.definition(type_name) if definition is None else definition
        if isinstance(offered_qos_profiles, str):
            qos_yaml = offered_qos_profiles
        else:
            qos_yaml = qos_mod.dump_offered_qos_profiles(list(offered_qos_profiles))
        meta = {"offered_qos_profiles": qos_yaml,
                "topic_type_hash": schema.type_hash(type_name) if type_hash is None else type_hash}
        cid = self._mcap.register_channel(topic, "cdr", self._schemas[type_name], meta)
        self._channels[topic] = (cid, schema.has_header(text))
        return cid

    @property
    def topics(self) -> list[str]:
        return list(self._channels)

    # messages -------------------------------------------------------------------------------
    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None,
              sequence: int = 0) -> None:
        """Append one CDR-serialised message. Times in ns; publish_time defaults to the header stamp
        when the type has one, else ``log_time``."""
        try:
            cid, stamped = self._channels[topic]
        except KeyError:
            raise BagError(f"topic {topic!r} was not added to the bag") from None
        if publish_time is None:
            publish_time = log_time
            ns = schema.header_stamp_ns(data) if stamped else None
            if ns is not None and ns >= 0:
                publish_time = ns
        self._mcap.add_message(cid, log_time=int(log_time), data=data, publish_time=int(publish_time),
                               sequence=sequence)
        self.message_count += 1
        if self._chunk_t0 is None:
            self._chunk_t0, self._chunk_wall0 = int(log_time), time.monotonic()
        elif self._interval_ns and log_time - self._chunk_t0 >= self._interval_ns:
            self.flush()

    def write_message(self, topic: str, msg: Any, log_time: int, publish_time: int | None = None,
                      offered_qos_profiles: list[dict[str, Any]] | str = ()) -> None:
        """Serialise an rclpy message and append it, adding its topic on first use."""
        from rclpy.serialization import serialize_message

        from cpt_bag.msgtypes import type_name

        if topic not in self._channels:
            self.add_topic(topic, type_name(type(msg)), offered_qos_profiles)
        self.write(topic, serialize_message(msg), log_time, publish_time)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """An MCAP Metadata record (e.g. ``SCENARIO_METADATA``: {"yaml": ...})."""
        self._mcap.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    # chunks and closing --------------------------------------------------------------------
    def flush(self) -> None:
        """Close the open chunk (with its message indexes) and push it to the OS."""
        self._mcap.flush()
        self._chunk_t0 = None

    def flush_if_due(self) -> bool:
        """Close the open chunk if it has been open for ``chunk_interval`` s of wall time."""
        if self._chunk_t0 is not None and self._interval_wall and \
                time.monotonic() - self._chunk_wall0 >= self._interval_wall:
            self.flush()
            return True
        return False

    def close(self) -> None:
        """Write the last chunk, the summary (schemas, channels, Statistics, indexes) and the footer."""
        if self.closed:
            return
        self.closed = True
        self._mcap.finish()
        self._file.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
