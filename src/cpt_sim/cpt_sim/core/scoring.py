"""Mission scoring by the paper's definitions (Li et al. Sec. IV), from the simulator's truth.

success: declared by T_max within ``success_radius`` (10 m) of the true source; spurious:
declared farther; over_time: no declaration by T_max. T_D runs from the first time the true
vehicle is within 10 m of the source to the declaration; T_T from the start until the vehicle is
home again. All times are reported relative to the mission start ``t0`` (the simulator's clock
includes the plume spin-up). Shared by the in-process runner and the simulator node, so both
score identically.

The references' rule is scored beside the paper's: GSL (``Algorithm::checkSourceFound``) and OTTO
count a search as successful when the vehicle itself comes within a radius of the source (GSL's
``distance_found``, OTTO's source cell), with no declaration; ``t_arrive_s`` is the first time the
true vehicle is within ``arrival_radius`` of the source, at or before T_max (None: it never was).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cpt_ros.fields import FieldError, check, spec

OUTCOMES = ("success", "spurious", "over_time")


@dataclass(frozen=True)
class ScoringParams:
    """How a mission is scored (paper Sec. IV).

    Attributes
    ----------
    source : (x, y) true source, m (paper (20, 0)).
    success_radius : m, success = declared within this distance of the true source; also where
        T_D starts (paper 10).
    t_max : T_max, s; no declaration by then = over time (paper 1000).
    t_hard : s, the return home may run past T_max (only a late *declaration* fails a mission);
        the mission stops here (>= t_max; the scenario uses 2 T_max).
    flow_mean : (u, v) mean flow, m/s, to split the error into down-flow (+) and cross-flow parts.
    arrival_radius : m, the references' rule: the vehicle arrived when it came this close to the
        true source by T_max (``t_arrive_s``). Default 2.0.
    """

    source: tuple[float, float] = spec((20.0, 0.0), lo=-1e5, hi=1e5, unit="m")
    success_radius: float = spec(10.0, lo=0.0, hi=1000.0, unit="m")
    t_max: float = spec(1000.0, lo=1.0, hi=1e6, unit="s")
    t_hard: float = spec(2000.0, lo=1.0, hi=2e6, unit="s")
    flow_mean: tuple[float, float] = spec((2.0, 0.0), lo=-20.0, hi=20.0, unit="m/s")
    arrival_radius: float = spec(2.0, lo=0.0, hi=1000.0, unit="m")

    def __post_init__(self):
        check(self)
        if self.t_hard < self.t_max:
            raise FieldError("t_hard", f"{self.t_hard!r} is below t_max ({self.t_max!r}); allowed t_hard >= t_max",
                             type(self))


class Scorer:
    def __init__(self, params: ScoringParams, t0: float = 0.0):
        self.p = params
        self.t0 = float(t0)
        self.t_first_within: float | None = None
        self.t_arrive: float | None = None  # first time within arrival_radius, at or before T_max
        self.min_distance = math.inf  # closest approach to the source by T_max, m
        self.declaration: tuple[float, float, float] | None = None  # (t, x, y), absolute time
        self.t_complete: float | None = None

    def observe(self, t: float, x: float, y: float) -> None:
        """The true vehicle position at a control tick (absolute time t, s)."""
        d = math.hypot(x - self.p.source[0], y - self.p.source[1])
        if self.t_first_within is None and d <= self.p.success_radius:
            self.t_first_within = t
        if t - self.t0 <= self.p.t_max:
            self.min_distance = min(self.min_distance, d)
            if self.t_arrive is None and d <= self.p.arrival_radius:
                self.t_arrive = t

    def declare(self, t: float, x: float, y: float) -> None:
        """A source declaration (the first one counts)."""
        if self.declaration is None:
            self.declaration = (float(t), float(x), float(y))

    def complete(self, t: float) -> None:
        """The vehicle is home after declaring: mission complete."""
        if self.t_complete is None:
            self.t_complete = float(t)

    def finished(self, t: float) -> bool:
        """True once nothing can change the result any more (complete, late, or out of time)."""
        if self.t_complete is not None:
            return True
        if t - self.t0 >= self.p.t_hard:
            return True
        return self.declaration is None and t - self.t0 >= self.p.t_max

    def result(self, lcdp_count: int, seed: int) -> dict:
        """The fixed mission JSON keys (docs/missions.md, "Mission JSON") plus dx/dy/down-flow detail keys."""
        out = {"outcome": "over_time", "declared": None, "error_m": None, "t_declare_s": None, "t_d_s": None,
               "t_mission_s": None if self.t_complete is None else self.t_complete - self.t0,
               "lcdp_count": int(lcdp_count), "seed": int(seed), "dx_m": None, "dy_m": None, "downflow_m": None,
               "t_arrive_s": None if self.t_arrive is None else self.t_arrive - self.t0,
               "t_within_s": None if self.t_first_within is None else self.t_first_within - self.t0,
               "min_distance_m": self.min_distance if math.isfinite(self.min_distance) else None}
        d = self.declaration
        if d is None or d[0] - self.t0 > self.p.t_max:
            return out
        t, x, y = d
        sx, sy = self.p.source
        err = math.hypot(x - sx, y - sy)
        mu, mv = self.p.flow_mean
        norm = math.hypot(mu, mv) or 1.0
        out.update(
            outcome="success" if err <= self.p.success_radius else "spurious",
            declared=[x, y], error_m=err, t_declare_s=t - self.t0,
            t_d_s=(t - self.t_first_within) if self.t_first_within is not None and self.t_first_within <= t else None,
            dx_m=x - sx, dy_m=y - sy, downflow_m=((x - sx) * mu + (y - sy) * mv) / norm,
        )
        return out
