"""Offline source declaration: rerun the declarator on a recorded mission, without any node.

From the recorded /cpt/lcdp messages (header.stamp = T_last), or — ``from_sensors`` — from the raw
/sensors/fluorometer, /nav/odom and /sensors/current by re-deriving the LCDPs with the Maintain-Plume
core, so declarator parameters (``declare.*``) and detection parameters (``behaviors.threshold``,
``behaviors.lambda_s``) can be studied on one mission. Parameters come from the scenario stored in
the bag (metadata ``cpt_scenario``), else ``paper``, with ``--set`` overrides on top.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cpt_ros import codec

from .errors import BagError
from .reader import BagMessage, BagReader
from .schema import header_stamp_ns
from .writer import SCENARIO_METADATA

__all__ = ["OfflineResult", "declare_offline", "scenario_of", "LCDP_TOPIC", "DECLARED_TOPIC"]

LCDP_TOPIC = "/cpt/lcdp"
DECLARED_TOPIC = "/cpt/declared_source"
FLUOROMETER_TOPIC = "/sensors/fluorometer"
ODOM_TOPIC = "/nav/odom"
CURRENT_TOPIC = "/sensors/current"
_MATCH_TOL = 1e-9  # m: both sides are float64 computed the same way, so equal means equal


@dataclass(frozen=True)
class OfflineResult:
    """The offline declaration and how it compares with the one recorded in the bag."""

    bag: str
    scenario: str
    method: str
    eps_t: float
    n_dec: int
    lcdps_from: str  # "lcdp" (recorded /cpt/lcdp) | "sensors" (re-derived)
    # the mission JSON's meanings: LCDPs up to the declaration (all of them without one), and the
    # declaration time relative to the mission start (the first /nav/odom stamp, the runner's t = 0)
    lcdp_count: int
    declared: list[float] | None
    t_declare_s: float | None
    lcdps_used: int | None
    recorded_declared: list[float] | None
    matches_recorded: bool | None
    truncated: str | None
    lcdp_total: int = 0  # every LCDP in the bag (or re-derived)
    t_start_s: float | None = None  # the mission start on the bag's clock (None: no /nav/odom, no messages)
    t_declare_stamp_s: float | None = None  # the declaration on the bag's clock
    notes: list[str] = dataclasses.field(default_factory=list)
    corrupt: str | None = None  # the corrupt stretches skipped (reading resumed at the next whole chunk)

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def scenario_of(reader: BagReader, sets: list[str] | None = None, scenario: str | None = None) -> dict:
    """The bag's scenario (metadata ``cpt_scenario``) or ``scenario``/``paper``, with ``sets`` applied.

    The stored text is checked as a scenario file is (``load_scenario_text``: its size, nesting,
    aliases, keys and values), so a hostile or damaged record is one ScenarioError line.
    """
    from cpt_mission.scenario import load_scenario, load_scenario_text

    text = reader.metadata.get(SCENARIO_METADATA, {}).get("yaml")
    if scenario is not None or not text:
        return load_scenario(scenario, sets or [])
    unknown: list[str] = []
    s = load_scenario_text(text, f"{reader.path}: metadata {SCENARIO_METADATA!r}", sets or [], "bag", unknown)
    if unknown:
        more = f" (+{len(unknown) - 3} more)" if len(unknown) > 3 else ""
        reader.notes.append(f"the bag's scenario has {len(unknown)} key(s) this cpt does not know, ignored "
                            f"(recorded by another version): {', '.join(unknown[:3])}{more}")
    return s


def _fill(cls, values: dict, **extra):
    names = {f.name for f in dataclasses.fields(cls)}
    kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items() if k in names}
    kw.update(extra)
    return cls(**kw)


def _stamp(msg) -> float:
    # the same ns → s conversion as the nodes (cpt_ros.wire), so times match bit for bit
    return (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) / 1e9


class _Series:
    """A time-sorted sensor series; ``at(t)`` is the latest sample stamped ≤ t (zero-order hold)."""

    def __init__(self, samples: list[tuple[float, Any]]) -> None:
        samples.sort(key=lambda s: s[0])
        self.t = [s[0] for s in samples]
        self.v = [s[1] for s in samples]

    def at(self, t: float):
        i = bisect.bisect_right(self.t, t + 1e-9) - 1
        return self.v[i] if i >= 0 else None


Handler = Callable[[BagMessage, Any], None]


def _read(reader: BagReader, handlers: dict[str, Handler], progress=None, raw: tuple[str, ...] = ()) -> None:
    """One streamed pass over the bag that decodes only the handled topics it has, so a bag of any
    size (camera images and all) is read in constant memory and once, not once per topic.

    ``raw``: handled topics passed undecoded (message None; ``BagReader.deserialized``).
    ``progress(done, total)``: called every 500 decoded messages and at the end (for an ETA)."""
    topics = [t for t in handlers if t in reader.topics]
    if not topics:
        return
    total = sum(reader.topics[t].count for t in topics)
    done = 0
    undecoded = [t for t in topics if t in raw]
    for bm, m in reader.deserialized([t for t in topics if t not in raw], raw=undecoded):
        handlers[bm.topic](bm, m)
        done += 1
        if progress is not None and (done % 500 == 0 or done == total):
            progress(done, total)


def _current_series(reader: BagReader) -> _Series:
    samples: list[tuple[float, Any]] = []
    _read(reader, {CURRENT_TOPIC: lambda _, m: samples.append((_stamp(m), (m.twist.linear.x, m.twist.linear.y)))})
    return _Series(samples)


def _lcdps_recorded(reader: BagReader, handlers: dict[str, Handler], undecoded: tuple[str, ...] = ()):
    """(declaration time, Lcdp) from /cpt/lcdp, as cpt_declare_source_node applies them.

    The message's ``flow``, ``emitted`` (the tick Maintain-Plume emitted it; 0 → T_last) and
    ``first_detection`` (T_first; 0 → unknown) are used when present; a bag of an older Lcdp without them gets the flow from /sensors/current at T_last
    and the time of receipt (log_time) — from a second pass, made only for such a bag.
    ``handlers``: other topics to read in the same pass (``undecoded``: those of them passed as bytes).
    """

    raw = []  # (emitted ns, Lcdp, an older definition without flow/emitted?)

    def on_lcdp(bm: BagMessage, m) -> None:
        old = not (hasattr(m, "flow") and hasattr(m, "emitted"))
        # the node's decoder (cpt_ros.codec): an older definition is emitted at its receipt
        emitted_ns, lcdp = codec.lcdp_from_msg(m, receipt_ns=bm.log_time if old else None)
        raw.append((emitted_ns, lcdp, old))

    _read(reader, {LCDP_TOPIC: on_lcdp, **handlers}, raw=undecoded)
    current = _current_series(reader) if any(old for _, _, old in raw) else None
    out = []
    for emitted_ns, lcdp, old in raw:
        if old:
            u, v = current.at(lcdp.t_last) or (math.nan, math.nan)
            lcdp = dataclasses.replace(lcdp, flow_u=u, flow_v=v)
        out.append((emitted_ns / 1e9, lcdp))
    return out


def _yaw(q) -> float:
    from cpt_ros.wire import yaw_from_quaternion

    return yaw_from_quaternion(q.x, q.y, q.z, q.w)


def _lcdps_from_sensors(reader: BagReader, scenario: dict, handlers: dict[str, Handler], progress=None):
    """Re-derive LCDPs: step Maintain-Plume on each fluorometer sample with odom/current aligned to it.

    The three sensor series are read in one pass (with ``handlers``' topics) as plain tuples.
    """
    from cpt_behaviors.core.maintain_plume import MaintainPlume, MaintainPlumeParams
    from cpt_behaviors.core.types import DetectionParams, Sensing

    for topic in (FLUOROMETER_TOPIC, ODOM_TOPIC, CURRENT_TOPIC):
        if topic not in reader.topics:
            raise BagError(f"--from-sensors needs {topic}, which {reader.path} does not have")
    b = scenario["behaviors"]
    det = DetectionParams(threshold=b["threshold"], lambda_s=b["lambda_s"])
    core = MaintainPlume(_fill(MaintainPlumeParams, b.get("maintain_plume", {}), detection=det))
    odom_s: list[tuple[float, Any]] = []
    current_s: list[tuple[float, Any]] = []
    fluor: list[tuple[float, Any]] = []
    _read(reader, {
        ODOM_TOPIC: lambda _, m: odom_s.append(
            (_stamp(m), (m.pose.pose.position.x, m.pose.pose.position.y, _yaw(m.pose.pose.orientation)))),
        CURRENT_TOPIC: lambda _, m: current_s.append((_stamp(m), (m.twist.linear.x, m.twist.linear.y))),
        FLUOROMETER_TOPIC: lambda _, m: fluor.append((_stamp(m), m.concentration)),
        **handlers,
    }, progress)
    odom, current = _Series(odom_s), _Series(current_s)
    fluor.sort(key=lambda s: s[0])
    out = []
    for t, c in fluor:
        pose, flow = odom.at(t), current.at(t)
        if pose is None or flow is None:
            continue
        core.step(Sensing(t, pose[0], pose[1], pose[2], flow[0], flow[1], float(c)))
        while (lc := core.pop_lcdp()) is not None:
            out.append((t, lc))  # emitted at this tick, as /cpt/lcdp's ``emitted``
    return out, (min(odom.t) if odom.t else None)


def declare_offline(path: str | Path, sets: list[str] | None = None, from_sensors: bool = False,
                    scenario: str | None = None, reader: BagReader | None = None, progress=None) -> OfflineResult:
    """Recompute the declaration of a recorded mission. Raises BagError / ScenarioError on bad input.

    ``progress(done, total)``: called as the sensor messages decode (``--from-sensors`` over a large bag)."""
    from cpt_declare.core.methods import make_declarator
    from cpt_declare.core.types import DeclareParams

    reader = reader or BagReader(path)
    if scenario is None and SCENARIO_METADATA not in reader.metadata and any(
            SCENARIO_METADATA in g.reason for g in reader.gaps):
        reader.notes.append(f"the bag's scenario (metadata {SCENARIO_METADATA!r}) is unreadable: using paper; "
                            "pass --scenario to say which")
    s = scenario_of(reader, sets, scenario)
    params = _fill(DeclareParams, s["declare"])
    try:
        declarator = make_declarator(params.method, params)
    except ValueError as exc:
        raise BagError(f"declare: {exc}") from None
    recorded: list[float] = []  # the last /cpt/declared_source, read in the same pass as the LCDPs

    def on_declared(_, m) -> None:
        recorded[:] = [m.point.x, m.point.y]

    last_declared = {DECLARED_TOPIC: on_declared}
    if from_sensors:
        lcdps, t_start = _lcdps_from_sensors(reader, s, last_declared, progress)
    else:
        if LCDP_TOPIC not in reader.topics:
            damage = reader.damage(brief=True)
            raise BagError(f"{reader.path} has no {LCDP_TOPIC} messages"
                           + (f" it can read: the bag is damaged ({damage}; cpt bag info names them)" if damage
                              else " (record it, or use --from-sensors)"))
        first: list[float] = []  # the earliest /nav/odom stamp, read in the same pass
        # from the stamp's bytes when the type starts with a Header: no odometry message is decoded
        raw = (ODOM_TOPIC,) if ODOM_TOPIC in reader.topics and reader.stamped(ODOM_TOPIC) else ()

        def on_odom(bm: BagMessage, m) -> None:
            if m is None:
                ns = header_stamp_ns(bm.data)
                if ns is None:
                    raise BagError(f"topic {bm.topic}: message at log time {bm.log_time / 1e9:.3f} s cannot be "
                                   f"decoded as {bm.type} (no header stamp in its {len(bm.data)} bytes)")
                t = ns / 1e9
            else:
                t = _stamp(m)
            first[:] = [min(first[0], t)] if first else [t]

        lcdps = _lcdps_recorded(reader, {**last_declared, ODOM_TOPIC: on_odom}, raw)
        t_start = first[0] if first else None
    if t_start is None and reader.message_count:
        t_start = reader.start_time / 1e9  # no navigation recorded: the bag's first message
    declaration, used = None, None
    for i, (t, lc) in enumerate(lcdps):
        try:
            d = declarator.add_lcdp(lc, t)
        except ValueError as exc:
            raise BagError(f"LCDP {i} ({lc}): {exc}") from None
        if d is not None:
            declaration, used = d, i + 1
            break
    declared = None if declaration is None else [declaration.x, declaration.y]
    if not recorded:
        match = None
    elif declared is None:
        match = False
    else:
        match = abs(declared[0] - recorded[0]) <= _MATCH_TOL and abs(declared[1] - recorded[1]) <= _MATCH_TOL
    return OfflineResult(
        bag=str(reader.path), scenario=s.get("name", "paper"), method=params.method, eps_t=params.eps_t,
        n_dec=params.n_dec, lcdps_from="sensors" if from_sensors else "lcdp",
        lcdp_count=len(lcdps) if used is None else used, lcdp_total=len(lcdps),
        declared=declared, lcdps_used=used, t_start_s=t_start,
        t_declare_s=None if declaration is None or t_start is None else declaration.t - t_start,
        t_declare_stamp_s=None if declaration is None else declaration.t,
        recorded_declared=recorded or None, matches_recorded=match,
        truncated=None if reader.recovery is None else reader.recovery.describe(),
        notes=list(reader.notes), corrupt=reader.corruption(),
    )
