"""Zig-zag up-flow: a moth's counter-turning flight as a cpt layer (an example plugin, docs/plugins.md).

A male moth in a pheromone plume does not fly straight upwind: it zig-zags, crossing the wind at a
track angle of a few tens of degrees and turning back soon after it flies out of the odor (Kennedy
& Marsh, Science 184, 1974; the counter-turning of Li, Farrell & Cardé, Adaptive Behavior 9, 2001).
When the odor stays away it casts: ever wider sweeps across the wind, drifting back downwind to
where the plume was. This layer does that with the vehicle's binary fluorometer and current meter:

* after a detection (binary, ``concentration > threshold``): head up-flow offset by ``zig_angle`` to
  one side, and turn to the other side once no detection came for ``switch_delay`` s, then every
  2 · ``switch_delay`` s while none comes: the track zig-zags across the plume while it advances
  up-flow;
* λ s after the last detection contact counts as lost: one last chemical detection point (an LCDP,
  Li et al. Sec. III-B) goes out, for the Declare-Source layer above (with the zig-zag's own rule,
  ``DECLARE``), and the zig-zag goes on through the plume's gaps;
* ``patience`` s after the last detection the cast begins — legs at ``cast_angle`` from up-flow
  (beyond 90°: across the flow and back down it), alternately to each side, leg k lasting
  k · ``cast_leg`` s — until a detection (zig-zag again) or ``cast_duration``;
* otherwise (before the first contact, after a cast without one) the layer is inactive: Find-Plume
  below it sweeps the area.

Near the source the loop closes on itself: the zig-zag runs out of plume at the source, the LCDP
there goes out, the cast drifts back into the plume's head, the zig-zag climbs to the source again:
the LCDPs gather at the source and SIZ_T (``declare.*``) declares it.

The contract cpt asks of a layer's core (docs/plugins.md): ``PARAMS`` (a frozen dataclass whose
every field has a default and a ``spec`` with bounds and unit), ``INPUTS`` (here: the default, the
tick's sensing), ``step(sensing) -> Command``, ``OUTPUTS`` with a ``pop_<output>`` each, and here
``DECLARE``, the strategy's own declaration rule. It is
ROS-free and deterministic (no random numbers), so the node graph gives the in-process runner's
mission to the last bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cpt_behaviors.core.geometry import FlowFilter
from cpt_behaviors.core.types import Command, DetectionParams, Lcdp, Sensing
from cpt_declare.core.types import DeclareParams
from cpt_ros.fields import FieldError, check, field_spec, spec

__all__ = ["STRATEGY", "Zigzag", "ZigzagDeclare", "ZigzagParams"]

NAME = "zigzag"
#: the strategy ``zigzag`` (entry point ``cpt.strategies``): Find-Plume's sweep until the first
#: contact, the zig-zag, cpt's Declare-Source from its LCDPs; Avoid-Obstacle and the geofence when
#: the scenario has them, as every strategy
STRATEGY = ("find_plume", NAME, "declare_source", "avoid_obstacle", "geofence")


def _declare_field(name: str, default):
    """A field of the zig-zag's declaration rule, bounded as the ``declare.*`` field of its name."""
    fs = field_spec(DeclareParams, name)
    return spec(default, lo=fs.lo, hi=fs.hi, unit=fs.unit, choices=fs.choices)


@dataclass(frozen=True)
class ZigzagDeclare:
    """The zig-zag's own declaration rule (scenario block ``behaviors.zigzag.declare``): what cpt's
    Declare-Source layer declares with when the strategy is ``zigzag``, unless the scenario gives
    ``declare.*`` itself (as for the surge peers).

    Attributes
    ----------
    method : the declarator (``declare.method``). Default siz_t, the paper's.
    eps_t : ε_T, m (``declare.eps_t``). Default 8.0: the zig-zag leaves fewer LCDPs at the source
        than Maintain-Plume's Track-Out; chosen with ``n_dec`` on seeds 1-8 (the paper's 6 m / 6
        declared none of them, 8 m / 4 four; surge-cast's tuning chose 8 m too).
    n_dec : N_dec (``declare.n_dec``). Default 4 (8 m / 3 declared two, with four spurious).
    """

    method: str = _declare_field("method", "siz_t")
    eps_t: float = _declare_field("eps_t", 8.0)
    n_dec: int = _declare_field("n_dec", 4)

    def __post_init__(self):
        check(self)


