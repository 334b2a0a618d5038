"""``cpt bag repair IN OUT``: a crash-cut or partly corrupt bag rewritten as a complete, indexed MCAP.

What ``ros2 bag reindex`` does for rosbag2: everything the reader can still read (its recovery of
a cut file and its resync past corrupt stretches) is written again with cpt's ``BagWriter`` (the
mcap library's writer), so the copy has a summary, chunk and message indexes, Statistics and the
closing magic, and readers that insist on a whole file (rosbags, mcap_ros2) open it. Each topic
keeps its recorded definition, type hash and QoS profiles; messages keep their log/publish times
and sequence numbers; metadata records are copied. Nothing is invented: what was lost stays lost.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from .errors import BagError
from .reader import BagReader
from .writer import BagWriter

__all__ = ["RepairResult", "repair"]


@dataclass(frozen=True)
class RepairResult:
    """What went into the repaired copy, and what the source had lost."""

    source: str
    out: str
    messages: int
    topics: int
    metadata: int
    damage: str | None

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def repair(src: str | Path, out: str | Path, compression: str | None = None) -> RepairResult:
    """Write every readable message of ``src`` into a new, complete bag ``out`` (via ``out``.tmp,
    renamed when done, so a failed repair leaves no half file). Raises BagError."""
    src, out = Path(src), Path(out)
    reader = BagReader(src)
    reader.verify()  # find every corrupt chunk before writing (a summary-indexed file too)
    for name, info in reader.topics.items():
        if info.schema_encoding not in ("ros2msg", ""):
            raise BagError(f"{src}: topic {name} has a {info.schema_encoding!r} schema; cpt bag repair writes ros2msg only")
    comp = compression or next((c for c in sorted(reader.compression) if c in ("zstd", "lz4")), "zstd")
    tmp = out.with_name(out.name + ".tmp")
    n = 0
    try:
        with BagWriter(tmp, compression=comp) as w:
            for name, info in reader.topics.items():
                w.add_topic(name, info.type, reader.raw_qos(name), type_hash=info.type_hash,
                            definition=info.definition)
            for key, data in reader.metadata.items():
                w.add_metadata(key, data)
            for m in reader.messages():
                w.write(m.topic, m.data, m.log_time, m.publish_time, m.sequence)
                n += 1
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return RepairResult(str(src), str(out), n, len(reader.topics), len(reader.metadata), reader.damage())
