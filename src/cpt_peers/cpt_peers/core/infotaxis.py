"""Infotaxis: move where the expected information gain about the source is largest.

Vergassola, Villermaux & Shraiman, "'Infotaxis' as a strategy for searching without gradients",
Nature 445, 406–409 (2007). The searcher keeps the posterior P(r₀) of the source position on a grid
(uniform prior over the operating area), updates it by Bayes' rule with every fluorometer sample —
a detection *and* a non-detection — under the encounter model ``cpt_peers.core.encounter``, and at
every decision moves to the candidate r_j (the 8 neighbouring points ``step`` m away, or staying)
that minimises the expected change of the posterior's Shannon entropy S = −Σ P ln P:

    ΔS(r_j) = P(r_j)·(−S) + (1 − P(r_j))·[ρ₀(r_j)·(S₀ − S) + ρ₁(r_j)·(S₁ − S)]

where P(r_j) is the probability that the source is at r_j (the search would end), ρ₁ = Σ P·h(r_j|·)
the predicted probability of a detection there, ρ₀ = 1 − ρ₁, and S₀, S₁ the entropies of the
posterior after a miss / a hit (given the source is not at r_j). The first term ("exploitation")
pulls towards likely cells, the second ("exploration") towards informative ones (Vergassola's Eq. 1).
Written for cpt from the paper; a binary detector gives the two outcomes 0 and ≥ 1 hits.

Observations: one per fluorometer sample (``sample_period`` = 1 / the sensor's rate): the sensor
holds its value between samples, so every control tick is not a new observation. Decisions: when
the vehicle reaches its goal (or after 1.5 × the time the step takes), i.e. about one per sample.

Declaration (cpt's rule; the paper's search ends on reaching the source, which a vehicle cannot
see): when, for ``declare_samples`` samples in a row, the posterior holds at least ``declare_mass``
within ``declare_radius`` of its most likely cell *and* the vehicle is within ``declare_radius`` of
it, the probability-weighted mean of those cells is declared and the vehicle goes home
(``cpt_peers.core.reporting``). Until then infotaxis is always active: it is the whole search,
plume finding included, so the strategy has no Find-Plume layer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpt_behaviors.core.geometry import FlowFilter, heading_to
from cpt_behaviors.core.types import Command, Sensing
from cpt_ros.fields import FieldError, spec

from . import kernels as kn
from .encounter import ModelSearchParams, detection_probability, model_constants
from .reporting import DeclareAndReturn, HomeReports

__all__ = ["Infotaxis", "InfotaxisParams", "entropy"]

NAME = "infotaxis"
_MOVES = [(math.cos(k * math.pi / 4.0), math.sin(k * math.pi / 4.0)) for k in range(8)] + [(0.0, 0.0)]


@dataclass(frozen=True)
class InfotaxisParams(ModelSearchParams):
    """Infotaxis (the area, the model, the flow filter, the speed and home: ``ModelSearchParams``).

    Attributes
    ----------
    cell : m, posterior grid cell. Default 2.5: 40 x 40 cells (the plume map's grid), finer than the
        plume's ~3 m width scale λ of the model.
    step : m, the distance to a neighbouring candidate. Default 2.0: one step per fluorometer sample
        at 2 m/s (Vergassola: one move per observation).
    margin : m, candidates closer than this to the area's edge are not taken. Default 2.0.
    declare_mass : the posterior mass within ``declare_radius`` of the most likely cell that
        declares. Default 0.8 (32 missions, batch seed 99: 0.6 -> 11, 0.8 -> 15 successes; the
        misses are spurious declarations either way, see ``encounter``).
    declare_radius : m. Default 3.0 (the cell and its 4 neighbours at 2.5 m cells).
    declare_samples : consecutive samples the mass must hold with the vehicle within
        ``declare_radius`` of the estimate. Default 20 (~18 s, half a large-meander period): a run of hits far down-flow (the
        plume meandered over the vehicle) peaks the posterior at the vehicle for a few samples,
        the misses that follow dissolve it; at the source the hits go on (Vergassola's search ends
        when the searcher is at the source).
    """

    cell: float = spec(2.5, lo=0.1, hi=100.0, unit="m")
    step: float = spec(2.0, lo=0.0, strict=True, hi=100.0, unit="m")
    margin: float = spec(2.0, lo=0.0, hi=1000.0, unit="m")
    declare_mass: float = spec(0.8, lo=0.0, strict=True, hi=1.0)
    declare_radius: float = spec(3.0, lo=0.0, strict=True, hi=1000.0, unit="m")
    declare_samples: int = spec(20, lo=1, hi=1000000)

    def __post_init__(self):
        super().__post_init__()
        _check_grid(self)


def _check_grid(p) -> None:
    """A posterior grid that fits in memory (at most 250 000 cells)."""
    cells = round((p.x_max - p.x_min) / p.cell) * round((p.y_max - p.y_min) / p.cell)
    if cells > 250_000:
        raise FieldError("cell", f"{p.cell!r} makes {cells} cells over the area; allowed at most 250000", type(p))


def entropy(p: np.ndarray) -> float:
    """Shannon entropy −Σ p ln p (nats) of a normalised distribution (0 ln 0 = 0)."""
    q = p[p > 0.0]
    return float(-np.sum(q * np.log(q)))


class Infotaxis(HomeReports):
    """Infotaxis layer: always active; declares by its own rule, then goes home.

    Attributes
    ----------
    posterior : (ny, nx) P(source in cell), normalised; row iy, column ix.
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
        self._p = np.full(self.nx * self.ny, 1.0 / (self.nx * self.ny))
        self._flow = FlowFilter(p.flow_tau)
        self._t_obs: float | None = None
        self._goal: tuple[float, float] | None = None
        self._stay = False
        self._t_goal = 0.0
        self.n_observations = 0
        self.n_detections = 0
        self._held = 0  # consecutive samples meeting the declaration condition
        self.home = DeclareAndReturn(NAME, NAME, p.home)
        self.phase = "search"

    @property
    def posterior(self) -> np.ndarray:
        return self._p.reshape(self.ny, self.nx)

    def cell_of(self, x: float, y: float) -> int:
        """Flat index of the cell holding (x, y), or −1 outside the grid."""
        p = self.params
        ix = math.floor((x - p.x_min) / self.dx)
        iy = math.floor((y - p.y_min) / self.dy)
        if 0 <= ix < self.nx and 0 <= iy < self.ny:
            return iy * self.nx + ix
        return -1

    def _h(self, x, y) -> np.ndarray:
        return detection_probability(self.params.encounter, x, y, self.cx, self.cy, self._flow.u, self._flow.v,
                                     self.params.sample_period)

    def observe(self, x: float, y: float, detected: bool) -> None:
        """Bayes' rule for one fluorometer sample at (x, y)."""
        h = self._h(x, y)
        post = self._p * (h if detected else 1.0 - h)
        tot = post.sum()
        if tot > 0.0 and math.isfinite(tot):
            self._p = post / tot
        self.n_observations += 1
        self.n_detections += int(detected)

    def _outside(self, x: float, y: float) -> float:
        """How far (x, y) lies outside the area shrunk by the margin, m (0 inside)."""
        p = self.params
        ox = max(p.x_min + p.margin - x, 0.0, x - (p.x_max - p.margin))
        oy = max(p.y_min + p.margin - y, 0.0, y - (p.y_max - p.margin))
        return math.hypot(ox, oy)

    def candidates(self, x: float, y: float) -> list[tuple[float, float]]:
        """The neighbouring points ``step`` away, and staying: those inside the area minus the margin,
        or, for a vehicle a turn has carried outside it, those that bring it back closer."""
        p = self.params
        here = self._outside(x, y)
        out = []
        for ux, uy in _MOVES:
            cx, cy = x + p.step * ux, y + p.step * uy
            if (ux == 0.0 and uy == 0.0) or self._outside(cx, cy) < max(here, 1e-9):
                out.append((cx, cy))
        return out

    def entropy_changes(self, cands: list[tuple[float, float]]) -> np.ndarray:
        """Vergassola's expected entropy change ΔS of each candidate (``kernels.entropy_change``;
        cells holding less than 1e-12 of the posterior are left out)."""
        out = np.empty(len(cands))
        kn.entropy_change(self._p, self.cx, self.cy, np.array([c[0] for c in cands]), np.array([c[1] for c in cands]),
                          np.array([self.cell_of(cx, cy) for cx, cy in cands], dtype=np.int64),
                          *model_constants(self.params.encounter, self._flow.u, self._flow.v,
                                           self.params.sample_period), 1e-12, out)
        return out

    def choose(self, x: float, y: float) -> tuple[float, float]:
        """The candidate with the most negative expected entropy change (ties: the first)."""
        cands = self.candidates(x, y)
        return cands[int(np.argmin(self.entropy_changes(cands)))]

    def concentrated(self) -> tuple[float, float, float, int]:
        """(x, y, mass, cells) of the posterior within ``declare_radius`` of its most likely cell."""
        k = int(np.argmax(self._p))
        near = np.hypot(self.cx - self.cx[k], self.cy - self.cy[k]) <= self.params.declare_radius
        w = self._p[near]
        mass = float(w.sum())
        return (float(np.sum(w * self.cx[near]) / mass), float(np.sum(w * self.cy[near]) / mass), mass,
                int(near.sum()))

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
            x, y, mass, n = self.concentrated()
            here = math.hypot(x - s.x, y - s.y) <= p.declare_radius
            self._held = self._held + 1 if (mass >= p.declare_mass and here) else 0
            if self._held >= p.declare_samples:
                self.home.declare(s.t, x, y, n)
                cmd = self.home.step(s)
                self.phase = self.home.behavior.phase
                return cmd
        # a new decision once the goal is reached, a stay has lasted one step's time, or a move takes
        # 1.5 x its time (a goal behind the vehicle costs a turn; decide again from where it is)
        gone, step_s = s.t - self._t_goal, p.step / p.speed
        if (self._goal is None or (self._stay and gone >= step_s) or gone >= 1.5 * step_s
                or (not self._stay and math.hypot(self._goal[0] - s.x, self._goal[1] - s.y) <= 0.5)):
            self._goal, self._t_goal = self.choose(s.x, s.y), s.t
            self._stay = self._goal == (s.x, s.y)
        if self._stay:
            return Command(NAME, True, s.yaw, 0.0)
        return Command(NAME, True, heading_to(s.x, s.y, *self._goal), p.speed)
