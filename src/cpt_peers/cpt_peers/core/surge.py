"""The surge half of the moth-inspired strategies: straight up-flow while in the plume.

Kennedy & Marsh (Science 184, 1974) describe a male moth's answer to a pheromone plume: on contact
it *surges* upwind; when the odor is lost it *casts* across the wind. Robotic plume tracers copy it:
Li, Farrell & Cardé (Adaptive Behavior 9, 2001), Hayes, Martinoli & Goodman (IEEE Sensors J. 2(3),
2002: "spiral-surge"), and the surge_cast / surge_spiral strategies of the MAPIRlab
GasSourceLocalization suite users compare stacks with. This base class is the shared part:

* a detection (binary, ``concentration > threshold``) -> surge: head straight up-flow (into the
  low-pass filtered measured flow) at ``surge_speed``, and keep surging for λ s after the last hit;
* contact lost for λ s -> one last-detection point (an LCDP, the same definition as Maintain-Plume's,
  Li et al. Sec. III-B) goes out, so the same Declare-Source layer (``declare.method``) declares
  from it; then the subclass's loss manoeuvre (a cast or a spiral) runs until contact is regained
  or it gives up, and Find-Plume (the layer below) resumes.

What differs from the paper's Maintain-Plume: no offset angle β towards the plume side and no
counter-turn at a plume exit — the moth surges straight up-flow and only searches once lost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cpt_behaviors.core.geometry import FlowFilter
from cpt_behaviors.core.types import Command, DetectionParams, Lcdp, Sensing
from cpt_ros.fields import FieldError, check, spec

__all__ = ["Surge", "SurgeParams"]


@dataclass(frozen=True)
class SurgeParams:
    """The surge, shared by surge-cast and surge-spiral.

    Attributes
    ----------
    detection : threshold and λ (contact counts as lost λ s after the last detection; the LCDP rule).
    surge_speed : m/s up-flow while in contact. Default 2.0, the paper's tracing speed.
    search_speed : m/s during the cast or the spiral. Default 2.0 (as Reacquire-Plume).
    max_duration : s, the loss manoeuvre is abandoned this long after it started. Default 60.0 (as
        Reacquire-Plume's cloverleaf).
    flow_tau : s, time constant of the measured-flow low-pass. Default 2.0 (as every behavior).
    """

    detection: DetectionParams = field(default_factory=DetectionParams)
    surge_speed: float = spec(2.0, lo=0.0, strict=True, hi=20.0, unit="m/s")
    search_speed: float = spec(2.0, lo=0.0, strict=True, hi=20.0, unit="m/s")
    max_duration: float = spec(60.0, lo=0.0, strict=True, hi=1e6, unit="s")
    flow_tau: float = spec(2.0, lo=0.0, hi=100.0, unit="s")

    def __post_init__(self):
        if not isinstance(self.detection, DetectionParams):
            raise FieldError("detection", f"{type(self.detection).__name__} is not a DetectionParams", type(self))
        check(self)


class Surge:
    """Surge + a loss manoeuvre; subclasses define ``NAME``, ``_start_search`` and ``_search``.

    Attributes
    ----------
    phase : "idle" (never in contact, or the search gave up: Find-Plume's turn), "surge", or the
        subclass's search phase.
    t_last, x_last, y_last : T_last and the last detection point, or None before the first detection.
    """

    NAME = "surge"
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
            self._start_search(s)
        if not self._searching:
            self.phase = "idle"
            return Command(self.NAME, False)
        if s.t - self._t_search > p.max_duration:
            return self._give_up()
        heading = self._search(s)
        if heading is None:
            return self._give_up()
        return self._cmd(heading, p.search_speed)

    def _give_up(self) -> Command:
        self._searching = False
        self.phase = "idle"
        return Command(self.NAME, False)

    # -- the loss manoeuvre ---------------------------------------------------------------------------
    def _start_search(self, s: Sensing) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _search(self, s: Sensing) -> float | None:  # pragma: no cover - abstract
        """The heading (rad) of this tick, or None when the manoeuvre is complete without re-contact."""
        raise NotImplementedError
