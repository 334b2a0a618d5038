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


def _to_map(angle_deg, src, s, c):
    a = math.radians(angle_deg) + math.pi
    up = np.array([math.cos(a), math.sin(a)])
    cr = np.array([-up[1], up[0]])
    return np.asarray(src) + s * up + c * cr


def _seq(angle_deg, src, sc, t0=0.0, dt=10.0, rng=None):
    """LCDPs at (s up-flow, c cross-flow) offsets from src, flow 2 m/s towards angle_deg (+ noise)."""
    rng = rng or np.random.default_rng(0)
    out = []
    for k, (s, c) in enumerate(sc):
        x, y = _to_map(angle_deg, src, s, c)
        a = math.radians(angle_deg) + rng.normal(0, 0.05)
        out.append(F(t0 + k * dt, x, y, 2 * math.cos(a), 2 * math.sin(a)))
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
    seq = _seq(angle, src, [(-3.0, 0.0)] * 1 + [(-3.0 + 0.01 * k, 0.0) for k in range(1, 6)])
    dec = _first(Refined(DeclareParams(method="refined", refined_along_quantile=1.0, refined_along_offset=2.0)), seq)
    assert dec is not None
    expect = _to_map(angle, src, -3.0 + 0.05 + 2.0, 0.0)
    assert (dec.x, dec.y) == pytest.approx(tuple(expect), abs=0.05)


def test_refined_tolerates_one_stray_lcdp_that_blocks_siz_t():
    src = (20.0, 0.0)
    sc = [(-2, 0.5), (-3, -0.5), (-1.5, 0.0), (-2.5, 12.0), (-2, -1), (-3, 0.5)]  # one 12 m to the side
    seq = _seq(0.0, src, sc)
    assert _first(SizT(), seq) is None
    dec = _first(Refined(), seq)
    assert dec is not None and dec.n_used == 5
    assert math.hypot(dec.x - src[0], dec.y - src[1]) < 2.0


def test_refined_waits_while_lcdps_still_move_upflow():
    # a tight cluster (6 m diagonal) still advancing 1.2 m per LCDP: SIZ_T declares, refined waits
    sc = [(-30 + 1.2 * k, 0.0) for k in range(6)]
    seq = _seq(0.0, (20.0, 0.0), sc)
    assert _first(SizT(), seq) is not None
    assert _first(Refined(), seq) is None


def test_refined_refuses_a_cluster_downflow_of_a_recent_upflow_detection():
    src = (20.0, 0.0)
    sc = [(-1.0, 0.0)] + [(-15 - 0.3 * k, 0.5 * (-1) ** k) for k in range(6)]  # vehicle lost, clusters 15 m down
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

    seq = [L(k, 20.0 - 0.01 * k, 0.0) for k in range(6)]
    with pytest.raises(ValueError, match="flow"):
        _first(Refined(), seq)
    dec = _first(Refined(DeclareParams(method="refined", flow_heading=0.0)), seq)
    assert dec is not None and dec.x < 20.0 - 0.05 + 1.0 + 1e-9


def test_refined_rejects_bad_parameters():
    with pytest.raises(ValueError):
        Refined(DeclareParams(method="refined", refined_along_quantile=1.5))
    with pytest.raises(ValueError):
        Refined(DeclareParams(method="refined", refined_max_outliers=6))
