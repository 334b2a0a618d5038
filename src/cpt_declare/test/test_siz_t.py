import math
from dataclasses import dataclass

import pytest

from cpt_declare.core import DeclareParams, SizT, make_declarator


@dataclass(frozen=True)
class L:  # an LCDP-like object without flow (as on /cpt/lcdp)
    t_last: float
    x: float
    y: float


# A hand-computed sequence (ε_T = 6 m, N_dec = 6): LCDPs converge up-flow towards (20, 0).
SEQ = [
    L(1, 50, 5),
    L(2, 40, -4),
    L(3, 30, 2),
    L(4, 25, 1),
    L(5, 24, -1),
    L(6, 23, 0),  # window 1..6: box 23..50 × -4..5, diagonal 28.5
    L(7, 22, 1),  # window 2..7: box 22..40 × -4..1, diagonal 18.7
    L(8, 21, 0),  # window 3..8: box 21..30 × -1..2, diagonal hypot(9, 3) = 9.49
    L(9, 24, 0.5),  # window 4..9: box 21..25 × -1..1, diagonal hypot(4, 2) = 4.47 ≤ 6 → declare
]


def test_siz_t_declares_the_eq2_mean_of_a_hand_computed_example():
    d = SizT()
    results = [d.add_lcdp(p) for p in SEQ]
    assert results[:-1] == [None] * 8
    dec = results[-1]
    assert dec is not None and dec.method == "siz_t" and dec.n_used == 6
    assert dec.x == pytest.approx((25 + 24 + 23 + 22 + 21 + 24) / 6)  # Eq. 2
    assert dec.y == pytest.approx((1 - 1 + 0 + 1 + 0 + 0.5) / 6)
    assert dec.t == 9.0  # default: the newest T_last
    z = d.zone()
    assert z.declared and z.source == (dec.x, dec.y)
    assert (z.x_min, z.x_max, z.y_min, z.y_max) == (21, 25, -1, 1)  # Eq. 1
    assert z.diameter == pytest.approx(math.hypot(4, 2))  # Eq. 3
    assert [p.t_last for p in z.lcdps] == [4, 5, 6, 7, 8, 9]


def test_siz_t_declares_exactly_when_the_diagonal_reaches_eps_t():
    # box 6.5 m wide, then exactly 6.0 m (≤ is inclusive)
    d = SizT(DeclareParams(eps_t=6.0, n_dec=3))
    assert d.add_lcdp(L(1, 26.5, 0)) is None
    assert d.add_lcdp(L(2, 20, 0)) is None
    assert d.add_lcdp(L(3, 23, 0)) is None  # diagonal 6.5 > 6
    assert d.zone().diameter == 6.5
    dec = d.add_lcdp(L(4, 26, 0))  # window 2..4: 20..26, diagonal 6.0
    assert dec is not None and d.zone().diameter == 6.0
    assert dec.x == pytest.approx(23.0)


def test_siz_t_does_not_declare_with_fewer_than_n_dec_lcdps():
    d = SizT()
    for k in range(5):
        assert d.add_lcdp(L(k, 20.0, 0.0)) is None
    assert d.add_lcdp(L(5, 20.0, 0.0)) is not None


def test_siz_t_window_keeps_time_order_with_out_of_order_input():
    d = SizT(DeclareParams(eps_t=1.0))
    for t in (1, 2, 3, 5, 6, 4):
        d.add_lcdp(L(t, 10.0 * t, 0))
    assert [p.t_last for p in d.zone().lcdps] == [1, 2, 3, 4, 5, 6]
    d.add_lcdp(L(7, 70, 0))
    d.add_lcdp(L(0.5, 5, 0))  # older than the whole window: kept in history, not in the window
    assert [p.t_last for p in d.zone().lcdps] == [2, 3, 4, 5, 6, 7]
    assert d.history[0].t_last == 0.5


def test_siz_t_mean_uses_the_time_window_not_arrival_order():
    d = SizT(DeclareParams(eps_t=6.0, n_dec=3))
    d.add_lcdp(L(10, 21, 0))
    d.add_lcdp(L(12, 23, 0))
    d.add_lcdp(L(1, 90, 0))  # a late, old, far LCDP: outside the N_dec most recent
    assert d.declaration is None
    dec = d.add_lcdp(L(11, 22, 3))
    assert dec is not None and (dec.x, dec.y) == pytest.approx((22.0, 1.0))


def test_siz_t_ignores_exact_duplicates():
    d = SizT(DeclareParams(n_dec=2))
    assert d.add_lcdp(L(1, 20, 0)) is None
    assert d.add_lcdp(L(1, 20, 0)) is None  # a duplicate does not count as the second LCDP
    assert len(d.history) == 1
    assert d.add_lcdp(L(2, 21, 0)) is not None


@pytest.mark.parametrize("bad", [L(math.nan, 1, 1), L(1, math.inf, 1), L(1, 1, -math.inf), L(1, math.nan, 0)])
def test_siz_t_rejects_non_finite_lcdps(bad):
    with pytest.raises(ValueError):
        SizT().add_lcdp(bad)


def test_siz_t_ignores_lcdps_after_declaring_and_latches_the_zone():
    d = SizT(DeclareParams(n_dec=2))
    d.add_lcdp(L(1, 20, 0))
    dec = d.add_lcdp(L(2, 21, 0), t=4.5)
    assert dec.t == 4.5
    assert d.add_lcdp(L(3, 80, 0)) is None
    assert d.declaration is dec and [p.t_last for p in d.zone().lcdps] == [1, 2]


def test_empty_zone_is_nan_and_not_declared():
    z = SizT().zone()
    assert z.lcdps == () and not z.declared and z.source is None and math.isnan(z.diameter)
    assert z.eps_t == 6.0


def test_make_declarator_builds_each_method_and_names_valid_ones_on_error():
    for m in ("siz_t", "joe2005", "refined"):
        d = make_declarator(m, DeclareParams())
        assert d.method == m and d.params.method == m
    assert make_declarator(params=DeclareParams(method="joe2005")).method == "joe2005"
    with pytest.raises(ValueError, match=r"^method: 'siz' is not one of siz_t, joe2005, refined$"):
        make_declarator("siz", DeclareParams())
    with pytest.raises(ValueError, match=r"^method: 'siz' is not one of siz_t, joe2005, refined$"):
        DeclareParams(method="siz")  # the same check: the registry's names, looked up lazily


def test_declarator_accepts_behavior_lcdp_type():
    from cpt_behaviors.core.types import Lcdp

    d = SizT(DeclareParams(n_dec=1))
    assert d.add_lcdp(Lcdp(1.0, 2.0, 3.0, 2.0, 0.0)) is not None