@dataclass(frozen=True)
class ZigzagParams:
    """The zig-zag tracer (scenario block ``behaviors.zigzag``; ``detection`` is the scenario's
    ``behaviors.threshold`` and ``behaviors.lambda_s``, which every layer shares).

    Attributes
    ----------
    detection : the binary detector and λ (contact counts as lost λ s after the last detection).
    speed : m/s, commanded over the whole manoeuvre. Default 2.0: the paper's tracing speed.
    zig_angle : rad, the track's angle off up-flow while in contact. Default 0.5 (29°): moths fly
        track angles of a few tens of degrees; at 2 m/s it still makes 1.76 m/s up-flow and
        crosses a 2 m wide plume (its width near the source) in about two fluorometer samples.
    switch_delay : s without a detection before the counter-turn, and half the period of the
        counter-turns while none comes. Default 1.0: just over one sample of the 1.2 Hz fluorometer
        (0.83 s), so one missed sample turns back, and below λ (2 s), so the turn comes before
        contact counts as lost.
    patience : s without a detection the zig-zag goes on up-flow (through the plume's gaps; the
        LCDP still goes out at λ) before it casts. Default 10.0: a Farrell plume sampled at 1.2 Hz
        has gaps of several seconds inside it far from the source; chosen on seeds 1-8 over 5 and
        20 s (fewer LCDPs near the source either way).
    cast_angle : rad, the cast's legs' angle off up-flow. Default 2.0 (115°): across the flow and
        0.8 m/s back down it at 2 m/s, towards where the plume was (a cast straight across from past
        the source would never meet the plume again).
    cast_leg : s, the first cast leg's duration; leg k lasts k times this. Default 2.0: 4 m at 2 m/s,
        twice the plume's width near the source, so the first two legs bracket a plume just lost.
    cast_duration : s, the cast gives up (Find-Plume's turn) this long after it began. Default 30.0:
        legs of 2, 4, 6, 8, 10 s, the widest ±10 m across, and at most 25 m back down-flow; 60 s (as
        Reacquire-Plume's cloverleaf) drifted out of the area on seeds 1-8, 15 s lost the plume.
    flow_tau : s, time constant of the measured-flow low-pass. Default 2.0: as every cpt behavior.
    """

    detection: DetectionParams = field(default_factory=DetectionParams)
    speed: float = spec(2.0, lo=0.0, strict=True, hi=20.0, unit="m/s")
    zig_angle: float = spec(0.5, lo=0.0, hi=math.pi / 2, unit="rad")
    switch_delay: float = spec(1.0, lo=0.01, strict=True, hi=1000.0, unit="s")
    patience: float = spec(10.0, lo=0.0, hi=1e6, unit="s")
    cast_angle: float = spec(2.0, lo=0.0, hi=math.pi, unit="rad")
    cast_leg: float = spec(2.0, lo=0.01, strict=True, hi=1000.0, unit="s")
    cast_duration: float = spec(30.0, lo=0.0, hi=1e6, unit="s")
    flow_tau: float = spec(2.0, lo=0.0, hi=100.0, unit="s")

    def __post_init__(self):
        if not isinstance(self.detection, DetectionParams):
            raise FieldError("detection", f"{type(self.detection).__name__} is not a DetectionParams", type(self))
        check(self)


class Zigzag:
    """The zig-zag layer.

    Attributes
    ----------
    phase : "idle" (inactive: Find-Plume's turn), "zig" / "zag" (in contact, left / right of
        up-flow), or ``f"cast_{k}"`` while flying cast leg k.
    side : +1 (left of up-flow, counter-clockwise) or -1, the side of the current zig or cast leg.
    t_last, x_last, y_last : the last detection's time and point, None before the first.
    """

    PARAMS = ZigzagParams
    DECLARE = ZigzagDeclare
    OUTPUTS = ("lcdp",)  # each LCDP, popped after the step that made it (Declare-Source consumes it)
    COLOUR = "tab:gray"  # its tracks in mission plots

    def __init__(self, params: ZigzagParams | None = None) -> None:
        self.params = params or ZigzagParams()
        self._flow = FlowFilter(self.params.flow_tau)
        self.side = 1
        self.t_last: float | None = None
        self.x_last: float | None = None
        self.y_last: float | None = None
        self._t_first = math.nan
        self._flow_last = (math.nan, math.nan)
        self._in_contact = False
        self._flips = 0  # counter-turns since the last detection
        self._t_cast: float | None = None  # when the cast began (None: not casting)
        self._t_leg = 0.0
        self._leg = 0
        self._pending: list[Lcdp] = []
        self.phase = "idle"

    def pop_lcdp(self) -> Lcdp | None:
        return self._pending.pop(0) if self._pending else None

    def _cmd(self, offset: float) -> Command:
        return Command(NAME, True, self._flow.upflow + self.side * offset, self.params.speed)

    def step(self, s: Sensing) -> Command:
        p = self.params
        u, v = self._flow.update(s.t, s.flow_u, s.flow_v)
        if p.detection.detect(s.concentration):
            if not self._in_contact:
                self._t_first = s.t
            self._in_contact, self._t_cast, self._flips = True, None, 0
            self.t_last, self.x_last, self.y_last = s.t, s.x, s.y
            self._flow_last = (u, v)
        if self.t_last is not None and self._t_cast is None:
            quiet = s.t - self.t_last
            if self._in_contact and quiet > p.detection.lambda_s:
                # contact lost for λ s: the LCDP of this contact (the zig-zag goes on up-flow)
                self._in_contact = False
                self._pending.append(Lcdp(self.t_last, self.x_last, self.y_last, *self._flow_last,
                                          t_first=self._t_first))
            if quiet <= p.patience:
                # counter-turns at switch_delay, then every 2 switch_delay: legs of equal width about
                # the line the vehicle left the plume on
                due = 0 if quiet < p.switch_delay else 1 + int((quiet - p.switch_delay) // (2.0 * p.switch_delay))
                if due > self._flips:
                    self.side, self._flips = -self.side, due
                self.phase = "zig" if self.side > 0 else "zag"
                return self._cmd(p.zig_angle)
            # no detection for patience s: the plume is behind (past the source) or lost: cast
            self._t_cast, self._t_leg, self._leg = s.t, s.t, 1
            self.side = -self.side
        if self._t_cast is None or s.t - self._t_cast > p.cast_duration:
            self.phase = "idle"
            return Command(NAME, False)
        if s.t - self._t_leg >= self._leg * p.cast_leg:  # leg k done: the next, one cast_leg longer
            self._t_leg, self._leg, self.side = s.t, self._leg + 1, -self.side
        self.phase = f"cast_{self._leg}"
        return self._cmd(p.cast_angle)
