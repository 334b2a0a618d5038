"""Declarator types: parameters, LCDP records, the source identification zone and the declaration.

ROS-free. An LCDP may be any object with ``t_last``, ``x``, ``y`` and optionally ``flow_u``,
``flow_v`` (e.g. ``cpt_behaviors.core.types.Lcdp``); a missing or NaN flow means "unknown" (the
/cpt/lcdp message carries no flow, so a node fills it from /sensors/current when a method needs it).
"""

from __future__ import annotations

import bisect
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

from cpt_ros.fields import FieldError, check, spec

__all__ = ["METHODS", "Declaration", "DeclareParams", "Declarator", "LcdpRecord", "Zone", "as_record"]

#: the declarator registry, name (``declare.method``) -> class, in the paper's order. It lives here,
#: below the declarators, so DeclareParams checks a name against it without importing them;
#: ``methods.py`` fills it with every declarator (the only list of them).
METHODS: dict[str, type[Declarator]] = {}


@dataclass(frozen=True)
class DeclareParams:
    """Parameters of every declarator (flat, so ``--set declare.<field>=…`` reaches each one).

    Attributes
    ----------
    method : "siz_t" (paper, Eqs. 1–3) | "joe2005" (Farrell, Pang & Li 2005) | "refined" (cpt): a
        key of the declarator registry ``METHODS`` (filled by ``cpt_declare.core.methods``).
    eps_t : ε_T, m, the SIZ_T diameter threshold (Eq. 3). Paper: 6.0.
    n_dec : N_dec, the number of most recent LCDPs in SIZ_T (Eqs. 1–2). Paper: 6.
    flow_heading : rad, ENU direction the mean flow goes to, used only when no LCDP carries a flow
        (joe2005, refined). None (default): the mean of the LCDPs' measured flows.
    joe_count : joe2005, number of most up-flow last detection points compared. Ref: 3.
    joe_spread : joe2005, m, they must differ along the flow by less than this. Ref: 4.0.
    refined_* : see ``refined.py`` for what each does and why its default.
    """

    method: str = spec("siz_t", choices=lambda: tuple(METHODS))
    eps_t: float = spec(6.0, lo=0.01, hi=1000.0, unit="m")
    n_dec: int = spec(6, lo=1, hi=1000)
    flow_heading: float | None = spec(None, lo=-2.0 * math.pi, hi=2.0 * math.pi, unit="rad")
    joe_count: int = spec(3, lo=1, hi=1000)
    joe_spread: float = spec(4.0, lo=0.0, hi=1000.0, unit="m")
    refined_eps: float | None = spec(None, lo=0.01, hi=1000.0, unit="m")
    refined_n_dec: int = spec(7, lo=1, hi=1000)
    refined_inlier_radius: float = spec(5.0, lo=0.0, hi=1000.0, unit="m")
    refined_max_outliers: int = spec(2, lo=0, hi=999)
    refined_long_contact_s: float = spec(1.0, lo=0.0, hi=1e6, unit="s")
    refined_max_long_contacts: int = spec(1, lo=0, hi=1000)
    refined_max_span_s: float = spec(120.0, lo=0.0, hi=1e6, unit="s")
    refined_n_stall: int = spec(3, lo=1, hi=1000)
    refined_progress_tol: float = spec(3.0, lo=0.0, hi=1000.0, unit="m")
    refined_history_s: float = spec(120.0, lo=0.0, hi=1e6, unit="s")
    refined_upflow_margin: float = spec(5.0, lo=0.0, hi=1000.0, unit="m")
    refined_cross_band: float = spec(10.0, lo=0.0, hi=1000.0, unit="m")
    refined_along_quantile: float = spec(0.9, lo=0.0, hi=1.0)
    refined_along_offset: float = spec(1.0, lo=-100.0, hi=100.0, unit="m")
    refined_fallback_after_s: float = spec(600.0, lo=0.0, hi=1e6, unit="s")
    refined_fallback_min_lcdps: int = spec(5, lo=1, hi=1000)
    refined_fallback_radius: float = spec(2.0, lo=0.0, hi=1000.0, unit="m")
    refined_flow_window: int = spec(0, lo=0, hi=1_000_000)

    def __post_init__(self):
        check(self)
        if self.refined_max_outliers >= self.refined_n_dec:
            raise FieldError("refined_max_outliers", f"{self.refined_max_outliers} is not below refined_n_dec "
                                                     f"({self.refined_n_dec}); allowed 0 .. refined_n_dec - 1",
                             type(self))


@dataclass(frozen=True)
class LcdpRecord:
    """A validated LCDP: T_last (s), (x_last, y_last) (m), measured flow (m/s, NaN = unknown),
    T_first (s, first detection of the contact episode; NaN = unknown)."""

    t_last: float
    x: float
    y: float
    flow_u: float = math.nan
    flow_v: float = math.nan
    t_first: float = math.nan

    @property
    def contact_s(self) -> float:
        """T_last − T_first, s: how long this contact lasted (NaN if T_first is unknown)."""
        return self.t_last - self.t_first

    @property
    def has_flow(self) -> bool:
        return math.isfinite(self.flow_u) and math.isfinite(self.flow_v)


