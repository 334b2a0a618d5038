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
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import BagError
from .reader import BagReader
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
    lcdp_count: int
    declared: list[float] | None
    t_declare_s: float | None
    lcdps_used: int | None
    recorded_declared: list[float] | None
    matches_recorded: bool | None
    truncated: str | None
    notes: list[str] = dataclasses.field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def scenario_of(reader: BagReader, sets: list[str] | None = None, scenario: str | None = None) -> dict:
    """The bag's scenario (metadata ``cpt_scenario``) or ``scenario``/``paper``, with ``sets`` applied."""
    from cpt_bringup.core.scenario import load_scenario

    text = reader.metadata.get(SCENARIO_METADATA, {}).get("yaml")
    if scenario is not None or not text:
        return load_scenario(scenario, sets or [])
    import yaml

    try:
        name = (yaml.safe_load(text) or {}).get("name", "bag")
    except yaml.YAMLError:
        raise BagError(f"{reader.path}: metadata {SCENARIO_METADATA!r} is not YAML") from None
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / f"{name}.yaml"
        f.write_text(text)
        s = load_scenario(str(f), sets or [])
    s["name"] = name
    return s


def _fill(cls, values: dict, **extra):
    names = {f.name for f in dataclasses.fields(cls)}
    kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items() if k in names}
    kw.update(extra)
    return cls(**kw)


def _stamp(msg) -> float:
    # the same ns → s conversion as the nodes (cpt_behaviors.core.wire), so times match bit for bit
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


def _messages(reader: BagReader, topic: str) -> list:
    return [m for _, m in reader.deserialized([topic])] if topic in reader.topics else []


def _current_series(reader: BagReader) -> _Series:
    return _Series([(_stamp(m), (m.twist.linear.x, m.twist.linear.y)) for m in _messages(reader, CURRENT_TOPIC)])


def _lcdps_recorded(reader: BagReader):
    """(declaration time, Lcdp) from /cpt/lcdp, as cpt_declare_source_node applies them.

    The message's ``flow``, ``emitted`` (the tick Maintain-Plume emitted it; 0 → T_last) and
    ``first_detection`` (T_first; 0 → unknown) are used when present; a bag of an older Lcdp without them gets the flow from /sensors/current at T_last
    and the time of receipt (log_time).
    """
    from cpt_behaviors.core.types import Lcdp

    current = None
    out = []
    for bm, m in reader.deserialized([LCDP_TOPIC]):
        t_last_ns = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        t_last = t_last_ns / 1e9
        if hasattr(m, "flow") and hasattr(m, "emitted"):
            flow = (float(m.flow.x), float(m.flow.y))
            emitted_ns = m.emitted.sec * 1_000_000_000 + m.emitted.nanosec or t_last_ns
        else:
            current = current or _current_series(reader)
            flow = current.at(t_last) or (math.nan, math.nan)
            emitted_ns = bm.log_time
        first_ns = m.first_detection.sec * 1_000_000_000 + m.first_detection.nanosec if hasattr(m, "first_detection") else 0
        t_first = first_ns / 1e9 if 0 < first_ns <= t_last_ns else math.nan
        out.append((emitted_ns / 1e9, Lcdp(t_last, float(m.point.x), float(m.point.y), *flow, t_first)))
    return out


def _yaw(q) -> float:
    from cpt_behaviors.core.wire import yaw_from_quaternion

    return yaw_from_quaternion(q.x, q.y, q.z, q.w)


def _lcdps_from_sensors(reader: BagReader, scenario: dict):
    """Re-derive LCDPs: step Maintain-Plume on each fluorometer sample with odom/current aligned to it."""
    from cpt_behaviors.core.maintain_plume import MaintainPlume, MaintainPlumeParams
    from cpt_behaviors.core.types import DetectionParams, Sensing

    for topic in (FLUOROMETER_TOPIC, ODOM_TOPIC, CURRENT_TOPIC):
        if topic not in reader.topics:
            raise BagError(f"--from-sensors needs {topic}, which {reader.path} does not have")
    b = scenario["behaviors"]
    det = DetectionParams(threshold=b["threshold"], lambda_s=b["lambda_s"])
    core = MaintainPlume(_fill(MaintainPlumeParams, b.get("maintain_plume", {}), detection=det))
    odom = _Series([(_stamp(m), (m.pose.pose.position.x, m.pose.pose.position.y, _yaw(m.pose.pose.orientation)))
                    for m in _messages(reader, ODOM_TOPIC)])
    current = _current_series(reader)
    fluor = sorted(((_stamp(m), m.concentration) for m in _messages(reader, FLUOROMETER_TOPIC)), key=lambda s: s[0])
    out = []
    for t, c in fluor:
        pose, flow = odom.at(t), current.at(t)
        if pose is None or flow is None:
            continue
        core.step(Sensing(t, pose[0], pose[1], pose[2], flow[0], flow[1], float(c)))
        while (lc := core.pop_lcdp()) is not None:
            out.append((t, lc))  # emitted at this tick, as /cpt/lcdp's ``emitted``
    return out


def declare_offline(path: str | Path, sets: list[str] | None = None, from_sensors: bool = False,
                    scenario: str | None = None, reader: BagReader | None = None) -> OfflineResult:
    """Recompute the declaration of a recorded mission. Raises BagError / ScenarioError on bad input."""
    from cpt_declare.core.methods import make_declarator
    from cpt_declare.core.types import DeclareParams

    reader = reader or BagReader(path)
    s = scenario_of(reader, sets, scenario)
    params = _fill(DeclareParams, s["declare"])
    try:
        declarator = make_declarator(params.method, params)
    except ValueError as exc:
        raise BagError(f"declare: {exc}") from None
    if from_sensors:
        lcdps = _lcdps_from_sensors(reader, s)
    else:
        if LCDP_TOPIC not in reader.topics:
            raise BagError(f"{reader.path} has no {LCDP_TOPIC} messages (record it, or use --from-sensors)")
        lcdps = _lcdps_recorded(reader)
    declaration, used = None, None
    for i, (t, lc) in enumerate(lcdps):
        try:
            d = declarator.add_lcdp(lc, t)
        except ValueError as exc:
            raise BagError(f"LCDP {i} ({lc}): {exc}") from None
        if d is not None:
            declaration, used = d, i + 1
            break
    recorded = None
    if DECLARED_TOPIC in reader.topics:
        pts = _messages(reader, DECLARED_TOPIC)
        if pts:
            recorded = [pts[-1].point.x, pts[-1].point.y]
    declared = None if declaration is None else [declaration.x, declaration.y]
    if recorded is None:
        match = None
    elif declared is None:
        match = False
    else:
        match = abs(declared[0] - recorded[0]) <= _MATCH_TOL and abs(declared[1] - recorded[1]) <= _MATCH_TOL
    return OfflineResult(
        bag=str(reader.path), scenario=s.get("name", "paper"), method=params.method, eps_t=params.eps_t,
        n_dec=params.n_dec, lcdps_from="sensors" if from_sensors else "lcdp", lcdp_count=len(lcdps),
        declared=declared, t_declare_s=None if declaration is None else declaration.t, lcdps_used=used,
        recorded_declared=recorded, matches_recorded=match,
        truncated=None if reader.recovery is None else reader.recovery.describe(),
        notes=list(reader.notes),
    )
