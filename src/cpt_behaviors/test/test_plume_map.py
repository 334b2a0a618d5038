"""Construct-Plume-Map: the HMM against brute-force Bayes on hand-built grids, the compiled update
against a dense numpy formulation of the same model tick by tick, its concentration near the true
source on a simulated detection history, a tick that allocates nothing, and the behavior's switching."""

import itertools
import math

import numpy as np
import pytest

from cpt_behaviors.core.geometry import FlowFilter
from cpt_behaviors.core.plume_map import (
    PlumeMap,
    PlumeMapBehavior,
    PlumeMapBehaviorParams,
    PlumeMapParams,
    axis_operator,
)
from cpt_behaviors.core.types import DetectionParams, Sensing


def _dense_axis(op, size):
    """The 1-D push operator as a dense matrix (column j: where cell j's odor goes)."""
    n, wm, w0, wp = op
    a = np.diag(np.full(size, w0)) + np.diag(np.full(size - 1, wp), -1) + np.diag(np.full(size - 1, wm), 1)
    return np.linalg.matrix_power(a, n)


def test_axis_operator_weights_are_a_probability_split():
    for u, k, h in [(2.0, 1.0, 0.1), (-7.0, 0.0, 1.0), (0.3, 5.0, 0.5), (0.0, 0.0, 0.1)]:
        n, wm, w0, wp = axis_operator(u, k, h, 2.5)
        assert min(wm, w0, wp) >= 0.0 and wm + w0 + wp == pytest.approx(1.0)
        # mean displacement u·h and variance ≥ 2·K·h, cells²
        m = _dense_axis((n, wm, w0, wp), 61)[:, 30]
        c = np.arange(61) - 30
        assert m @ c == pytest.approx(u * h / 2.5, abs=1e-12)
        assert m @ c**2 - (m @ c) ** 2 >= 2 * k * h / 2.5**2 - 1e-12


