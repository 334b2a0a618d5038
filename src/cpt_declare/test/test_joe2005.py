import math
from dataclasses import dataclass

import pytest

from cpt_declare.core import DeclareParams, Joe2005


@dataclass(frozen=True)
class F:
    t_last: float
    x: float
    y: float
    flow_u: float
    flow_v: float


def _frame(angle_deg, src):
    """Map point of (s up-flow, c cross-flow) relative to src, for a flow towards angle_deg."""
    a = math.radians(angle_deg) + math.pi
    up = (math.cos(a), math.sin(a))
    cr = (-up[1], up[0])
    return lambda s, c: (src[0] + s * up[0] + c * cr[0], src[1] + s * up[1] + c * cr[1])


def _lcdps(angle_deg, sc, src=(60.0, 20.0)):
    m = _frame(angle_deg, src)
    u, v = 2 * math.cos(math.radians(angle_deg)), 2 * math.sin(math.radians(angle_deg))
    return [F(k, *m(s, c), u, v) for k, (s, c) in enumerate(sc)]


@pytest.mark.parametrize("angle", [0.0, 90.0, 210.0])
def test_joe2005_declares_most_upflow_point_when_top_three_are_within_4m_along_rotated_flow(angle):
    seq = _lcdps(angle, [(-30, 1), (-20, -2), (-10, 3), (-6, 0), (-3, 5), (-4, -3)])
    d = Joe2005()
    res = [d.add_lcdp(p) for p in seq]
    # after 5: top three s = -3, -6, -10 (spread 7 m); after 6: -3, -4, -6 (spread 3 m < 4)
    assert res[:5] == [None] * 5
    dec = res[5]
    assert dec is not None and dec.method == "joe2005" and dec.n_used == 3
    assert (dec.x, dec.y) == pytest.approx((seq[4].x, seq[4].y))  # the most up-flow one (cross spread ignored)
    assert [p.t_last for p in d.zone().lcdps] == [3, 4, 5]


@pytest.mark.parametrize(("spread", "declares"), [(4.01, False), (3.99, True)])
def test_joe2005_spread_threshold_is_4m_along_a_rotated_flow(spread, declares):
    d = Joe2005()
    res = [d.add_lcdp(p) for p in _lcdps(210.0, [(-10, 0), (-10 + spread, 0), (-8, 9)])]
    assert res[:2] == [None, None]
    assert (res[2] is not None) == declares


def test_joe2005_orders_along_the_measured_flow_not_along_x():
    sc = [(-30, 1), (-20, -2), (-10, 3), (-6, 0), (-3, 5), (-4, -3)]
    pts = _lcdps(0.0, sc)
    along_x = Joe2005()
    dec_x = next(d for p in pts if (d := along_x.add_lcdp(p)) is not None)
    # the same map points with the flow measured along +y: up-flow is -y, a different point wins
    along_y = Joe2005()
    dec_y = next(d for p in pts if (d := along_y.add_lcdp(F(p.t_last, p.x, p.y, 0.0, 2.0))) is not None)
    assert (dec_y.x, dec_y.y) != (dec_x.x, dec_x.y)
    assert dec_y.y == min(p.y for p in along_y.history)


def test_joe2005_needs_flow_or_a_configured_heading():
    @dataclass(frozen=True)
    class L:
        t_last: float
        x: float
        y: float

    with pytest.raises(ValueError, match="flow"):
        Joe2005().add_lcdp(L(0, 1, 1))
    d = Joe2005(DeclareParams(method="joe2005", flow_heading=0.0))
    for k, x in enumerate([30, 22, 21, 20]):
        dec = d.add_lcdp(L(k, x, 0))
    assert dec is not None and dec.x == 20
