"""Infotaxis: move where the expected information gain about the source is largest.

Vergassola, Villermaux & Shraiman, "'Infotaxis' as a strategy for searching without gradients",
Nature 445, 406–409 (2007), as OTTO implements it. The decision — the posterior over a grid of
cells, Bayes' update with "not found here", the expected entropy change of each move — is
``core.infotaxis_core.InfotaxisCore``, the same object that plays OTTO's own grid POMDP in
``test_infotaxis_otto.py``. This layer drives it from a vehicle:

* Prior: uniform over the operating area (cells of ``cell`` m).
* Observations: one per fluorometer sample (``sample_period``: the sensor holds its value between
  samples), a miss or a hit of the binary detector, under the detection model
  ``cpt_peers.core.encounter`` (the simulator's calibrated hit map, in the frame of the measured
  flow, the cell's size convolved in), tempered by ``evidence_weight`` (consecutive samples are
  correlated). "Not found here" (OTTO's update) rules out ``find_probability`` of the vehicle's
  cell; the tuning set it to 0 (a vehicle does not see the source it passes over).
* Moves: ``moves`` headings evenly spaced from +x (8: the axes and diagonals; OTTO's grid has the 4
  axes), each a point ``step`` m away; staying is not a move (neither Vergassola's nor OTTO's
  searcher stays). A new decision when the vehicle reaches its goal (or after 1.5 x the time the
  step takes), i.e. about one per sample.

Declaration (the reference's search ends on entering the source's cell, which a vehicle cannot
see; cpt declares as GrGSL and PMFS do): when the posterior's spread, the square root of its
variance Σ P·|r − r̄|², has been at most ``declare_std`` for ``declare_samples`` samples in a row,
its mean r̄ is declared and the vehicle goes home (``cpt_peers.core.reporting``). Until then
infotaxis is always active: it is the whole search, plume finding included, so the strategy has no
Find-Plume layer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpt_behaviors.core.geometry import FlowFilter, heading_to
from cpt_behaviors.core.types import Command, Sensing
from cpt_ros.fields import FieldError, spec

from . import kernels as kn
from .encounter import ModelSearchParams, model_constants, spread
from .infotaxis_core import InfotaxisCore
from .reporting import DeclareAndReturn, HomeReports

__all__ = ["Infotaxis", "InfotaxisParams"]

NAME = "infotaxis"


@dataclass(frozen=True)
class InfotaxisParams(ModelSearchParams):
    """Infotaxis (the area, the model, the flow filter, the speed and home: ``ModelSearchParams``).

    Attributes
    ----------
    cell : m, posterior grid cell. Default 2.5: 40 x 40 cells (the plume map's grid).
    step : m, the distance to a neighbouring candidate. Default 2.0: one step per fluorometer sample
        at 2 m/s (Vergassola: one move per observation).
    moves : candidate headings, evenly spaced from +x. Default 8 (the axes and the diagonals).
    margin : m, candidates closer than this to the area's edge are not taken. Default 2.0.
    find_probability : the chance that a source in the vehicle's cell would have been found: the
        share of that cell's probability each sample rules out ("not found here") and the weight of
        the "found" term of ΔS. OTTO's and Vergassola's searcher: 1. Tuned (seed 7): 0 — a vehicle
        passing over the source does not see it, and ruling out the cells it passes erases the
        source's own (1: 0–48 % success; 0.25: 2–84 %; 0: up to 100 %).
    evidence_weight : w, the exponent of each sample's likelihood (1 = independent samples). Tuned: 0.6.
    declare_std : m, declare when the posterior's spread sqrt(Σ P·|r − r̄|²) is at most this. Tuned: 3.0.
    declare_samples : consecutive samples the spread must stay at most ``declare_std``.
    """

    cell: float = spec(2.5, lo=0.1, hi=100.0, unit="m")
    step: float = spec(2.0, lo=0.0, strict=True, hi=100.0, unit="m")
    moves: int = spec(8, lo=3, hi=64)
    margin: float = spec(2.0, lo=0.0, hi=1000.0, unit="m")
    find_probability: float = spec(0.0, lo=0.0, hi=1.0)
    evidence_weight: float = spec(0.6, lo=0.0, strict=True, hi=1.0)
    declare_std: float = spec(3.0, lo=0.0, strict=True, hi=1000.0, unit="m")
    declare_samples: int = spec(5, lo=1, hi=1000000)

    def __post_init__(self):
        super().__post_init__()
        _check_grid(self)


def _check_grid(p) -> None:
    """A posterior grid that fits in memory (at most 250 000 cells)."""
    cells = round((p.x_max - p.x_min) / p.cell) * round((p.y_max - p.y_min) / p.cell)
    if cells > 250_000:
        raise FieldError("cell", f"{p.cell!r} makes {cells} cells over the area; allowed at most 250000", type(p))


class Infotaxis(HomeReports):
    """Infotaxis layer: always active; declares by its own rule, then goes home.

    Attributes
    ----------
    core : the decision (``InfotaxisCore``): its ``p`` is the posterior, flat, cell iy * nx + ix.
    phase : "search", then the go-home behavior's phases ("to_home", "complete", ...).
    n_observations, n_detections : samples used and how many were detections.
    """

    OUTPUTS = ("declaration", "mission_complete")

    def __init__(self, params: InfotaxisParams | None = None) -> None:
        self.params = p = params or InfotaxisParams()
        self.nx = max(1, int(round((p.x_max - p.x_min) / p.cell)))
        self.ny = max(1, int(round((p.y_max - p.y_min) / p.cell)))
        self.dx = (p.x_max - p.x_min) / self.nx
        self.dy = (p.y_max - p.y_min) / self.ny
        xs = p.x_min + (np.arange(self.nx) + 0.5) * self.dx
        ys = p.y_min + (np.arange(self.ny) + 0.5) * self.dy
        gx, gy = np.meshgrid(xs, ys)
        self.cx, self.cy = gx.ravel(), gy.ravel()
        n = self.cx.shape[0]
        self.core = InfotaxisCore(np.ones(n), evidence_weight=p.evidence_weight, p_find=p.find_probability)
        # a source anywhere in its cell: the cell's own spread (uniform, per axis) in the model
        self._spread = math.sqrt((self.dx * self.dx + self.dy * self.dy) / 24.0)
        self._headings = [(math.cos(2.0 * math.pi * k / p.moves), math.sin(2.0 * math.pi * k / p.moves))
                          for k in range(p.moves)]
        self._h = np.empty(n)
        self._lik = np.empty((p.moves, 2, n))
        self._flow = FlowFilter(p.flow_tau)
        self._t_obs: float | None = None
        self._goal: tuple[float, float] | None = None
        self._t_goal = 0.0
        self.n_observations = 0
        self.n_detections = 0
        self._held = 0  # consecutive samples meeting the declaration condition
        self.home = DeclareAndReturn(NAME, NAME, p.home)
        self.phase = "search"

    @property
    def posterior(self) -> np.ndarray:
        return self.core.p.reshape(self.ny, self.nx)

    def cell_of(self, x: float, y: float) -> int:
        """Flat index of the cell holding (x, y), or −1 outside the grid."""
        p = self.params
        ix = math.floor((x - p.x_min) / self.dx)
        iy = math.floor((y - p.y_min) / self.dy)
        if 0 <= ix < self.nx and 0 <= iy < self.ny:
            return iy * self.nx + ix
        return -1

    def _model(self) -> np.ndarray:
        return model_constants(self.params.encounter, self._flow.u, self._flow.v, self.params.sample_period,
                               self._spread)

    def observe(self, x: float, y: float, detected: bool) -> None:
        """Bayes' rule for one fluorometer sample at (x, y): not found in its cell, a hit or a miss."""
        h = self._h
        kn.hit_probability(float(x), float(y), self.cx, self.cy, self._model(), h)
        if not detected:
            np.subtract(1.0, h, out=h)
        self.core.observe(h, self.cell_of(x, y))
        self.n_observations += 1
        self.n_detections += int(detected)

    def _outside(self, x: float, y: float) -> float:
        """How far (x, y) lies outside the area shrunk by the margin, m (0 inside)."""
        p = self.params
        ox = max(p.x_min + p.margin - x, 0.0, x - (p.x_max - p.margin))
        oy = max(p.y_min + p.margin - y, 0.0, y - (p.y_max - p.margin))
        return math.hypot(ox, oy)

    def candidates(self, x: float, y: float) -> list[tuple[float, float]]:
        """The points ``step`` away along each heading: those inside the area minus the margin, or,
        for a vehicle a turn has carried outside it, those that bring it back closer."""
        p = self.params
        here = self._outside(x, y)
        return [(x + p.step * ux, y + p.step * uy) for ux, uy in self._headings
                if self._outside(x + p.step * ux, y + p.step * uy) < max(here, 1e-9)]

    def entropy_changes(self, cands: list[tuple[float, float]]) -> np.ndarray:
        """Vergassola's expected entropy change ΔS of each candidate (``InfotaxisCore``)."""
        n = len(cands)
        lik = self._lik[:n]
        kn.binary_likelihood(np.array([c[0] for c in cands]), np.array([c[1] for c in cands]), self.cx, self.cy,
                             self._model(), lik)
        found = np.array([self.cell_of(cx, cy) for cx, cy in cands], dtype=np.int64)
        return self.core.entropy_changes(lik, found)

    def choose(self, x: float, y: float) -> tuple[float, float]:
        """The candidate with the most negative expected entropy change (ties: the first)."""
        cands = self.candidates(x, y)
        return cands[int(np.argmin(self.entropy_changes(cands)))]

    def estimate(self) -> tuple[float, float, float]:
        """(x, y, spread): the posterior's mean and the square root of its variance, m."""
        mx, my, rms, _ = spread(self.core.p, self.cx, self.cy)
        return mx, my, rms

    def step(self, s: Sensing) -> Command:
        p = self.params
        self._flow.update(s.t, s.flow_u, s.flow_v)
        if self.home.declared:
            cmd = self.home.step(s)
            self.phase = self.home.behavior.phase
            return cmd
        if self._t_obs is None or s.t - self._t_obs >= p.sample_period - 1e-9:
            self._t_obs = s.t
            self.observe(s.x, s.y, p.detection.detect(s.concentration))
            x, y, rms = self.estimate()
            self._held = self._held + 1 if rms <= p.declare_std else 0
            if self._held >= p.declare_samples:
                self.home.declare(s.t, x, y, self.n_detections)
                cmd = self.home.step(s)
                self.phase = self.home.behavior.phase
                return cmd
        # a new decision once the goal is reached or the move takes 1.5 x its time (a goal behind
        # the vehicle costs a turn; decide again from where it is)
        if (self._goal is None or s.t - self._t_goal >= 1.5 * p.step / p.speed
                or math.hypot(self._goal[0] - s.x, self._goal[1] - s.y) <= 0.5):
            self._goal, self._t_goal = self.choose(s.x, s.y), s.t
        return Command(NAME, True, heading_to(s.x, s.y, *self._goal), p.speed)
