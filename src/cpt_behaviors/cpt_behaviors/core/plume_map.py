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

Cost: a tick is the transition of the presence map; a scoring of the source likelihood adds
2 × (window / h) chain steps, one (ny × L) · (L × nx) matrix product (L = window / h transitions:
600 at the defaults, ~1 M multiply-adds, the largest part) and the per-cell Bayes update, all
compiled (``plume_map_kernels``), with no allocation. Misses are scored once per
``evidence_period`` (and detections at once), so the backward pass runs at the rate the tempered
evidence has (~1 observation per second), not every tick; ``evidence_period: 0`` scores every
tick with its own μ, the exact update (docs/performance.md says what that changes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from cpt_ros.blas import one_blas_thread
from cpt_ros.fields import FieldError, check, spec

from . import plume_map_kernels as kn
from .find_plume import _check_area
from .geometry import FlowFilter, heading_to
from .plume_map_kernels import axis_operator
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
    evidence_period : s of misses in one cell scored together, with the μ of the tick that ends them
        (weight evidence_weight × their count); a detection, a new cell or leaving the grid ends them
        at once. Default 1.0: evidence_weight 0.1 at 10 Hz already counts one observation per second,
        and the backward pass (the tick's cost) then runs at that rate, not every tick. 0: every tick
        is scored with its own μ (the exact update).
    flow_tau : s, measured-flow low-pass time constant (as the other behaviors). Default 2.0.
    max_dt : s, an update longer than this (a gap in the data) is applied as several. Default 1.0.
    """

    x_min: float = spec(0.0, lo=-1e5, hi=1e5, unit="m")
    x_max: float = spec(100.0, lo=-1e5, hi=1e5, unit="m")
    y_min: float = spec(-50.0, lo=-1e5, hi=1e5, unit="m")
    y_max: float = spec(50.0, lo=-1e5, hi=1e5, unit="m")
    cell: float = spec(2.5, lo=0.1, hi=1e4, unit="m")
    spread: float = spec(1.0, lo=0.0, hi=100.0, unit="m^2/s")
    release_rate: float = spec(10.0, lo=0.0, hi=1000.0, unit="1/s")
    p_detect: float = spec(0.1, lo=0.0, hi=1.0, strict=True)
    p_false: float = spec(0.002, lo=0.0, hi=1.0)
    window: float = spec(60.0, lo=0.0, hi=1e9, strict=True, unit="s")
    evidence_weight: float = spec(0.1, lo=0.0, hi=1.0, strict=True)
    evidence_period: float = spec(1.0, lo=0.0, hi=60.0, unit="s")
    flow_tau: float = spec(2.0, lo=0.0, hi=100.0, unit="s")
    max_dt: float = spec(1.0, lo=0.01, hi=1000.0, unit="s")

    def __post_init__(self):
        check(self)
        _check_area(self)
        if not self.p_false < self.p_detect:
            raise FieldError("p_false", f"{self.p_false!r} is not below p_detect ({self.p_detect!r}); "
                                        "allowed p_false < p_detect", type(self))
        nx = max(1, math.ceil((self.x_max - self.x_min) / self.cell - 1e-9))
        ny = max(1, math.ceil((self.y_max - self.y_min) / self.cell - 1e-9))
        if nx * ny > MAX_CELLS:
            raise FieldError("cell", f"{self.cell!r} gives {nx} x {ny} cells over the area; allowed at most "
                                     f"{MAX_CELLS} cells", type(self))


#: cells of the plume map at most (1000 x 1000; each update sweeps every cell several times)
MAX_CELLS = 1_000_000


class GridInfo(NamedTuple):
    """Grid geometry for nav_msgs/OccupancyGrid: origin (m, map frame; cell (0, 0)'s corner),
    resolution (m/cell), width (cells along x) and height (cells along y)."""

    origin_x: float
    origin_y: float
    resolution: float
    width: int
    height: int


_kernels_warm = False  # set once this process has run every kernel of an update


def _warm_kernels() -> None:
    """Compile (or load from numba's cache) every kernel of an update once per process, at a map's
    first tick: misses are scored only once per evidence_period, so the first scoring would
    otherwise compile in the middle of a mission (seconds on a fresh clone: a node stalls, a lockstep
    graph waits). Not when the map is built: a node builds it before its endpoints exist, and a
    cold cache's ~13 s there kept them from matching. A one-cell map, a miss, then a detection."""
    global _kernels_warm
    _kernels_warm = True  # first: the warm-up map's own first tick must not come back here
    warm = PlumeMap(PlumeMapParams(x_min=0.0, x_max=1.0, y_min=0.0, y_max=1.0, cell=1.0, evidence_period=0.0))
    for k, hit in enumerate((False, True)):
        warm.update(Sensing(0.1 * k, 0.5, 0.5, 0.0, 1.0, 0.0, 0.0), hit)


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
        one_blas_thread()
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
        # presence, source log-likelihood, source posterior, log prior: one array the kernel updates
        self._state = np.zeros((4, self.ny, self.nx))
        self._state[2] = np.exp(self._log_prior)
        self._state[3] = self._log_prior
        # transition history, chronological rows [start, end) = _ctr: h, then (n, w−, w0, w+) for x and y
        self._hist = np.zeros((256, 9))
        self._ctr = np.zeros(2, dtype=np.int64)
        self._hsum = np.zeros(1)  # Σ h over the window
        self._work = np.empty((self.ny, self.nx))  # the presence transition's scratch
        self._mu = np.empty((self.ny, self.nx))  # μ_S(c) of the last scoring
        self._em = np.empty((self.ny, self.nx))  # expm1(−r h w) of the posterior, for (_em_key)
        self._em_key: tuple[int, float] | None = None
        self._s1 = np.empty(self.ny * self.nx)  # the scoring's scratch
        self._s2 = np.empty(self.ny * self.nx)
        self._chains(self._hist.shape[0])
        self._post_gen = 0  # scorings so far: the posterior's version
        self._miss_cell: tuple[int, int] | None = None  # misses not scored yet: where, how many, s
        self._n_miss = 0
        self._miss_s = 0.0
        p = self.params
        self._prm = np.array([p.spread, p.cell, p.release_rate, p.p_detect, p.p_false, p.evidence_weight, p.window])
        self._t: float | None = None
        self.n_updates = 0
        self.n_detections = 0

    @property
    def presence(self) -> np.ndarray:
        """P(odor present in cell | observations), (ny, nx) (a view the next update overwrites)."""
        return self._state[0]

    @property
    def source(self) -> np.ndarray:
        """P(source in cell | observations), (ny, nx), sums to 1 (a view the next update overwrites)."""
        return self._state[2]

    @property
    def n_scorings(self) -> int:
        """Updates of the source likelihood so far (every tick with ``evidence_period`` 0)."""
        return self._post_gen

    @property
    def window_transitions(self) -> int:
        """Transitions the backward pass uses now (the window's rows)."""
        return int(self._ctr[1] - self._ctr[0])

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
        binary observation (detection / non-detection) at the vehicle's cell: the presence map at
        once, the source likelihood at ``evidence_period`` (compiled in ``plume_map_kernels``)."""
        if not _kernels_warm:
            _warm_kernels()  # the first tick compiles all of them, not a scoring ~10 ticks in
        p = self.params
        u, v = self._flow.update(s.t, s.flow_u, s.flow_v)
        h = 0.0 if self._t is None else s.t - self._t
        if self._t is not None and h <= 0.0:
            return  # the same tick twice, or time went backwards: nothing new
        self._t = s.t
        if not (math.isfinite(u) and math.isfinite(v)):
            u = v = 0.0  # no flow measured yet: odor only spreads
        n_sub = max(1, math.ceil(h / p.max_dt - 1e-12))
        self._reserve(n_sub)
        self.n_updates += 1
        cell = self.cell_of(s.x, s.y)
        if cell is None:
            iy = ix = -1
        else:
            iy, ix = cell
            self.n_detections += int(bool(detected))
        z = bool(detected)
        # presence: expm1(−r h w) of the source posterior w (recomputed when w or h changed), then the
        # transitions and the observation
        hs = h / n_sub
        if self._em_key != (self._post_gen, hs):
            kn.presence_release(self._state[2], p.release_rate * hs, self._em)
            self._em_key = (self._post_gen, hs)
        kn.transition_and_observe(self._state, self._hist, self._ctr, self._hsum, h, n_sub, u, v, ix, iy, z,
                                  self._prm, self._em, self._work)
        # source: misses wait (evidence_period) in the cell they were seen in; a detection is scored at once
        if self._n_miss and cell != self._miss_cell:
            self._score(self._miss_cell, 0)
        if cell is None:
            return
        self._miss_cell = cell
        if z:
            self._score(cell, 1)
            return
        self._n_miss += 1
        self._miss_s += h
        if self._miss_s >= p.evidence_period - 1e-9:
            self._score(cell, 0)

    def _score(self, cell: tuple[int, int], n_det: int) -> None:
        """Tempered Bayes for the pending misses and ``n_det`` detections in ``cell``, with μ of now."""
        kn.score(self._state, self._hist, self._ctr, cell[1], cell[0], n_det, self._n_miss, self._prm, self._mu,
                 self._fx, self._a, self._f, self._g, self._s1, self._s2)
        self._n_miss, self._miss_s = 0, 0.0
        self._post_gen += 1

    def _chains(self, rows: int) -> None:
        """The backward pass's buffers for up to ``rows`` transitions (sized with the history)."""
        self._fx = np.empty(rows * self.nx)
        self._a = np.empty(rows * self.ny)
        self._f = np.empty(max(self.nx, self.ny) + 2)
        self._g = np.empty(max(self.nx, self.ny) + 2)

    def _reserve(self, n: int) -> None:
        """Room for ``n`` more history rows: compact the window to the front (amortised O(1)), grow if
        it needs more than half the buffer."""
        start, end = int(self._ctr[0]), int(self._ctr[1])
        size = self._hist.shape[0]
        if end + n <= size:
            return
        keep = end - start
        while keep + n > size // 2:
            size *= 2
        buf = self._hist if size == self._hist.shape[0] else np.zeros((size, 9))
        if buf is not self._hist:
            self._chains(size)
        buf[:keep] = self._hist[start:end]
        self._hist = buf
        self._ctr[:] = (0, keep)

    def expected_filaments(self, cell: tuple[int, int]) -> np.ndarray:
        """μ_S(cell, now) for every source cell S, (ny, nx): the backward (adjoint) pass."""
        out = np.empty((self.ny, self.nx))
        kn.expected_filaments(self._hist, int(self._ctr[0]), int(self._ctr[1]), int(cell[1]), int(cell[0]),
                              self.params.release_rate, out, self._fx, self._a, self._f, self._g)
        return out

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
    reacquire_max_duration: float = spec(60.0, lo=0.0, hi=1e6, unit="s")
    max_duration: float = spec(90.0, lo=0.0, hi=1e6, unit="s")
    min_probability: float = spec(0.05, lo=0.0, hi=1.0)
    goal_radius: float = spec(5.0, lo=0.0, hi=1e4, unit="m")
    speed: float = spec(2.0, lo=0.0, hi=20.0, unit="m/s")

    def __post_init__(self):
        for name, cls in (("map", PlumeMapParams), ("detection", DetectionParams)):
            if not isinstance(getattr(self, name), cls):
                raise FieldError(name, f"{type(getattr(self, name)).__name__} is not a {cls.__name__}", type(self))
        check(self)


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