def as_record(lcdp: Any) -> LcdpRecord:
    """Validate an LCDP-like object. Raises ValueError on a non-finite T_last/x/y or infinite flow."""
    try:
        t, x, y = float(lcdp.t_last), float(lcdp.x), float(lcdp.y)
    except AttributeError as e:
        raise ValueError(f"an LCDP needs t_last, x and y attributes, got {lcdp!r}") from e
    if not (math.isfinite(t) and math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"LCDP must have finite t_last, x, y; got ({t}, {x}, {y})")
    fu = getattr(lcdp, "flow_u", None)
    fv = getattr(lcdp, "flow_v", None)
    fu = math.nan if fu is None else float(fu)
    fv = math.nan if fv is None else float(fv)
    if math.isinf(fu) or math.isinf(fv):
        raise ValueError(f"LCDP flow must be finite or NaN (unknown); got ({fu}, {fv})")
    tf = getattr(lcdp, "t_first", None)
    tf = math.nan if tf is None else float(tf)
    if math.isinf(tf) or tf > t:
        raise ValueError(f"LCDP t_first must be <= t_last ({t}) or NaN (unknown); got {tf}")
    return LcdpRecord(t, x, y, fu, fv, tf)


@dataclass(frozen=True)
class Declaration:
    """A declared source: (x, y), m; t, s (mission time of the declaration); method; n_used LCDPs."""

    x: float
    y: float
    t: float
    method: str
    n_used: int


@dataclass(frozen=True)
class Zone:
    """The source identification zone (SIZ_T, Eq. 1) as the method sees it.

    ``lcdps`` oldest first; box and ``diameter`` (Eq. 3 diagonal) in m, NaN while empty;
    ``source`` is the declared point once ``declared``.
    """

    lcdps: tuple[LcdpRecord, ...]
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    diameter: float
    eps_t: float
    declared: bool
    source: tuple[float, float] | None

    @classmethod
    def of(cls, lcdps: tuple[LcdpRecord, ...], eps_t: float, declaration: Declaration | None) -> Zone:
        if lcdps:
            xs = [p.x for p in lcdps]
            ys = [p.y for p in lcdps]
            x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
            diam = math.hypot(x1 - x0, y1 - y0)
        else:
            x0 = x1 = y0 = y1 = diam = math.nan
        src = None if declaration is None else (declaration.x, declaration.y)
        return cls(lcdps, x0, x1, y0, y1, diam, eps_t, declaration is not None, src)


class Declarator(ABC):
    """Common declarator API: feed LCDPs in; the first declaration is returned once, then latched.

    Keeps every accepted LCDP in T_last order (``history``); an exact duplicate (same T_last, x, y)
    is ignored; an LCDP arriving out of order is inserted in order.
    """

    method: str = ""

    def __init__(self, params: DeclareParams) -> None:
        if params.n_dec < 1:
            raise ValueError(f"n_dec must be >= 1, got {params.n_dec}")
        if not (params.eps_t >= 0.0):
            raise ValueError(f"eps_t must be >= 0, got {params.eps_t}")
        self.params = params
        self.reset()

    def reset(self) -> None:
        self.history: list[LcdpRecord] = []
        self._seen: set[tuple[float, float, float]] = set()
        self.declaration: Declaration | None = None

    def add_lcdp(self, lcdp: Any, t: float | None = None) -> Declaration | None:
        """Add one LCDP; returns the Declaration the first time a source is declared, else None.

        ``t``: s, the mission time of this call (default: the newest T_last), stamped on the
        declaration. After a declaration further LCDPs are ignored.
        """
        rec = as_record(lcdp)
        if self.declaration is not None:
            return None
        key = (rec.t_last, rec.x, rec.y)
        if key in self._seen:
            return None
        self._seen.add(key)
        keys = [p.t_last for p in self.history]
        self.history.insert(bisect.bisect_right(keys, rec.t_last), rec)
        result = self._evaluate()
        if result is None:
            return None
        x, y, n_used = result
        t_dec = self.history[-1].t_last if t is None else float(t)
        self.declaration = Declaration(float(x), float(y), t_dec, self.method, int(n_used))
        return self.declaration

    def window(self) -> tuple[LcdpRecord, ...]:
        """The N_dec most recent LCDPs, oldest first (the SIZ_T list of Sec. III-B)."""
        return tuple(self.history[-self.params.n_dec :])

    def zone(self) -> Zone:
        """The current zone (frozen at the declaration once declared)."""
        return Zone.of(self._zone_lcdps(), self.params.eps_t, self.declaration)

    def _zone_lcdps(self) -> tuple[LcdpRecord, ...]:
        return self.window()

    @abstractmethod
    def _evaluate(self) -> tuple[float, float, int] | None:
        """After an insertion: (x, y, n_used) to declare, or None."""
