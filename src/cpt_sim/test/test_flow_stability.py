"""The flow grid stays bounded under strong meander gusts (a regression: centred differences alone
blew ~0.4 % of 1000 s runs up to inf/NaN; the interior now upwinds cells above PECLET_MAX)."""

import numpy as np
import pytest

from cpt_sim.core import kernels as kn
from cpt_sim.core.params import PlumeParams, WorldParams
from cpt_sim.core.world import World

# seeds of the 1000-mission batch (--seed 2026) whose flow diverged before the fix
DIVERGED = [29381395, 851473268, 3031936836, 103266548]


@pytest.mark.parametrize("seed", DIVERGED)
def test_flow_stays_bounded_where_the_centred_scheme_diverged(seed):
    w = World(WorldParams(plume=PlumeParams(release_rate=0.0)), np.random.default_rng(seed))
    w.spin_up()
    w.advance(1000.0)
    g = w.flow.G
    assert np.all(np.isfinite(g))
    assert np.abs(g).max() < 20.0  # mean 2 m/s + corner noise (std 1.4 m/s)


def test_upwinding_only_engages_far_above_the_paper_flow():
    # |u| > PECLET_MAX * (K/2) / dx on the default grid: 8 m/s, four times the mean flow
    assert kn.PECLET_MAX * (0.5 * 10.0) / 5.0 == pytest.approx(8.0)
