"""The surge half of the moth-inspired strategies: straight up-flow while in the plume.

Kennedy & Marsh (Science 184, 1974) describe a male moth's answer to a pheromone plume: on contact
it *surges* upwind; when the odor is lost it *casts* across the wind. Robotic plume tracers copy it:
Li, Farrell & Cardé (Adaptive Behavior 9, 2001), Hayes, Martinoli & Goodman (IEEE Sensors J. 2(3),
2002: "spiral-surge"), and the ``surge_cast`` / ``surge_spiral`` strategies of the MAPIRlab
GasSourceLocalization suite (GSL: ``PlumeTracking``, ``SurgeCast``, ``SurgeSpiral`` of its
``gsl_server``) users compare stacks with. cpt's peers follow GSL's moves (each subclass says
where and why it differs). This base class is the shared part:

* a detection (binary, ``concentration > threshold``) -> surge: head straight up-flow (into the
  low-pass filtered measured flow) at ``surge_speed``, and keep surging for λ s after the last hit
  (GSL: a surge goal ``step`` m up-wind after every stop that measured gas, interrupted when the
  running mean of the last 10 readings falls below the threshold);
* contact lost for λ s -> one last-detection point (an LCDP, the same definition as Maintain-Plume's,
  Li et al. Sec. III-B) goes out, so the Declare-Source layer declares from it with the peer's own
  rule (``behaviors.<peer>.declare``); then the subclass's loss manoeuvre runs — waypoint legs
  planned once, in the flow frame frozen at the loss (GSL locks the wind direction when a cast
  begins) — until contact is regained (-> surge again, as GSL's "gas found" interrupt) or the
  last leg is done;
* then GSL's exploration (``Algorithm::getRandomPoseInMap``): a random goal in the square of
  half-width ``explore_step`` around the vehicle, the next one when it is reached — a random walk
  that stays where the plume was lost and waits for the meander to bring it back — until a hit
  or for ``explore_duration`` s; then the layer goes inactive and Find-Plume (the layer below)
  sweeps the area.

Where cpt differs from GSL, and why:

* No stop-and-measure. GSL's robot stops ``stop_and_measure_time`` (2 s) after every goal and
  decides on the averaged readings; every strategy in cpt's harness senses on the move at the
  fluorometer's 1.2 Hz, and an LCDP needs the last hit's position, so the peers sense as the
  paper's behaviors do. A leg therefore ends when the vehicle has reached its waypoint's line
  (within ``accept_radius``) rather than when a navigation goal reports success.
* The search before the first contact, and after ``explore_duration`` of exploration without
  one, is Find-Plume's sweep, the search every strategy of the harness shares: GSL explores
  forever, and its random walk would not find a plume 67 m from home.
* No wind threshold: GSL does not surge or cast below ``th_wind_present``; cpt's scenarios always
  have a measured current, so the peers steer by its low-pass whatever its speed.

What differs from the paper's Maintain-Plume: no offset angle β towards the plume side and no
counter-turn at a plume exit — the moth surges straight up-flow and only searches once lost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cpt_behaviors.core.geometry import FlowFilter, heading_to
from cpt_behaviors.core.types import Command, DetectionParams, Lcdp, Sensing
from cpt_declare.core.types import DeclareParams
from cpt_ros.fields import FieldError, check, field_spec, spec

__all__ = ["DeclareRule", "Leg", "Surge", "SurgeParams", "declare_field"]


def declare_field(name: str, default):
    """A field of a peer's declaration rule, bounded as the same ``declare.*`` field (one set of bounds)."""
    fs = field_spec(DeclareParams, name)
    return spec(default, lo=fs.lo, hi=fs.hi, unit=fs.unit, choices=fs.choices)


@dataclass(frozen=True)
class DeclareRule:
    """A surge peer's own declaration rule: how the Declare-Source layer declares from its LCDPs.

    The scenario block ``behaviors.<peer>.declare`` (each peer's subclass holds its defaults, chosen
    by a tuning run; ``scenarios/paper.yaml`` says which). The rule replaces ``declare.method``,
    ``declare.eps_t`` and ``declare.n_dec`` when the scenario's strategy is the peer, unless the
    scenario file or ``--set`` gives any ``declare.*`` key: then ``declare.*`` is used as given
    (``cpt_mission.scenario.resolve_declare``).

    Attributes
    ----------
    method : the declarator (``declare.method``): siz_t | joe2005 | refined.
    eps_t : ε_T, m (``declare.eps_t``).
    n_dec : N_dec (``declare.n_dec``).
    """

    method: str = declare_field("method", "siz_t")
    eps_t: float = declare_field("eps_t", 6.0)
    n_dec: int = declare_field("n_dec", 6)

    def __post_init__(self):
        check(self)


