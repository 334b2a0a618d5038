"""``offered_qos_profiles``: the Jazzy YAML rosbag2 stores per topic, and its rclpy QoS equivalents.

rosbag2 Jazzy (metadata version 9) writes policies as rmw's lower-case names (``keep_last``,
``reliable``, ``transient_local``, ``automatic``) and durations as ``{sec, nsec}``; older bags use
the enum integers, which ``parse_offered_qos_profiles`` accepts too. The dict form here is ROS-free;
``to_rclpy``/``from_rclpy`` import rclpy lazily.
"""

from __future__ import annotations

import copy
import functools
from typing import Any

import yaml

from .errors import BagError

__all__ = [
    "INFINITE",
    "adapt_offer_to_recorded_offers",
    "adapt_request_to_offers",
    "dump_offered_qos_profiles",
    "from_rclpy",
    "parse_offered_qos_profiles",
    "profile",
    "to_rclpy",
]

#: RMW_DURATION_INFINITE as rosbag2 writes it.
INFINITE = {"sec": 9223372036, "nsec": 854775807}
_NS_INFINITE = 9223372036854775807

# rmw enum values (rmw/types.h), for bags written before metadata version 9.
_HISTORY = ["system_default", "keep_last", "keep_all", "unknown"]
_RELIABILITY = ["system_default", "reliable", "best_effort", "unknown", "best_available"]
_DURABILITY = ["system_default", "transient_local", "volatile", "unknown", "best_available"]
_LIVELINESS = ["system_default", "automatic", "deprecated_manual_by_node", "manual_by_topic",
               "unknown", "best_available"]
_ORDER = ("history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
          "liveliness_lease_duration", "avoid_ros_namespace_conventions")


def profile(history: str = "keep_last", depth: int = 10, reliability: str = "reliable",
            durability: str = "volatile", liveliness: str = "automatic") -> dict[str, Any]:
    """One offered profile in rosbag2's dict layout (infinite deadline/lifespan/lease)."""
    return {"history": history, "depth": int(depth), "reliability": reliability, "durability": durability,
            "deadline": dict(INFINITE), "lifespan": dict(INFINITE), "liveliness": liveliness,
            "liveliness_lease_duration": dict(INFINITE), "avoid_ros_namespace_conventions": False}


def dump_offered_qos_profiles(profiles: list[dict[str, Any]]) -> str:
    """The YAML string of the channel metadata key ``offered_qos_profiles`` (key order as rosbag2)."""
    ordered = [{k: p[k] for k in _ORDER if k in p} for p in profiles]
    return yaml.safe_dump(ordered, sort_keys=False, default_flow_style=False).rstrip("\n") if ordered else ""


def _policy(value: Any, names: list[str], key: str) -> str:
    if isinstance(value, bool):
        raise BagError(f"offered_qos_profiles: bad {key} {value!r}")
    if isinstance(value, int):
        return names[value] if 0 <= value < len(names) else "unknown"
    if isinstance(value, str) and value.lower() in names + ["unknown"]:
        return value.lower()
    raise BagError(f"offered_qos_profiles: bad {key} {value!r}")


def _duration(value: Any, key: str) -> dict[str, int]:
    try:
        return {"sec": int(value["sec"]), "nsec": int(value["nsec"])}
    except (TypeError, KeyError, ValueError):
        raise BagError(f"offered_qos_profiles: bad {key} {value!r}") from None


def parse_offered_qos_profiles(text: str) -> list[dict[str, Any]]:
    """Parse the YAML (Jazzy strings or pre-Jazzy integers) into normalised profile dicts."""
    if len(text) > _CACHED_LEN:  # a hostile bag's megabyte string is parsed, never kept
        return _parse_offered.__wrapped__(text)
    return copy.deepcopy(_parse_offered(text))


#: longest profile string kept in the cache (a real channel's is ~0.5 kB per publisher)
_CACHED_LEN = 8192


