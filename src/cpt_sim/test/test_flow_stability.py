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


def _w_u(u: float, ue: float, uw: float, K: float = 10.0, dx: float = 5.0) -> float:
    """The interior kernel's du/dt at the one interior cell of a 3x3 grid (v = 0, no north/south)."""
    G = np.zeros((2, 3, 3))
    G[0, 1, 1], G[0, 2, 1], G[0, 0, 1] = u, ue, uw
    W = np.zeros((2, 1, 1))
    kn.grid_step(G, W, K, K, dx, dx, 0.0)
    return float(W[0, 0, 0])


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_kernel_switches_from_centred_to_upwind_advection_at_the_peclet_limit(sign):
    """Below |u| = PECLET_MAX * (K/2) / dx (8 m/s on the default grid, 4x the paper's mean flow) the
    kernel advects with centred differences, above it with donor-cell differences from up-wind."""
    K, dx = 10.0, 5.0
    limit = kn.PECLET_MAX * 0.5 * K / dx
    kx = 0.5 * K / dx**2
    for u in (sign * (limit - 0.1), sign * (limit + 0.1)):
        ue, uw = u + 1.0, u - 3.0  # asymmetric neighbours: centred and upwind slopes differ
        diffusion = kx * (ue - 2.0 * u + uw) + kx * (0.0 - 2.0 * u + 0.0)
        centred = -u * (ue - uw) / (2.0 * dx) + diffusion
        upwind = -u * ((u - uw) / dx if u > 0 else (ue - u) / dx) + diffusion
        got = _w_u(u, ue, uw, K, dx)
        expected = centred if abs(u) <= limit else upwind
        assert got == pytest.approx(expected, rel=1e-12), (u, got, centred, upwind)
        assert abs(centred - upwind) > 0.1  # the two schemes are told apart