@dataclass(frozen=True)
class Leg:
    """One leg of a loss manoeuvre: its waypoint (x, y), m, and its unit direction of travel (ux, uy).
    The leg is done once the vehicle is past the line through the waypoint across that direction
    (within ``accept_radius``): a turn circle that misses the point still crosses the line."""

    x: float
    y: float
    ux: float
    uy: float

    def done(self, x: float, y: float, accept: float) -> bool:
        return (x - self.x) * self.ux + (y - self.y) * self.uy >= -accept


@dataclass(frozen=True)
class SurgeParams:
    """The surge, shared by surge-cast and surge-spiral.

    Attributes
    ----------
    detection : threshold and λ (contact counts as lost λ s after the last detection; the LCDP rule).
    surge_speed : m/s up-flow while in contact. Default 2.0, the paper's tracing speed.
    search_speed : m/s during the cast or the spiral. Default 2.0 (as Reacquire-Plume).
    max_duration : s, the loss manoeuvre (cast or spiral) is cut short this long after it started,
        and the exploration begins. Default 60.0 (as Reacquire-Plume's cloverleaf).
    flow_tau : s, time constant of the measured-flow low-pass. Default 2.0 (as every behavior).
    accept_radius : m, a leg of the manoeuvre ends this close to its waypoint's line. Default 1.0
        (as Reacquire-Plume's waypoints).
    explore_step : m, half-width of the square GSL's exploration draws each random goal from,
        around the vehicle. Default 1.0: GSL's 0.5 m, scaled as the cast step (GSL's default 1 m,
        cpt's 2 m).
    explore_speed : m/s during the exploration. Default 0.5: GSL's robot walks 0.5 m goals with
        2 s stops (~0.2 m/s); at 0.5 m/s the vehicle turns within 0.5 m (1 rad/s), so it walks the
        goals instead of circling them.
    explore_duration : s of exploration after the manoeuvre before the layer hands back to
        Find-Plume; 0 = none. Default 120.0 (four large-meander periods, ~31 s, for the plume to
        come back); each peer sets its own.
    seed : the exploration's own generator seed (its random goals), the same in runner and node.
        Default 0.
    """

    detection: DetectionParams = field(default_factory=DetectionParams)
    surge_speed: float = spec(2.0, lo=0.0, strict=True, hi=20.0, unit="m/s")
    search_speed: float = spec(2.0, lo=0.0, strict=True, hi=20.0, unit="m/s")
    max_duration: float = spec(60.0, lo=0.0, strict=True, hi=1e6, unit="s")
    flow_tau: float = spec(2.0, lo=0.0, hi=100.0, unit="s")
    accept_radius: float = spec(1.0, lo=0.01, hi=100.0, unit="m")
    explore_step: float = spec(1.0, lo=0.01, hi=1000.0, unit="m")
    explore_speed: float = spec(0.5, lo=0.0, strict=True, hi=20.0, unit="m/s")
    explore_duration: float = spec(120.0, lo=0.0, hi=1e6, unit="s")
    seed: int = spec(0, lo=0, hi=4294967295)

    def __post_init__(self):
        if not isinstance(self.detection, DetectionParams):
            raise FieldError("detection", f"{type(self.detection).__name__} is not a DetectionParams", type(self))
        check(self)


