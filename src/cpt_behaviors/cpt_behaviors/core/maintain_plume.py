"""Maintain-Plume: Track-In while detecting, Track-Out for λ s after the last detection (Fig. 4).

Moth-inspired (Li, Farrell & Cardé 2001; Li et al. T-RO 2006): while the binary detector fires the
vehicle heads up-flow with an offset β towards the plume side (Track-In, ΔT1 and ΔT3 in Fig. 4);
when the hits stop it counter-turns back across the plume (Track-Out, ΔT2) for up to λ s. Once
contact has been lost for λ s (ΔT4) the behavior goes inactive, Reacquire-Plume takes over, and one
LCDP (x_last, y_last, T_last) is emitted for Declare-Source (Sec. III-B).

"Plume side": the binary sensor cannot tell which side of the plume the vehicle left by, so the side
is the one the vehicle was moving towards when it made contact (it entered the plume moving that way,
so the plume extends that way), and it flips at every counter-turn (passive counter-turning).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cpt_ros.fields import FieldError, check, spec

from .geometry import FlowFilter, wrap_angle
from .types import Command, DetectionParams, Lcdp, Sensing

__all__ = ["MaintainPlume", "MaintainPlumeParams"]

NAME = "maintain_plume"


@dataclass(frozen=True)
class MaintainPlumeParams:
    """Parameters of Maintain-Plume.

    Attributes
    ----------
    detection : threshold and λ (shared with Reacquire-Plume so both agree on when contact is lost).
    beta : β, rad, Track-In offset from up-flow towards the plume side. Default 45° (0.7854), the
        wide end of the paper-family 20–45°: at a 1.2 Hz fluorometer the vehicle re-crosses the plume
        often enough (71 % of the speed still goes up-flow).
    beta_out : rad, Track-Out offset (after the counter-turn). Default 45°: a steeper cut back across
        the plume than Track-In, since the plume is known to be to that side, yet still up-flow.
    counter_turn_delay : s without a detection before the counter-turn. Default 0.3 s (3 ticks at
        10 Hz): single-tick gaps between filaments inside the plume are not exits; a real exit at
        2 m/s is ≤ 0.6 m past the edge when the turn starts.
    speed : m/s. Default 2.0 (REMUS-class tracing speed, equal to the paper's mean flow).
    flow_tau : s, measured-flow low-pass time constant. Default 2.0 (see FindPlumeParams).
    """

    detection: DetectionParams = field(default_factory=DetectionParams)
    beta: float = spec(0.7854, lo=0.0, hi=math.pi / 2, unit="rad")
    beta_out: float = spec(0.7854, lo=0.0, hi=math.pi / 2, unit="rad")
    counter_turn_delay: float = spec(0.3, lo=0.0, hi=100.0, unit="s")
    speed: float = spec(2.0, lo=0.0, hi=20.0, unit="m/s")
    flow_tau: float = spec(2.0, lo=0.0, hi=100.0, unit="s")

    def __post_init__(self):
        if not isinstance(self.detection, DetectionParams):
            raise FieldError("detection", f"{type(self.detection).__name__} is not a DetectionParams", type(self))
        check(self)


class MaintainPlume:
    """Maintain-Plume behavior: active while t − T_last ≤ λ; one LCDP per loss of contact.

    Attributes
    ----------
    phase : "idle" (no contact), "track_in" or "track_out".
    t_last, x_last, y_last : T_last and the last detection point, or None before the first detection.
    """

    #: each LCDP, popped after the step that made it (Declare-Source consumes it)
    OUTPUTS = ("lcdp",)

    def __init__(self, params: MaintainPlumeParams | None = None) -> None:
        self.params = params or MaintainPlumeParams()
        self._flow = FlowFilter(self.params.flow_tau)
        self.reset()

    def reset(self) -> None:
        self._flow.reset()
        self.t_last: float | None = None
        self.x_last: float | None = None
        self.y_last: float | None = None
        self._flow_last = (math.nan, math.nan)
        self.side = 1  # +1: offset to the left of up-flow (CCW), -1: to the right
        self.phase = "idle"
        self._in_contact = False  # a contact episode is open (no LCDP emitted for it yet)
        self._t_first: float | None = None  # first detection of the open contact episode
        self._turned = False  # the counter-turn for the current gap has been made
        self._pending: list[Lcdp] = []
        self.lcdp_count = 0

    def pop_lcdp(self) -> Lcdp | None:
        """The LCDP emitted by the last ``step`` (at most one per loss of contact), once; else None."""
        return self._pending.pop(0) if self._pending else None

    def step(self, s: Sensing) -> Command:
        """One control tick: Track-In / Track-Out command, or inactive."""
        p = self.params
        lam = p.detection.lambda_s
        u, v = self._flow.update(s.t, s.flow_u, s.flow_v)
        up = self._flow.upflow
        if p.detection.detect(s.concentration):
            if not self._in_contact:
                # New contact: the plume lies the way the vehicle was crossing the flow.
                cross = math.sin(wrap_angle(s.yaw - up))
                self.side = 1 if cross >= 0.0 else -1
                self._t_first = s.t
            # (re-contact after a counter-turn keeps the flipped side: it found the plume again)
            self._in_contact = True
            self._turned = False
            self.t_last, self.x_last, self.y_last = s.t, s.x, s.y
            self._flow_last = (u, v)
            self.phase = "track_in"
            return Command(NAME, True, wrap_angle(up + self.side * p.beta), p.speed)

        if not self._in_contact or self.t_last is None:
            self.phase = "idle"
            return Command(NAME, False)

        gap = s.t - self.t_last
        if gap > lam:
            # Contact lost for λ s: exactly one LCDP for this contact episode (Sec. III-B).
            self._in_contact = False
            self._pending.append(Lcdp(self.t_last, self.x_last, self.y_last, *self._flow_last, t_first=self._t_first))
            self.lcdp_count += 1
            self.phase = "idle"
            return Command(NAME, False)

        if gap <= p.counter_turn_delay:
            # A short gap between filaments: keep the Track-In heading.
            self.phase = "track_in"
            return Command(NAME, True, wrap_angle(up + self.side * p.beta), p.speed)
        if not self._turned:
            self.side = -self.side  # counter-turn: the plume is now behind the side we exited by
            self._turned = True
        self.phase = "track_out"
        return Command(NAME, True, wrap_angle(up + self.side * p.beta_out), p.speed)