#: libyaml's safe loader where PyYAML has it (it parses a channel's profiles ~10x faster than the
#: pure-Python one); the same YAML 1.1 rules either way
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@functools.lru_cache(maxsize=128)
def _parse_offered(text: str) -> list[dict[str, Any]]:
    """Cached: a bag's channels mostly carry the same few profile strings, and every reader of the bag
    (``cpt bag info``, ``declare-offline``, ``verify``) parses them all when it opens it; a
    BagError is not cached (lru_cache keeps only returned values)."""
    if not text or not text.strip():
        return []
    try:
        items = yaml.load(text, Loader=_SAFE_LOADER)  # noqa: S506 - a safe loader
    except yaml.YAMLError as exc:
        raise BagError(f"offered_qos_profiles is not YAML: {str(exc).splitlines()[0]}") from None
    if items is None:
        return []
    if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
        raise BagError("offered_qos_profiles: expected a YAML list of profiles")
    out = []
    for it in items:
        try:
            out.append({
                "history": _policy(it.get("history", "system_default"), _HISTORY, "history"),
                "depth": int(it.get("depth", 0)),
                "reliability": _policy(it.get("reliability", "system_default"), _RELIABILITY, "reliability"),
                "durability": _policy(it.get("durability", "system_default"), _DURABILITY, "durability"),
                "deadline": _duration(it.get("deadline", INFINITE), "deadline"),
                "lifespan": _duration(it.get("lifespan", INFINITE), "lifespan"),
                "liveliness": _policy(it.get("liveliness", "system_default"), _LIVELINESS, "liveliness"),
                "liveliness_lease_duration": _duration(it.get("liveliness_lease_duration", INFINITE),
                                                       "liveliness_lease_duration"),
                "avoid_ros_namespace_conventions": bool(it.get("avoid_ros_namespace_conventions", False)),
            })
        except (TypeError, ValueError) as exc:
            raise BagError(f"offered_qos_profiles: bad profile ({exc})") from None
    return out


def adapt_request_to_offers(offers: list[dict[str, Any]], depth: int = 100) -> dict[str, Any]:
    """Subscription profile compatible with every offer (rosbag2 ``adapt_request_to_offers``).

    Reliable only if all publishers are reliable, transient_local only if all are, so the recorder
    matches every publisher (and still gets latched messages when it can).
    """
    if not offers:
        return profile(depth=depth)
    rel = "reliable" if all(o["reliability"] == "reliable" for o in offers) else "best_effort"
    dur = "transient_local" if all(o["durability"] == "transient_local" for o in offers) else "volatile"
    return profile(depth=depth, reliability=rel, durability=dur)


def adapt_offer_to_recorded_offers(offers: list[dict[str, Any]], depth: int = 10) -> dict[str, Any]:
    """Publisher profile for replay (rosbag2 ``adapt_offer_to_recorded_offers``).

    The recorded offer when all publishers agreed on the compatibility policies (history reset to
    keep_last so an ``unknown`` recorded history still makes a valid publisher), else the default.
    """
    if not offers:
        return profile(depth=depth)
    keys = ("reliability", "durability", "deadline", "liveliness", "liveliness_lease_duration")
    if any(any(o[k] != offers[0][k] for k in keys) for o in offers[1:]):
        return profile(depth=depth)
    p = dict(offers[0])
    if p["history"] != "keep_last" or p["depth"] <= 0:
        p["history"], p["depth"] = "keep_last", depth
    return p


def _ns(d: dict[str, int]) -> int:
    return d["sec"] * 1_000_000_000 + d["nsec"]


def to_rclpy(p: dict[str, Any]):
    """A ``rclpy.qos.QoSProfile`` from a profile dict; infinite/zero durations stay unspecified."""
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

    def enum(cls, name):
        try:
            return cls[name.upper()]
        except KeyError:
            return cls.SYSTEM_DEFAULT

    history = enum(HistoryPolicy, p["history"])
    if history not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL):
        history = HistoryPolicy.KEEP_LAST
    kw = {"history": history, "depth": max(int(p["depth"]), 1),
          "reliability": enum(ReliabilityPolicy, p["reliability"]),
          "durability": enum(DurabilityPolicy, p["durability"]),
          "liveliness": enum(LivelinessPolicy, p["liveliness"]),
          "avoid_ros_namespace_conventions": p["avoid_ros_namespace_conventions"]}
    for key in ("deadline", "lifespan", "liveliness_lease_duration"):
        ns = _ns(p[key])
        if 0 < ns < _NS_INFINITE:
            kw[key] = Duration(nanoseconds=ns)
    return QoSProfile(**kw)


def from_rclpy(q) -> dict[str, Any]:
    """A profile dict from an rclpy QoSProfile (e.g. ``TopicEndpointInfo.qos_profile``)."""
    def dur(d) -> dict[str, int]:
        ns = int(d.nanoseconds)
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

    return {"history": q.history.name.lower(), "depth": int(q.depth),
            "reliability": q.reliability.name.lower(), "durability": q.durability.name.lower(),
            "deadline": dur(q.deadline), "lifespan": dur(q.lifespan), "liveliness": q.liveliness.name.lower(),
            "liveliness_lease_duration": dur(q.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions)}
