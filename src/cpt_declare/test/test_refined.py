import math
from dataclasses import dataclass

import numpy as np
import pytest

from cpt_declare.core import DeclareParams, Refined, SizT


@dataclass(frozen=True)
class F:
    t_last: float
    x: float
    y: float
    flow_u: float
    flow_v: float
    t_first: float = math.nan


def _to_map(angle_deg, src, s, c):
    a = math.radians(angle_deg) + math.pi
    up = np.array([math.cos(a), math.sin(a)])
    cr = np.array([-up[1], up[0]])
    return np.asarray(src) + s * up + c * cr


def _seq(angle_deg, src, sc, t0=0.0, dt=10.0, rng=None, contact=None):
    """LCDPs at (s up-flow, c cross-flow) offsets from src, flow 2 m/s towards angle_deg (+ noise);
    ``contact``: per-LCDP contact durations T_last − T_first (s), None = unknown."""
    rng = rng or np.random.default_rng(0)
    out = []
    for k, (s, c) in enumerate(sc):
        x, y = _to_map(angle_deg, src, s, c)
        a = math.radians(angle_deg) + rng.normal(0, 0.05)
        t = t0 + k * dt
        tf = math.nan if contact is None else t - contact[k]
        out.append(F(t, x, y, 2 * math.cos(a), 2 * math.sin(a), tf))
    return out


def _converging(rng):
    """Far LCDPs spread along the plume, then LCDPs 0.5–6 m down-flow of the source (Fig. 5)."""
    far = [(-40, 2), (-31, -3), (-24, 1), (-17, 2), (-11, -1)]
    near = [(-rng.uniform(0.5, 6.0), rng.normal(0, 1.0)) for _ in range(14)]
    return far + near


def _first(decl, seq):
    for p in seq:
        if (d := decl.add_lcdp(p)) is not None:
            return d
    return None


@pytest.mark.parametrize("angle", [0.0, 90.0, 210.0])
def test_refined_estimate_is_closer_to_the_source_than_siz_t_mean_for_converging_lcdps(angle):
    src = (20.0, 0.0)
    err_siz, err_ref = [], []
    for seed in range(20):
        seq = _seq(angle, src, _converging(np.random.default_rng(seed)), rng=np.random.default_rng(100 + seed))
        a, b = _first(SizT(), seq), _first(Refined(), seq)
        assert a is not None and b is not None, seed
        err_siz.append(math.hypot(a.x - src[0], a.y - src[1]))
        err_ref.append(math.hypot(b.x - src[0], b.y - src[1]))
    assert np.mean(err_ref) < np.mean(err_siz)
    assert np.mean(err_ref) <= 2.0
    assert np.mean(err_siz) > 2.5  # the down-flow bias the refined method removes


@pytest.mark.parametrize("angle", [0.0, 210.0])
def test_refined_moves_the_estimate_upflow_along_the_measured_flow(angle):
    src = (50.0, -10.0)
    seq = _seq(angle, src, [(-3.0, 0.0)] * 1 + [(-3.0 + 0.01 * k, 0.0) for k in range(1, 7)])
    dec = _first(Refined(DeclareParams(method="refined", refined_along_quantile=1.0, refined_along_offset=2.0)), seq)
    assert dec is not None
    expect = _to_map(angle, src, -3.0 + 0.06 + 2.0, 0.0)
    assert (dec.x, dec.y) == pytest.approx(tuple(expect), abs=0.05)


def test_refined_tolerates_two_stray_lcdps_that_block_siz_t():
    src = (20.0, 0.0)
    # two strays, 12 m to either side; SIZ_T's six most recent include both
    sc = [(-2, 0.5), (-3, -0.5), (-1.5, 0.0), (-2.5, 12.0), (-2, -1), (-2.5, -12.0), (-3, 0.5)]
    seq = _seq(0.0, src, sc)
    assert _first(SizT(), seq) is None
    dec = _first(Refined(), seq)
    assert dec is not None and dec.n_used == 5
    # a third stray in the window is too many
    sc3 = sc[:4] + [(-2, 12.5)] + sc[5:]
    assert _first(Refined(), _seq(0.0, src, sc3)) is None
    assert math.hypot(dec.x - src[0], dec.y - src[1]) < 2.0


def test_refined_waits_while_lcdps_still_move_upflow():
    # a tight cluster whose newest three LCDPs jumped 3.5 m up-flow: SIZ_T declares, refined waits
    sc = [(-30.0, 0.0), (-30.2, 0.3), (-29.9, -0.2), (-30.1, 0.1), (-26.6, 0.0), (-26.8, 0.2), (-26.5, -0.1)]
    seq = _seq(0.0, (20.0, 0.0), sc)
    assert _first(SizT(), seq) is not None
    assert _first(Refined(), seq) is None
    # the same cluster without the jump is declared
    assert _first(Refined(), _seq(0.0, (20.0, 0.0), sc[:4] + [(-29.0, 0.0), (-28.8, 0.2), (-29.1, -0.1)])) is not None


