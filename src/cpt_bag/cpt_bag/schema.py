"""Message definitions (``ros2msg``) and type hashes (RIHS01) from the installed interface packages.

rosbag2 stores with each topic the *complete* definition of its type: the top-level ``.msg`` text,
then, depth first in sorted order, every dependency preceded by a line of 80 ``=`` and
``MSG: pkg/Type`` (rosbag2_cpp ``LocalMessageDefinitionSource``). We build the same text from
``share/<pkg>/msg/<Type>.msg`` so independent readers (rosbags, mcap_ros2) can decode our bags
without the packages installed. The RIHS01 hash is read from the ``share/<pkg>/msg/<Type>.json``
type description that rosidl generates next to each ``.msg``.
"""

from __future__ import annotations

import functools
import json
import os
import re
import struct
import sys
from pathlib import Path

from .errors import BagError

__all__ = ["DELIMITER", "definition", "has_header", "header_stamp_ns", "normalize_type", "prefixes", "type_hash"]

DELIMITER = "=" * 80 + "\n"

# rosbag2's field-type regex: the first token of a line, optionally followed by an array suffix.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string".split()
)
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE2 = re.compile(rf"^({_NAME})/({_NAME})$")
_TYPE3 = re.compile(rf"^({_NAME})/({_NAME})/({_NAME})$")


def prefixes() -> list[Path]:
    """Install prefixes searched for ``share/<pkg>``: AMENT_PREFIX_PATH, then the interpreter's prefix."""
    out = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for p in (sys.prefix, sys.base_prefix):
        if Path(p) not in out:
            out.append(Path(p))
    return out


def normalize_type(type_name: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` → ``pkg/msg/Type`` (the name rosbag2 stores as schema name)."""
    if m := _TYPE3.match(type_name):
        return type_name
    if m := _TYPE2.match(type_name):
        return f"{m[1]}/msg/{m[2]}"
    raise BagError(f"message type {type_name!r} is not of the form pkg/msg/Type")


def _split(type_name: str) -> tuple[str, str, str]:
    if m := _TYPE2.match(type_name):
        return m[1], "msg", m[2]
    if m := _TYPE3.match(type_name):
        return m[1], m[2], m[3]
    raise BagError(f"message type {type_name!r} is not of the form pkg/msg/Type")


@functools.cache
def _share_file(pkg: str, ns: str, name: str, ext: str) -> Path | None:
    for prefix in prefixes():
        f = prefix / "share" / pkg / ns / f"{name}{ext}"
        if f.is_file():
            return f
    return None


@functools.cache
def _msg_text(type_name: str) -> str:
    pkg, ns, name = _split(type_name)
    f = _share_file(pkg, ns, name, ".msg")
    if f is None:
        raise BagError(f"no definition for {type_name}: share/{pkg}/{ns}/{name}.msg not found "
                       f"under {', '.join(str(p) for p in prefixes())} (is {pkg} installed?)")
    return f.read_text()


def _dependencies(text: str, pkg: str) -> list[str]:
    deps = set()
    for m in _FIELD_TYPE.finditer(text):
        t = m[1]
        if t in _PRIMITIVES:
            continue
        deps.add(t if "/" in t else f"{pkg}/{t}")
    return sorted(deps)  # std::set order, as rosbag2


@functools.cache
def definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name``, byte-identical to what rosbag2 writes."""
    seen: set[str] = set()

    def append(t: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f"definition of {type_name} nests too deeply")
        text = _msg_text(t)
        out = text
        for dep in _dependencies(text, _split(t)[0]):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + DELIMITER + f"MSG: {dep}\n" + append(dep, depth - 1)
        return out

    return append(type_name, 50)


@functools.cache
def type_hash(type_name: str) -> str:
    """RIHS01 hash of the installed type (rosidl's ``share/<pkg>/msg/<Type>.json``), or "" if unknown."""
    pkg, ns, name = _split(type_name)
    f = _share_file(pkg, ns, name, ".json")
    if f is None:
        return ""
    try:
        hashes = json.loads(f.read_text()).get("type_hashes", [])
    except (OSError, ValueError):
        return ""
    full = f"{pkg}/{ns}/{name}"
    return next((h["hash_string"] for h in hashes if h.get("type_name") == full), "")


def has_header(definition_text: str) -> bool:
    """Whether a type's first field is a std_msgs/Header (then the CDR stamp sits at bytes 4..12)."""
    for line in definition_text.split("\n"):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith("=" * 80):
            return False
        typ = line.split()[0]
        return typ in ("std_msgs/Header", "std_msgs/msg/Header", "Header")
    return False


#: CDR encapsulation (bytes 0..1: 00 01 little-endian, 00 00 big-endian) -> the stamp's sec, nanosec
_STAMP = {b"\x00\x01": struct.Struct("<iI"), b"\x00\x00": struct.Struct(">iI")}


def header_stamp_ns(data: bytes) -> int | None:
    """The header stamp (ns) of a CDR message of a type whose first field is a std_msgs/Header
    (``has_header``), read from bytes 4..12 without deserialising the message (a whole Odometry costs
    ~100x as much); None when the bytes cannot hold one (too short, not plain CDR, nanosec >= 1 s)."""
    st = _STAMP.get(bytes(data[:2])) if len(data) >= 12 else None
    if st is None:
        return None
    sec, nsec = st.unpack_from(data, 4)
    return sec * 1_000_000_000 + nsec if nsec < 1_000_000_000 else None
