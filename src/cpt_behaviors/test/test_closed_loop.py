"""Closed-loop sanity check: all layers + arbiter on a point vehicle in a toy intermittent plume."""

import math

import numpy as np
import pytest

from cpt_behaviors.core import (
    Arbiter,
    ArbiterParams,
    DeclareSource,
    FindPlume,
    MaintainPlume,
    ReacquirePlume,
    Sensing,
)


def _toy_hit(p, src, e, rng):
    """A wedge down-flow of the source, half-width 1 m + 0.15 m per m, hit with probability 0.3."""
    d = (p - src) @ e
    c = (p - src) @ np.array([-e[1], e[0]])
    return d > 0 and abs(c) < 1.0 + 0.15 * d and rng.random() < 0.3


@pytest.mark.parametrize(("angle", "src"), [(0.0, (20.0, 0.0)), (210.0, (80.0, 30.0))])
def test_layers_trace_a_toy_plume_to_its_source_from_home(vehicle_cls, angle, src):
    rng = np.random.default_rng(1)
    src = np.array(src)
    fp, mp, rp, ds = FindPlume(), MaintainPlume(), ReacquirePlume(), DeclareSource()
    arb = Arbiter(ArbiterParams.from_order(("find_plume", "maintain_plume", "reacquire_plume", "declare_source")))
    veh = vehicle_cls(80.0, -30.0, max_turn_rate=1.0)
    a = math.radians(angle)
    e = np.array([math.cos(a), math.sin(a)])
    u, v = 2.0 * e
    lcdps, seen = [], set()
    for k in range(3000):
        t = k * 0.1
        hit = _toy_hit(np.array([veh.x, veh.y]), src, e, rng)
        s = Sensing(t, veh.x, veh.y, veh.yaw, u + rng.normal(0, 0.1), v + rng.normal(0, 0.1), 10.0 if hit else 0.0)
        res = arb.step(t, [fp.step(s), mp.step(s), rp.step(s), ds.step(s)], s.yaw)
        seen.add(res.active_behavior)
        if (lc := mp.pop_lcdp()) is not None:
            lcdps.append(lc)
        veh.apply(res.command, 0.1)
    assert {"find_plume", "maintain_plume", "reacquire_plume"} <= seen
    assert len(lcdps) >= 6
    last = np.array([(lc.x, lc.y) for lc in lcdps[-6:]])
    assert np.all(np.hypot(*(last - src).T) < 5.0), "LCDPs do not cluster at the source"