def test_refined_refuses_a_cluster_downflow_of_a_recent_upflow_detection():
    src = (20.0, 0.0)
    sc = [(-1.0, 0.0)] + [(-15 - 0.3 * k, 0.5 * (-1) ** k) for k in range(7)]  # vehicle lost, clusters 15 m down
    seq = _seq(0.0, src, sc)
    assert _first(SizT(), seq) is not None  # the paper's rule: a spurious declaration 15 m off
    assert _first(Refined(), seq) is None
    # ... but the same cluster is fine once the up-flow LCDP is older than refined_history_s
    seq2 = _seq(0.0, src, sc[:1], t0=0.0) + _seq(0.0, src, sc[1:], t0=500.0)
    assert _first(Refined(), seq2) is not None


def test_refined_needs_flow_or_a_configured_heading():
    @dataclass(frozen=True)
    class L:
        t_last: float
        x: float
        y: float

    seq = [L(k, 20.0 - 0.01 * k, 0.0) for k in range(7)]
    with pytest.raises(ValueError, match="flow"):
        _first(Refined(), seq)
    dec = _first(Refined(DeclareParams(method="refined", flow_heading=0.0)), seq)
    assert dec is not None and dec.x < 20.0 - 0.05 + 1.0 + 1e-9


def test_refined_rejects_bad_parameters():
    with pytest.raises(ValueError):
        Refined(DeclareParams(method="refined", refined_along_quantile=1.5))
    with pytest.raises(ValueError, match="refined_max_outliers"):
        Refined(DeclareParams(method="refined", refined_max_outliers=7))
    with pytest.raises(ValueError, match="refined_n_dec"):
        Refined(DeclareParams(method="refined", refined_n_dec=0))
    with pytest.raises(ValueError, match="refined_fallback_min_lcdps"):
        Refined(DeclareParams(method="refined", refined_fallback_min_lcdps=0))


TIGHT = [(-2.0, 0.5), (-3.0, -0.5), (-1.5, 0.0), (-2.5, 1.0), (-2.0, -1.0), (-3.0, 0.5), (-2.2, 0.2)]


def test_refined_refuses_a_zone_of_long_plume_contacts():
    # a wide (mid-plume) zone: the vehicle stayed in the plume for several fluorometer samples
    src = (20.0, 0.0)
    short = [0.8] * 7
    assert _first(Refined(), _seq(0.0, src, TIGHT, contact=short)) is not None
    one_long = [0.8, 2.4, 0.8, 0.8, 0.8, 0.8, 0.8]
    assert _first(Refined(), _seq(0.0, src, TIGHT, contact=one_long)) is not None  # one is tolerated
    two_long = [0.8, 2.4, 0.8, 0.8, 1.6, 0.8, 0.8]
    assert _first(Refined(), _seq(0.0, src, TIGHT, contact=two_long)) is None
    # unknown T_first (an older LCDP message) does not count as long
    assert _first(Refined(), _seq(0.0, src, TIGHT, contact=None)) is not None


def test_refined_refuses_a_zone_whose_lcdps_came_slowly():
    src = (20.0, 0.0)
    assert _first(Refined(), _seq(0.0, src, TIGHT, dt=19.0)) is not None  # 7 LCDPs in 114 s
    assert _first(Refined(), _seq(0.0, src, TIGHT, dt=21.0)) is None  # ... in 126 s > 120 s


@pytest.mark.parametrize("angle", [0.0, 90.0, 210.0])
def test_refined_late_fallback_declares_the_most_upflow_dense_lcdp_spot(angle):
    src = (50.0, -10.0)
    rng = np.random.default_rng(3)
    # LCDPs alternate between a dense spot 1.5 m down-flow of the source, a denser spot 25 m
    # down-flow and scattered points: never a tight 7-LCDP window, so only the fallback can declare
    up = [(-1.5 + rng.normal(0, 0.3), rng.normal(0, 0.3)) for _ in range(5)]
    down = [(-25 + rng.normal(0, 0.3), rng.normal(0, 0.3)) for _ in range(8)]
    scatter = [(-rng.uniform(8, 40), rng.uniform(-15, 15)) for _ in range(12)]
    sc = [p for trio in zip(scatter, down + [None] * 4, up + [None] * 7, strict=True) for p in trio if p is not None]
    seq = _seq(angle, src, sc, dt=30.0)  # 25 LCDPs over 720 s
    no_fb = Refined(DeclareParams(method="refined", refined_fallback_after_s=1e6))
    assert _first(no_fb, seq) is None
    dec = _first(Refined(), seq)
    assert dec is not None
    assert dec.t >= 600.0  # not before refined_fallback_after_s of LCDPs
    assert math.dist((dec.x, dec.y), src) < 1.5  # the up-flow spot, not the denser one down-flow
    assert dec.n_used == 5
    # without a dense spot (fewer than 5 LCDPs within 2 m anywhere) nothing is declared
    sparse = [p for trio in zip(scatter, down[:4] + [None] * 8, up[:4] + [None] * 8, strict=True) for p in trio if p is not None]
    assert _first(Refined(), _seq(angle, src, sparse + scatter, dt=30.0)) is None


def test_lcdp_first_detection_after_last_is_rejected():
    with pytest.raises(ValueError, match="t_first"):
        Refined().add_lcdp(F(10.0, 1.0, 2.0, 2.0, 0.0, t_first=11.0))
