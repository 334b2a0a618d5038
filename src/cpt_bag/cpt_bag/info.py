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


def bag_info(path: str | Path, reader: BagReader | None = None, check: bool = True) -> dict[str, Any]:
    """A JSON-able summary: topics, types, counts, duration, start/end, size, compression, damage.

    ``check``: read every chunk once (decompress, CRC) so a corrupt one is named even in a file
    whose summary looks whole; the counts are then what can be read."""
    r = reader or BagReader(path)
    if check:
        r.verify()
    return {
        "file": str(r.path),
        "size_bytes": r.size,
        "storage_id": "mcap",
        "profile": r.profile,
        "library": r.library,
        "compression": sorted(r.compression),
        "chunks": r.statistics.chunk_count if r.statistics else 0,
        "complete": r.recovery is None and not r.gaps,
        "recovery": None if r.recovery is None else r.recovery.describe(),
        "checked": check,
        "gaps": [{"start": g.start, "end": g.end, "reason": g.reason} for g in r.gaps],
        "damage": r.damage(),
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
    for g in info["gaps"]:
        lines.append(f"{'Corrupt:':{pad}}bytes {g['start']}..{g['end']} ({g['end'] - g['start']} B) skipped: "
                     f"{g['reason']}")
    if info["gaps"] or info["recovery"]:
        lines.append(f"{'Repair:':{pad}}cpt bag repair {info['file']} FIXED.mcap (a complete, indexed copy)")
    elif info["checked"]:
        lines.append(f"{'Integrity:':{pad}}every chunk decompresses and matches its CRC")
    return "\n".join(lines)