def test_source_posterior_matches_brute_force_bayes_on_a_small_2d_grid():
    rng = np.random.default_rng(5)
    p = PlumeMapParams(x_min=0.0, x_max=5.0, y_min=0.0, y_max=4.0, cell=1.0, spread=0.2, release_rate=2.0,
                       p_detect=0.6, p_false=0.05, window=1e9, evidence_weight=1.0, flow_tau=0.0, max_dt=10.0,
                       evidence_period=0.0)
    pm = PlumeMap(p)
    nx, ny = pm.nx, pm.ny
    assert (nx, ny) == (5, 4)
    steps = []
    t = 0.0
    for _ in range(25):
        t += rng.uniform(0.2, 0.8)
        u, v = rng.normal(0.8, 0.6), rng.normal(0.0, 0.6)
        x, y = rng.uniform(0, 5), rng.uniform(0, 4)
        z = bool(rng.random() < 0.4)
        steps.append((t, u, v, x, y, z))
        pm.update(Sensing(t, x, y, 0.0, u, v, 0.0), z)
    # Brute force: for every source hypothesis S, run the Poisson-intensity forward model with dense
    # Kronecker transitions and multiply the observation likelihoods (exact Bayes over S).
    logpost = np.zeros(nx * ny)
    t_prev = None
    for S in range(nx * ny):
        lam = np.zeros(nx * ny)
        ll = 0.0
        t_prev = None
        for t, u, v, x, y, z in steps:
            h = 0.0 if t_prev is None else t - t_prev
            t_prev = t
            T = np.kron(_dense_axis(axis_operator(v, p.spread, h, 1.0), ny), _dense_axis(axis_operator(u, p.spread, h, 1.0), nx))
            lam = T @ lam
            lam[S] += p.release_rate * h
            c = int(y) * nx + int(x)
            p1 = p.p_false + (p.p_detect - p.p_false) * (1.0 - math.exp(-lam[c]))
            ll += math.log(p1 if z else 1.0 - p1)
        logpost[S] = ll
    post = np.exp(logpost - logpost.max())
    post /= post.sum()
    np.testing.assert_allclose(pm.source.ravel(), post, atol=1e-9, rtol=0)
    x, y, prob = pm.most_likely_source()
    k = int(np.argmax(post))
    assert (x, y) == (k % nx + 0.5, k // nx + 0.5) and prob == pytest.approx(post[k], abs=1e-9)


def test_presence_forward_pass_matches_joint_hmm_enumeration_on_a_1d_shift_chain():
    # 4 cells in a row, flow of exactly one cell per update (each cell has one parent: the
    # per-cell filter is exact), source known to be in cell 0 (one-hot prior).
    p = PlumeMapParams(x_min=0.0, x_max=4.0, y_min=0.0, y_max=1.0, cell=1.0, spread=0.0, release_rate=0.7,
                       p_detect=0.7, p_false=0.1, window=1e9, evidence_weight=1.0, flow_tau=0.0)
    prior = np.array([[1.0, 0.0, 0.0, 0.0]])
    pm = PlumeMap(p, prior)
    h, n = 0.5, 4
    obs = [(0.5, True), (1.5, False), (2.5, True), (0.5, False), (3.5, True), (1.5, True), (2.5, False),
           (0.5, True), (3.5, False), (2.5, True)]
    states = np.array(list(itertools.product((0, 1), repeat=n)))  # joint hidden states
    q0 = 1.0 - math.exp(-p.release_rate * h)
    trans = np.zeros((len(states), len(states)))  # trans[new, old]
    for a, old in enumerate(states):
        for b, new in enumerate(states):
            if np.any(new[1:] != old[:-1]):
                continue  # cells 1..3 copy their up-flow parent
            trans[b, a] = q0 if new[0] else 1.0 - q0  # cell 0: the source's release
    alpha = np.zeros(len(states))
    alpha[0] = 1.0  # no odor anywhere at t = 0
    for k, (x, z) in enumerate(obs):
        if k > 0:
            alpha = trans @ alpha
        c = int(x)
        lik = np.where(states[:, c] == 1, p.p_detect if z else 1 - p.p_detect, p.p_false if z else 1 - p.p_false)
        alpha = alpha * lik
        alpha /= alpha.sum()
        pm.update(Sensing(k * h, x, 0.5, 0.0, 1.0 / h, 0.0, 0.0), z)
        np.testing.assert_allclose(pm.presence[0], alpha @ states, atol=1e-9, rtol=0)


def test_single_cell_presence_is_the_two_state_hmm():
    p = PlumeMapParams(x_min=0.0, x_max=2.0, y_min=0.0, y_max=2.0, cell=2.0, spread=0.5, release_rate=0.3,
                       p_detect=0.8, p_false=0.02, flow_tau=0.0, evidence_weight=1.0)
    pm = PlumeMap(p)
    # odor the cell keeps over both axes (0.4 m/s along x, none along y; the rest leaves the grid)
    stay = _dense_axis(axis_operator(0.4, 0.5, 0.1, 2.0), 1)[0, 0] * _dense_axis(axis_operator(0.0, 0.5, 0.1, 2.0), 1)[0, 0]
    q = 1.0 - math.exp(-0.3 * 0.1)
    A = np.array([[1 - q, (1 - stay) * (1 - q)], [q, 1 - (1 - stay) * (1 - q)]])  # [new, old], states (0, 1)
    alpha = np.array([1.0, 0.0])
    zs = [False, True, True, False, False, True, False, False, False, True]
    for k, z in enumerate(zs):
        if k:
            alpha = A @ alpha
        alpha = alpha * (np.array([0.02, 0.8]) if z else np.array([0.98, 0.2]))
        alpha /= alpha.sum()
        pm.update(Sensing(0.1 * k, 1.0, 1.0, 0.0, 0.4, 0.0, 0.0), z)
        assert pm.presence[0, 0] == pytest.approx(alpha[1], abs=1e-12)


class _DenseReference:
    """The map's update written with dense matrices, one numpy operation at a time: the transitions
    as (n × n) matrices (``_dense_axis``), the backward pass as dense mat-vec chains summed as outer
    products, the posterior normalised by numpy. Slow, and independent of the kernels' loops."""

    def __init__(self, p: PlumeMapParams):
        self.p = p
        self.nx = math.ceil((p.x_max - p.x_min) / p.cell - 1e-9)
        self.ny = math.ceil((p.y_max - p.y_min) / p.cell - 1e-9)
        self.log_prior = np.full((self.ny, self.nx), -math.log(self.nx * self.ny))
        self.flow = FlowFilter(p.flow_tau)
        self.presence = np.zeros((self.ny, self.nx))
        self.loglik = np.zeros((self.ny, self.nx))
        self.source = np.exp(self.log_prior)
        self.hist = []  # (h, Tx, Ty), chronological
        self.hist_s = 0.0
        self.t = None
        self.max_steps = (0, 0)  # most sub-steps: of an update (gaps), of an axis operator (strong flow)
        self.pending = None  # [cell, misses, s]: misses not scored yet (evidence_period)

    def update(self, s, z):
        p = self.p
        u, v = self.flow.update(s.t, s.flow_u, s.flow_v)
        h = 0.0 if self.t is None else s.t - self.t
        if self.t is not None and h <= 0.0:
            return
        self.t = s.t
        if not (math.isfinite(u) and math.isfinite(v)):
            u = v = 0.0
        n_sub = max(1, math.ceil(h / p.max_dt - 1e-12))
        for _ in range(n_sub):
            hs = h / n_sub
            self.max_steps = (max(self.max_steps[0], n_sub), max(self.max_steps[1], axis_operator(u, p.spread, hs, p.cell)[0]))
            tx = _dense_axis(axis_operator(u, p.spread, hs, p.cell), self.nx)
            ty = _dense_axis(axis_operator(v, p.spread, hs, p.cell), self.ny)
            self.hist.append((hs, tx, ty))
            self.hist_s += hs
            while len(self.hist) > 1 and self.hist_s - self.hist[0][0] >= p.window - 1e-9:
                self.hist_s -= self.hist.pop(0)[0]
            moved = ty @ self.presence @ tx.T
            q = -np.expm1(-p.release_rate * hs * self.source)
            self.presence = 1.0 - (1.0 - np.minimum(moved, 1.0)) * (1.0 - q)
        ix, iy = math.floor((s.x - p.x_min) / p.cell), math.floor((s.y - p.y_min) / p.cell)
        inside = 0 <= ix < self.nx and 0 <= iy < self.ny
        if self.pending and self.pending[0] != (iy, ix):
            self.score(*self.pending[0], 0, self.pending[1])
        if not inside:
            return
        m = self.presence[iy, ix]
        a, b = (p.p_detect, p.p_false) if z else (1.0 - p.p_detect, 1.0 - p.p_false)
        self.presence[iy, ix] = a * m / (a * m + b * (1.0 - m))
        if not self.pending:
            self.pending = [(iy, ix), 0, 0.0]
        if z:
            self.score(iy, ix, 1, self.pending[1])
            return
        self.pending[1] += 1
        self.pending[2] += h
        if self.pending[2] >= p.evidence_period - 1e-9:
            self.score(iy, ix, 0, self.pending[1])

    def score(self, iy, ix, n_det, n_miss):
        """The misses and detections seen in cell (iy, ix), every one with the μ of now."""
        p = self.p
        self.pending = None
        mu = np.zeros((self.ny, self.nx))
        fx, fy = np.eye(self.nx)[ix], np.eye(self.ny)[iy]
        for hs, tx, ty in reversed(self.hist):  # newest first: emission i moved by the newer transitions
            mu += p.release_rate * hs * np.outer(fy, fx)
            fx, fy = tx.T @ fx, ty.T @ fy
        p1 = p.p_false + (p.p_detect - p.p_false) * (1.0 - np.exp(-mu))
        self.loglik += p.evidence_weight * (n_det * np.log(p1) + n_miss * np.log(1.0 - p1))
        lp = self.log_prior + self.loglik
        w = np.exp(lp - lp.max())
        self.source = w / w.sum()


def _random_history(seed, n, area=(0.0, 30.0, -10.0, 10.0)):
    """Seeded ticks with gaps (several sub-steps), strong flow (several operator sub-steps), flow
    reversals, a slack current, detections and positions outside the grid."""
    rng = np.random.default_rng(seed)
    t = 0.0
    for k in range(n):
        t += 0.1 if k % 7 else rng.choice([0.1, 0.35, 2.3])
        u = rng.normal(2.0, 0.5) if k < n // 2 else rng.normal(-6.0, 1.0)
        v = rng.normal(0.0, 0.8) if k % 11 else math.nan
        x, y = rng.uniform(area[0] - 3, area[1] + 3), rng.uniform(area[2] - 3, area[3] + 3)
        yield Sensing(t, x, y, 0.0, u, v, 0.0), bool(rng.random() < 0.15)


@pytest.mark.parametrize("period", [0.0, 1.0], ids=["exact", "evidence_period"])
@pytest.mark.parametrize("history", ["random", "simulated"])
def test_compiled_update_equals_the_dense_formulation_tick_by_tick(history, period):
    if history == "random":
        p = PlumeMapParams(x_min=0.0, x_max=30.0, y_min=-10.0, y_max=10.0, cell=2.0, window=8.0, max_dt=1.0,
                           evidence_period=period)
        ticks = list(_random_history(3, 400))
    else:  # the defaults (40 x 40 cells, 600 transitions) on a simulated mission's first 80 s
        p = PlumeMapParams(evidence_period=period)
        ticks = list(itertools.islice(_lawnmower_history(seed=1), 800))
    pm, ref = PlumeMap(p), _DenseReference(p)
    worst_presence = worst_source = 0.0
    for k, (s, z) in enumerate(ticks):
        pm.update(s, z)
        ref.update(s, z)
        if k % 5 == 0 or k == len(ticks) - 1:
            worst_presence = max(worst_presence, float(np.abs(pm.presence - ref.presence).max()))
            worst_source = max(worst_source, float(np.abs(pm.source - ref.source).max()))
    assert pm.window_transitions == len(ref.hist)
    if history == "random":
        assert min(ref.max_steps) > 1  # both kinds of sub-steps were exercised
    assert pm.n_detections > 5
    # the fused compiled pass (series for tiny arguments, libm otherwise) is today's numpy formulation
    assert worst_presence < 1e-12 and worst_source < 1e-12, (worst_presence, worst_source)
    cell = pm.cell_of(12.0, 1.0)
    np.testing.assert_allclose(pm.expected_filaments(cell), _dense_mu(ref, cell), rtol=1e-9, atol=1e-12)


def _dense_mu(ref, cell):
    iy, ix = cell
    mu = np.zeros((ref.ny, ref.nx))
    fx, fy = np.eye(ref.nx)[ix], np.eye(ref.ny)[iy]
    for hs, tx, ty in reversed(ref.hist):
        mu += ref.p.release_rate * hs * np.outer(fy, fx)
        fx, fy = tx.T @ fx, ty.T @ fy
    return mu


def _lawnmower_history(seed, legs=(70.0, 55.0, 40.0, 30.0, 25.0), half_width=25.0):
    """A seeded simulated mission (cpt_sim World, paper scenario) with a scripted vehicle: cross-flow
    legs at the given x, closing in on the source; yields (Sensing, detected) per 0.1 s tick."""
    from cpt_sim.core.params import WorldParams
    from cpt_sim.core.world import World

    w = World(WorldParams(spin_up_s=60.0), np.random.default_rng(seed))
    w.spin_up()
    way = []
    for i, x in enumerate(legs):
        ys = (-half_width, half_width) if i % 2 == 0 else (half_width, -half_width)
        way += [(x, ys[0]), (x, ys[1])]
    det = DetectionParams()
    for gx, gy in way:
        while True:
            r = w.readings()
            v = w.vehicle_state()
            if math.hypot(gx - v.x, gy - v.y) < 1.5:
                break
            w.set_command(math.atan2(gy - v.y, gx - v.x), 2.0)
            yield Sensing(r.t, r.x, r.y, r.yaw, r.flow_u, r.flow_v, r.concentration), det.detect(r.concentration)
            w.advance(0.1)


def test_source_map_concentrates_near_the_true_source_after_a_seeded_simulated_history():
    pm = PlumeMap(PlumeMapParams())
    for s, hit in _lawnmower_history(seed=1):
        pm.update(s, hit)
    assert pm.n_detections > 20
    x, y, _ = pm.most_likely_source()
    assert math.hypot(x - 20.0, y) < 8.0  # true source (20, 0), unknown to the map
    assert pm.source_mass_within(20.0, 0.0, 10.0) > 0.5  # vs 0.03 under the uniform prior
    # the odor-presence map is high where the plume was crossed, low up-flow of the source
    assert pm.presence[pm.cell_of(25.0, 0.0)] > pm.presence[pm.cell_of(5.0, 0.0)]


def test_grid_geometry_and_occupancy_export():
    pm = PlumeMap(PlumeMapParams(cell=2.5))
    g = pm.grid_info
    assert g == (0.0, -50.0, 2.5, 40, 40)
    assert pm.cell_of(0.1, -49.9) == (0, 0) and pm.cell_of(99.9, 49.9) == (39, 39) and pm.cell_of(-1, 0) is None
    assert pm.cell_center(0, 0) == (1.25, -48.75)
    occ = PlumeMap.occupancy(pm.source, relative=True)
    assert occ.dtype == np.int8 and occ.shape == (40, 40) and occ.max() == 100
    assert PlumeMap.occupancy(np.array([[0.0, 0.504, 1.2]])).tolist() == [[0, 50, 100]]


def _behavior():
    bp = PlumeMapBehaviorParams(detection=DetectionParams(threshold=1.0, lambda_s=2.0), reacquire_max_duration=60.0,
                                max_duration=30.0, min_probability=0.0)
    return PlumeMapBehavior(bp)


def test_behavior_is_inactive_until_reacquire_has_failed_then_steers_to_the_most_likely_source():
    b = _behavior()
    s = lambda t, c=0.0, x=60.0, y=-10.0: Sensing(t, x, y, 0.0, 2.0, 0.0, c)  # noqa: E731
    assert not b.step(s(0.0)).active  # no detection yet: nothing to go back to
    for k in range(1, 20):
        assert not b.step(s(0.1 * k, c=10.0 if k % 3 == 0 else 0.0, x=30.0 + 0.2 * k, y=0.0)).active
    t_last = 1.8
    t = 2.0
    while t <= t_last + 62.0:  # λ + Reacquire's max_duration: still Reacquire's turn
        assert not b.step(s(t)).active
        t = round(t + 0.1, 10)
    cmd = b.step(s(t))
    assert cmd.active and cmd.behavior == "plume_map" and b.phase == "guide"
    gx, gy, _ = b.map.most_likely_source()
    assert cmd.heading == pytest.approx(math.atan2(gy + 10.0, gx - 60.0))
    while t <= t_last + 62.0 + 30.0:
        t = round(t + 0.1, 10)
        last = b.step(s(t))
    assert not last.active and b.phase == "done"  # time bound: Find-Plume resumes


def test_behavior_yields_to_a_new_detection():
    b = _behavior()
    b.step(Sensing(0.0, 30.0, 0.0, 0.0, 2.0, 0.0, 10.0))
    assert b.step(Sensing(70.0, 60.0, 0.0, 0.0, 2.0, 0.0, 0.0)).active
    assert not b.step(Sensing(70.1, 60.0, 0.0, 0.0, 2.0, 0.0, 10.0)).active
    assert not b.step(Sensing(70.2, 60.0, 0.0, 0.0, 2.0, 0.0, 0.0)).active  # a fresh loss of contact


def test_behavior_waits_for_a_confident_map():
    b = PlumeMapBehavior(PlumeMapBehaviorParams(min_probability=0.99))
    b.step(Sensing(0.0, 30.0, 0.0, 0.0, 2.0, 0.0, 10.0))
    assert not b.step(Sensing(70.0, 60.0, 0.0, 0.0, 2.0, 0.0, 0.0)).active


def test_a_map_runs_every_blas_of_its_process_on_one_thread():
    """numba's np.dot (scipy's OpenBLAS) and numpy's own: one thread each once a map exists, so a
    tick's small product never waits for a second, busy core (``one_blas_thread``)."""
    import json
    import subprocess
    import sys

    code = ("import json, threadpoolctl; from cpt_behaviors.core.plume_map import PlumeMap; PlumeMap(); "
            "print(json.dumps([(i['filepath'], i['num_threads']) for i in threadpoolctl.threadpool_info() "
            "if i['user_api'] == 'blas']))")
    pools = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                      check=True).stdout)
    assert any("scipy" in path for path, _ in pools) and any("numpy" in path for path, _ in pools), pools
    assert all(n == 1 for _, n in pools), pools


def test_a_maps_first_tick_compiles_every_kernel_of_an_update_so_no_later_tick_compiles():
    # misses are scored once per evidence_period: the first scoring would compile mid-mission (on a
    # fresh clone 5.7 s at tick 10, stalling a node); a new process must have them all after tick 0
    import subprocess
    import sys

    code = ("from cpt_behaviors.core import plume_map_kernels as kn\n"
            "from cpt_behaviors.core.plume_map import PlumeMap\n"
            "from cpt_behaviors.core.types import Sensing\n"
            "pm = PlumeMap()\n"
            "before = [f.__name__ for f in (kn.score, kn.presence_release, kn.transition_and_observe) if f.signatures]\n"
            "pm.update(Sensing(0.0, 50.0, 0.0, 0.0, 2.0, 0.0, 0.0), False)\n"
            "after = [f.__name__ for f in (kn.score, kn.presence_release, kn.transition_and_observe) if f.signatures]\n"
            "print(before, after, pm.n_scorings)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True).stdout
    assert out.strip() == "[] ['score', 'presence_release', 'transition_and_observe'] 0", out