class Surge:
    """Surge + a loss manoeuvre of waypoint legs; subclasses define ``NAME``, ``SEARCH`` (the phase
    name) and ``_plan``.

    Attributes
    ----------
    phase : "idle" (never in contact, or the search gave up: Find-Plume's turn), "surge",
        ``f"{SEARCH}_{k}"`` while flying leg k of the manoeuvre, or "explore".
    t_last, x_last, y_last : T_last and the last detection point, or None before the first detection.
    origin : (x, y) where contact was last lost (the manoeuvre's start), or None.
    legs : the current manoeuvre's legs (planned when contact was lost), empty before.
    """

    NAME = "surge"
    SEARCH = "search"
    #: each LCDP, popped after the step that made it (Declare-Source consumes it)
    OUTPUTS = ("lcdp",)

    def __init__(self, params: SurgeParams) -> None:
        self.params = params
        self._flow = FlowFilter(params.flow_tau)
        self.t_last: float | None = None
        self.x_last: float | None = None
        self.y_last: float | None = None
        self._flow_last = (math.nan, math.nan)
        self._t_first: float | None = None
        self._in_contact = False
        self._searching = False
        self._t_search = 0.0
        self._pending: list[Lcdp] = []
        self.origin: tuple[float, float] | None = None
        self.legs: tuple[Leg, ...] = ()
        self._leg = 0
        self._t_explore: float | None = None  # when the exploration began (None: not exploring)
        self._goal: Leg | None = None
        self._rng = np.random.default_rng(params.seed)
        self.phase = "idle"

    def pop_lcdp(self) -> Lcdp | None:
        return self._pending.pop(0) if self._pending else None

    def _cmd(self, heading: float, speed: float) -> Command:
        return Command(self.NAME, True, heading, speed)

    def step(self, s: Sensing) -> Command:
        p = self.params
        u, v = self._flow.update(s.t, s.flow_u, s.flow_v)
        if p.detection.detect(s.concentration):
            if not self._in_contact:
                self._t_first = s.t
            self._in_contact, self._searching = True, False
            self.t_last, self.x_last, self.y_last = s.t, s.x, s.y
            self._flow_last = (u, v)
            self.phase = "surge"
            return self._cmd(self._flow.upflow, p.surge_speed)
        if self._in_contact:
            if s.t - self.t_last <= p.detection.lambda_s:
                self.phase = "surge"  # the moth keeps surging briefly after the last hit
                return self._cmd(self._flow.upflow, p.surge_speed)
            # contact lost for λ s: the LCDP of this contact, then the loss manoeuvre from here
            self._in_contact = False
            self._pending.append(Lcdp(self.t_last, self.x_last, self.y_last, *self._flow_last, t_first=self._t_first))
            self._searching, self._t_search = True, s.t
            self.origin = (s.x, s.y)
            self.legs = tuple(self._plan(s.x, s.y, self._flow.upflow))
            self._leg = 0
            self._t_explore = self._goal = None
            self.phase = f"{self.SEARCH}_0"
        if not self._searching:
            self.phase = "idle"
            return Command(self.NAME, False)
        if self._t_explore is None:
            if s.t - self._t_search > p.max_duration:
                return self._explore(s)
            while self._leg < len(self.legs) and self.legs[self._leg].done(s.x, s.y, p.accept_radius):
                self._leg += 1
                self.phase = f"{self.SEARCH}_{self._leg}"
            if self._leg < len(self.legs):
                leg = self.legs[self._leg]
                return self._cmd(heading_to(s.x, s.y, leg.x, leg.y), p.search_speed)
        return self._explore(s)  # the last leg is done without a hit: GSL's exploration

    def _explore(self, s: Sensing) -> Command:
        """GSL's exploration: random goals in a square of half-width ``explore_step`` around the
        vehicle, one after the other, for ``explore_duration``; then hand back to Find-Plume."""
        p = self.params
        if self._t_explore is None:
            self._t_explore = s.t
        if s.t - self._t_explore >= p.explore_duration:
            self._searching = False
            self.phase = "idle"
            return Command(self.NAME, False)
        self.phase = "explore"
        if self._goal is None or self._goal.done(s.x, s.y, 0.0):
            gx, gy = s.x + self._rng.uniform(-p.explore_step, p.explore_step), \
                s.y + self._rng.uniform(-p.explore_step, p.explore_step)
            d = math.hypot(gx - s.x, gy - s.y) or 1.0
            # the goal is reached at its line (no accept radius: a goal 1 m away would count at once)
            self._goal = Leg(gx, gy, (gx - s.x) / d, (gy - s.y) / d)
        return self._cmd(heading_to(s.x, s.y, self._goal.x, self._goal.y), p.explore_speed)

    # -- the loss manoeuvre ---------------------------------------------------------------------------
    def _plan(self, x: float, y: float, upflow: float) -> list[Leg]:  # pragma: no cover - abstract
        """The manoeuvre's legs from the vehicle's position (x, y) when contact was lost, with the
        up-flow direction ``upflow`` (rad) of that moment."""
        raise NotImplementedError
