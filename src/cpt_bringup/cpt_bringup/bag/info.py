"""``cpt bag info``: what ``ros2 bag info`` prints, from our reader (works on truncated bags too)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from .reader import BagReader

__all__ = ["bag_info", "format_info"]


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def _stamp(ns: int) -> str:
    sec, rem = divmod(ns, 1_000_000_000)
    return f"{time.strftime('%b %e %Y %H:%M:%S', time.gmtime(sec))}.{rem:09d} ({sec}.{rem:09d})"


def bag_info(path: str | Path, reader: BagReader | None = None) -> dict[str, Any]:
    """A JSON-able summary: topics, types, counts, duration, start/end, size, compression."""
    r = reader or BagReader(path)
    return {
        "file": str(r.path),
        "size_bytes": r.size,
        "storage_id": "mcap",
        "profile": r.profile,
        "library": r.library,
        "compression": sorted(r.compression),
        "chunks": r.statistics.chunk_count if r.statistics else 0,
        "complete": r.recovery is None,
        "recovery": None if r.recovery is None else r.recovery.describe(),
        "message_count": r.message_count,
        "start_ns": r.start_time,
        "end_ns": r.end_time,
        "duration_s": r.duration / 1e9,
        "metadata": sorted(r.metadata),
        "topics": [{"name": t.name, "type": t.type, "count": t.count, "serialization_format": t.message_encoding,
                    "type_hash": t.type_hash, "offered_qos_profiles": len(t.offered_qos_profiles)}
                   for t in r.topics.values()],
    }


def format_info(info: dict[str, Any]) -> str:
    """The ``ros2 bag info`` layout."""
    pad = 19
    lines = [
        f"{'Files:':{pad}}{Path(info['file']).name}",
        f"{'Bag size:':{pad}}{_size(info['size_bytes'])}",
        f"{'Storage id:':{pad}}{info['storage_id']}",
        f"{'Compression:':{pad}}{', '.join(info['compression']) or 'none'} (chunked, {info['chunks']} chunks)",
        f"{'Duration:':{pad}}{info['duration_s']:.9f}s",
        f"{'Start:':{pad}}{_stamp(info['start_ns'])}",
        f"{'End:':{pad}}{_stamp(info['end_ns'])}",
        f"{'Messages:':{pad}}{info['message_count']}",
    ]
    topics = info["topics"]
    if not topics:
        lines.append("Topic information: ")
    for i, t in enumerate(topics):
        head = "Topic information: " if i == 0 else " " * pad
        lines.append(f"{head}Topic: {t['name']} | Type: {t['type']} | Count: {t['count']} | "
                     f"Serialization Format: {t['serialization_format']}")
    if info["metadata"]:
        lines.append(f"{'Metadata:':{pad}}{', '.join(info['metadata'])}")
    if info["recovery"]:
        lines.append(f"{'Recovered:':{pad}}truncated bag: {info['recovery']}")
    return "\n".join(lines)
