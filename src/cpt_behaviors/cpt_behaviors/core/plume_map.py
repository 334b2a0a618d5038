"""Construct-Plume-Map: hidden-Markov odor-presence and source-likelihood maps (Farrell, Pang & Li,
IEEE T-SMC-B 33(6) 2003), and the behavior that uses them when Reacquire-Plume has failed (Li et
al. Sec. VI: go to the most likely source region instead of reverting to Find-Plume).

Grid: square cells of ``cell`` m from (x_min, y_min); arrays are (ny, nx), row = y, as
nav_msgs/OccupancyGrid stores them (``data[iy * width + ix]``).

Transition (built every update from the *measured* flow, low-pass filtered, the only flow the
vehicle knows — so it is uniform over the grid): odor moves by a separable, banded donor-cell
advection–diffusion operator T = T_y ⊗ T_x. Per axis, over an update of h s with s = u h/Δ cells
and d = K h/Δ² (K = ``spread``), a cell keeps 1 − |s| − 2d of its odor, passes |s| + d down-flow
and d up-flow; sub-stepped so that |s| + 2d ≤ 1 (non-negative weights); odor pushed over the edge
leaves. (Donor-cell adds a numerical spread |s|(1 − |s|)Δ²/(2h) along the flow: part of K.)

Two models, two maps:

* Source likelihood (backward pass). Unknown source cell S, prior uniform. Given S, filaments are
  released as a Poisson process of rate r (``release_rate``) and each moves by the Markov kernel T
  of every update, so the number in cell c at update k is Poisson with mean
  μ_S(c, k) = r Σ_{i ∈ window} h_i [T_k ⋯ T_{i+1} e_S]_c, and odor is present w.p. 1 − exp(−μ).
  A detection at c has probability P_f + (P_d − P_f)(1 − exp(−μ)). Observations are taken as
  conditionally independent given S (Farrell et al.'s assumption; consecutive samples are not, so
  each is weighted by ``evidence_weight`` in the log-likelihood). μ_S(c, k) for *all* S at once is
  the adjoint propagation of e_c towards up-flow through the stored transitions: because T is
  separable, it is r Σ_i h_i f^x_i ⊗ f^y_i with 1-D backward chains f^x_i = T_{x,i+1}^T f^x_{i+1},
  i.e. one small matrix product per update (exact, see test_plume_map).
* Odor presence (forward pass). Per cell a binary hidden state; prediction: present if odor from the
  parent cells arrived (T m) or the source, with the current source posterior w, released into the
  cell (q = 1 − exp(−r h w)): m⁻ = 1 − (1 − T m)(1 − q); observation: Bayes on the vehicle's cell with
  P_d, P_f. Cells are treated as independent (exact when each cell has one parent, e.g. a pure
  shift, or a single cell; test_plume_map).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from .geometry import FlowFilter, heading_to
from .types import Command, DetectionParams, Sensing

__all__ = ["GridInfo", "PlumeMap", "PlumeMapBehavior", "PlumeMapBehaviorParams", "PlumeMapParams", "axis_operator"]

NAME = "plume_map"


@dataclass(frozen=True)
class PlumeMapParams:
    """Parameters of the plume map (m, s, 1/s).

    Attributes
    ----------
    x_min, x_max, y_min, y_max : mapped area (paper: [0, 100] × [−50, 50]); the grid covers it with
        ceil(extent / cell) square cells from (x_min, y_min).
    cell : Δ, m. Default 2.5 (40 × 40 cells over the paper's area): the plume near the source is a few
        metres wide, and at 2 m/s the odor moves 0.08 cell per 0.1 s tick, so one sub-step suffices.
    spread : K, m²/s, effective diffusivity of the odor in the transition (meander the uniform
        measured flow does not capture). Default 1.0: √(2Kt) ≈ 8 m of cross-flow spread after 30 s,
        the paper plume's width 60 m down-flow; donor-cell adds ~1.8 m²/s along the flow.
    release_rate : r, filaments/s released at the source (paper: 10).
    p_detect : P_d, detection probability with odor present in the vehicle's cell. Default 0.1: a
        point fluorometer sampling a 2.5 m cell that holds cm-sized filaments mostly misses them
        (on simulated tracks 0.1 localised the source better than 0.2, see the issue note).
    p_false : P_f, false-alarm probability without odor. Default 0.002 (rare, but never 0 so a
        single stray hit, or a filament the uniform-flow model misplaced, cannot rule a source out).
    window : s of transitions the backward pass looks back (releases older than this are
        ignored). Default 60.0: the odor crosses the 100 m area in 50 s at 2 m/s.
    evidence_weight : exponent of each observation's likelihood (0..1]. Default 0.1: consecutive
        10 Hz samples of a sample-and-hold fluorometer are far from independent; ~1 effective
        observation per second keeps the posterior from collapsing on one flow realisation.
    flow_tau : s, measured-flow low-pass time constant (as the other behaviors). Default 2.0.
    max_dt : s, an update longer than this (a gap in the data) is applied as several. Default 1.0.
    """

    x_min: float = 0.0
    x_max: float = 100.0
    y_min: float = -50.0
    y_max: float = 50.0
    cell: float = 2.5
    spread: float = 1.0
    release_rate: float = 10.0
    p_detect: float = 0.1
    p_false: float = 0.002
    window: float = 60.0
    evidence_weight: float = 0.1
    flow_tau: float = 2.0
    max_dt: float = 1.0

    def __post_init__(self):
        if not (self.x_max > self.x_min and self.y_max > self.y_min and self.cell > 0.0):
            raise ValueError(f"plume_map: need x_max > x_min, y_max > y_min and cell > 0, got {self}")
        if not (0.0 <= self.p_false < self.p_detect <= 1.0):
            raise ValueError(f"plume_map: need 0 <= p_false < p_detect <= 1, got {self.p_false}, {self.p_detect}")
        if not (0.0 < self.evidence_weight <= 1.0):
            raise ValueError(f"plume_map.evidence_weight must be in (0, 1], got {self.evidence_weight}")
        if self.spread < 0.0 or self.release_rate < 0.0 or self.window <= 0.0 or self.max_dt <= 0.0:
            raise ValueError("plume_map: spread, release_rate >= 0 and window, max_dt > 0 required")


class GridInfo(NamedTuple):
    """Grid geometry for nav_msgs/OccupancyGrid: origin (m, map frame; cell (0, 0)'s corner),
    resolution (m/cell), width (cells along x) and height (cells along y)."""

    origin_x: float
    origin_y: float
    resolution: float
    width: int
    height: int


def axis_operator(velocity: float, spread: float, h: float, cell: float) -> tuple[int, float, float, float]:
    """1-D transition for h s: (sub-steps n, w_minus, w_stay, w_plus) of each sub-step (push form:
    a cell sends w_plus to i+1, w_minus to i−1, keeps w_stay)."""
    s = velocity * h / cell
    d = spread * h / cell**2
    n = max(1, math.ceil(abs(s) + 2.0 * d - 1e-12))
    s, d = s / n, d / n
    wp = max(s, 0.0) + d
    wm = max(-s, 0.0) + d
    return n, wm, 1.0 - wp - wm, wp


def _push(a: np.ndarray, op: tuple[int, float, float, float], axis: int) -> np.ndarray:
    """T a along ``axis`` (forward, mass moves; what leaves the grid is lost)."""
    n, wm, w0, wp = op
    for _ in range(n):
        out = w0 * a
        if axis == 1:
            out[:, 1:] += wp * a[:, :-1]
            out[:, :-1] += wm * a[:, 1:]
        else:
            out[1:, :] += wp * a[:-1, :]
            out[:-1, :] += wm * a[1:, :]
        a = out
    return a


@njit(cache=True)
def _backward_chains(c: int, size: int, ops: np.ndarray, out: np.ndarray) -> None:
    """Rows i of ``out`` (L × size): f_0 = e_c, f_{i+1} = T_i^T f_i with T_i from ``ops[i]`` =
    (n, w_minus, w_stay, w_plus), newest first (the adjoint, up-flow propagation of one cell)."""
    f = np.zeros(size)
    g = np.zeros(size)
    f[c] = 1.0
    for i in range(ops.shape[0]):
        for j in range(size):
            out[i, j] = f[j]
        n = int(ops[i, 0])
        wm, w0, wp = ops[i, 1], ops[i, 2], ops[i, 3]
        for _ in range(n):
            # (T^T f)_j = w0 f_j + wp f_{j+1} + wm f_{j-1}
            for j in range(size):
                v = w0 * f[j]
                if j + 1 < size:
                    v += wp * f[j + 1]
                if j > 0:
                    v += wm * f[j - 1]
                g[j] = v
            for j in range(size):
                f[j] = g[j]


class PlumeMap:
    """HMM plume map: ``update`` once per control tick; maps as (ny, nx) arrays.

    Parameters
    ----------
    params : PlumeMapParams
    prior : optional (ny, nx) prior of the source cell (default uniform); normalised here.

    Attributes
    ----------
    presence : P(odor present in cell | observations), (ny, nx).
    source : P(source in cell | observations), (ny, nx), sums to 1.
    n_detections, n_updates : counts.
    """

    def __init__(self, params: PlumeMapParams | None = None, prior: np.ndarray | None = None) -> None:
        self.params = p = params or PlumeMapParams()
        self.nx = max(1, math.ceil((p.x_max - p.x_min) / p.cell - 1e-9))
        self.ny = max(1, math.ceil((p.y_max - p.y_min) / p.cell - 1e-9))
        if prior is None:
            prior = np.ones((self.ny, self.nx))
        prior = np.asarray(prior, dtype=float)
        if prior.shape != (self.ny, self.nx) or np.any(prior < 0.0) or not prior.sum() > 0.0:
            raise ValueError(f"prior must be a non-negative ({self.ny}, {self.nx}) array with a positive sum")
        with np.errstate(divide="ignore"):
            self._log_prior = np.log(prior / prior.sum())
        self._flow = FlowFilter(p.flow_tau)
        self.reset()

    def reset(self) -> None:
        self._flow.reset()
        self.presence = np.zeros((self.ny, self.nx))
        self._loglik = np.zeros((self.ny, self.nx))
        self.source = np.exp(self._log_prior)
        # transition history, chronological rows [start, end): h, then (n, w−, w0, w+) for x and y
        self._hist = np.zeros((256, 9))
        self._start = self._end = 0
        self._hist_s = 0.0
        self._t: float | None = None
        self.n_updates = 0
        self.n_detections = 0

    # -- geometry ---------------------------------------------------------------------------------
    @property
    def grid_info(self) -> GridInfo:
        p = self.params
        return GridInfo(p.x_min, p.y_min, p.cell, self.nx, self.ny)

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        """(iy, ix) of the cell holding (x, y), or None outside the grid."""
        p = self.params
        ix = math.floor((x - p.x_min) / p.cell)
        iy = math.floor((y - p.y_min) / p.cell)
        if 0 <= ix < self.nx and 0 <= iy < self.ny:
            return iy, ix
        return None

    def cell_center(self, iy: int, ix: int) -> tuple[float, float]:
        p = self.params
        return p.x_min + (ix + 0.5) * p.cell, p.y_min + (iy + 0.5) * p.cell

    # -- the HMM ----------------------------------------------------------------------------------
    def update(self, s: Sensing, detected: bool) -> None:
        """One tick: transition by the filtered measured flow since the last update, then the
        binary observation (detection / non-detection) at the vehicle's cell."""
        p = self.params
        u, v = self._flow.update(s.t, s.flow_u, s.flow_v)
        h = 0.0 if self._t is None else s.t - self._t
        if self._t is not None and h <= 0.0:
            return  # the same tick twice, or time went backwards: nothing new
        self._t = s.t
        if not (math.isfinite(u) and math.isfinite(v)):
            u = v = 0.0  # no flow measured yet: odor only spreads
        n_sub = max(1, math.ceil(h / p.max_dt - 1e-12))
        for _ in range(n_sub):
            self._transition(h / n_sub, u, v)
        self.n_updates += 1
        cell = self.cell_of(s.x, s.y)
        if cell is None:
            return
        self.n_detections += int(bool(detected))
        self._observe_presence(cell, bool(detected))
        self._observe_source(cell, bool(detected))

    def _transition(self, h: float, u: float, v: float) -> None:
        p = self.params
        opx = axis_operator(u, p.spread, h, p.cell)
        opy = axis_operator(v, p.spread, h, p.cell)
        self._append(h, opx, opy)
        moved = _push(_push(self.presence, opx, 1), opy, 0)
        q = -np.expm1(-p.release_rate * h * self.source)
        self.presence = 1.0 - (1.0 - np.minimum(moved, 1.0)) * (1.0 - q)

    def _append(self, h: float, opx: tuple, opy: tuple) -> None:
        if self._end == self._hist.shape[0]:  # compact (amortised O(1)), grow if the window needs it
            n = self._end - self._start
            buf = self._hist if n < self._hist.shape[0] // 2 else np.zeros((2 * self._hist.shape[0], 9))
            buf[:n] = self._hist[self._start:self._end]
            self._hist, self._start, self._end = buf, 0, n
        self._hist[self._end] = (h, *opx, *opy)
        self._end += 1
        self._hist_s += h
        while self._end - self._start > 1 and self._hist_s - self._hist[self._start, 0] >= self.params.window - 1e-9:
            self._hist_s -= self._hist[self._start, 0]
            self._start += 1

    def _observe_presence(self, cell: tuple[int, int], z: bool) -> None:
        p = self.params
        m = self.presence[cell]
        a, b = (p.p_detect, p.p_false) if z else (1.0 - p.p_detect, 1.0 - p.p_false)
        den = a * m + b * (1.0 - m)
        self.presence[cell] = a * m / den if den > 0.0 else m

    def expected_filaments(self, cell: tuple[int, int]) -> np.ndarray:
        """μ_S(cell, now) for every source cell S, (ny, nx): the backward (adjoint) pass."""
        p = self.params
        iy, ix = cell
        hist = np.ascontiguousarray(self._hist[self._start:self._end][::-1])  # newest first
        L = hist.shape[0]
        if L == 0:
            return np.zeros((self.ny, self.nx))
        hs = hist[:, 0]
        ox = np.ascontiguousarray(hist[:, 1:5])
        oy = np.ascontiguousarray(hist[:, 5:9])
        fx = np.empty((L, self.nx))
        fy = np.empty((L, self.ny))
        _backward_chains(ix, self.nx, ox, fx)
        _backward_chains(iy, self.ny, oy, fy)
        # Emission i (after transition i) is moved by the transitions newer than i: row i of the chains.
        return p.release_rate * (fy.T * hs) @ fx

    def _observe_source(self, cell: tuple[int, int], z: bool) -> None:
        p = self.params
        mu = self.expected_filaments(cell)
        p1 = p.p_false + (p.p_detect - p.p_false) * (-np.expm1(-mu))
        self._loglik += p.evidence_weight * np.log(p1 if z else 1.0 - p1)
        lp = self._log_prior + self._loglik
        w = np.exp(lp - lp.max())
        self.source = w / w.sum()

    # -- outputs ----------------------------------------------------------------------------------
    def most_likely_source(self) -> tuple[float, float, float]:
        """(x, y, probability): centre of the most probable source cell (m) and its probability."""
        k = int(np.argmax(self.source))
        iy, ix = divmod(k, self.nx)
        x, y = self.cell_center(iy, ix)
        return x, y, float(self.source[iy, ix])

    def source_mass_within(self, x: float, y: float, radius: float) -> float:
        """Posterior probability that the source lies within ``radius`` m of (x, y)."""
        xs = self.params.x_min + (np.arange(self.nx) + 0.5) * self.params.cell
        ys = self.params.y_min + (np.arange(self.ny) + 0.5) * self.params.cell
        near = (xs[None, :] - x) ** 2 + (ys[:, None] - y) ** 2 <= radius**2
        return float(self.source[near].sum())

    @staticmethod
    def occupancy(values: np.ndarray, relative: bool = False) -> np.ndarray:
        """int8 0..100 per cell for nav_msgs/OccupancyGrid (row-major, x fastest): probability × 100,
        or × 100 / max if ``relative`` (the source map, whose cells are individually small)."""
        v = np.asarray(values, dtype=float)
        if relative:
            top = v.max()
            v = v / top if top > 0.0 else v
        return np.clip(np.rint(100.0 * v), 0, 100).astype(np.int8)


@dataclass(frozen=True)
class PlumeMapBehaviorParams:
    """Parameters of the Construct-Plume-Map behavior.

    Attributes
    ----------
    map : the plume map.
    detection : threshold and λ (as Maintain-/Reacquire-Plume).
    reacquire_max_duration : s, Reacquire-Plume's ``max_duration``: it has failed once contact has
        been lost for λ + this. Default 60.0 (its default).
    max_duration : s, the map-guided move is abandoned this long after it started; then Find-Plume
        resumes. Default 90.0: the farthest cell of the 100 m area is ~140 m away, 70 s at 2 m/s.
    min_probability : the move starts only if the source posterior within ``goal_radius`` of the
        most likely cell holds at least this. Default 0.05 (uniform over 1600 cells would give
        ~0.01 in a 5 m disc: the map must have learnt something).
    goal_radius : m. Default 5.0.
    speed : m/s. Default 2.0 (tracing speed, so the map keeps sensing on the way).
    """

    map: PlumeMapParams = field(default_factory=PlumeMapParams)
    detection: DetectionParams = field(default_factory=DetectionParams)
    reacquire_max_duration: float = 60.0
    max_duration: float = 90.0
    min_probability: float = 0.05
    goal_radius: float = 5.0
    speed: float = 2.0


class PlumeMapBehavior:
    """Construct-Plume-Map: updates the map every tick; active after Reacquire-Plume has failed
    (t − T_last > λ + reacquire_max_duration) for up to ``max_duration``, steering to the most
    likely source cell. A new detection ends it (Maintain-Plume takes over).

    Attributes
    ----------
    map : the PlumeMap. phase : "idle", "guide" or "done" (time bound reached for this loss).
    goal : (x, y, p) of the current target, or None.
    """

    def __init__(self, params: PlumeMapBehaviorParams | None = None, prior: np.ndarray | None = None) -> None:
        self.params = params or PlumeMapBehaviorParams()
        self.map = PlumeMap(self.params.map, prior)
        self.reset()

    def reset(self) -> None:
        self.map.reset()
        self.t_last: float | None = None
        self.phase = "idle"
        self.goal: tuple[float, float, float] | None = None

    def step(self, s: Sensing) -> Command:
        p = self.params
        hit = p.detection.detect(s.concentration)
        self.map.update(s, hit)
        if hit:
            self.t_last = s.t
            self.phase = "idle"
            return Command(NAME, False)
        if self.t_last is None:
            return Command(NAME, False)
        t_fail = self.t_last + p.detection.lambda_s + p.reacquire_max_duration
        if s.t <= t_fail or s.t > t_fail + p.max_duration:
            self.phase = "idle" if s.t <= t_fail else "done"
            self.goal = None
            return Command(NAME, False)
        x, y, prob = self.map.most_likely_source()
        if self.map.source_mass_within(x, y, p.goal_radius) < p.min_probability:
            self.phase = "idle"
            return Command(NAME, False)
        self.goal = (x, y, prob)
        self.phase = "guide"
        return Command(NAME, True, heading_to(s.x, s.y, x, y), p.speed)
