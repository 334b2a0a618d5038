"""cpt's infotaxis decision core on OTTO's own ground: the 2-D isotropic source-tracking POMDP.

OTTO (C0PEP0D/otto) with N = 19, L = 1, I = 2 (hits 0, 1, 2, >= 3), its own infotaxis, evaluated on
this machine over 2000 episodes: mean 11.86 ± 0.39 steps (OTTO's ± is 1.96 standard errors),
median 7.58, 99th percentile 60.1, P(never found) 2.5e-7. ``InfotaxisCore`` — the object the cpt
layer drives — plays the same POMDP (``core.otto``, written from OTTO's documentation) unchanged and
must land within those bars; with the science broken (no "not found here", or tempered evidence
in a world of independent hits) the same checks fail.

Tolerances: the mean within the two 95 % half-widths combined in quadrature; the median and the
99th percentile within 1.96 x sqrt(2) of their standard deviations over independent runs of 2000
episodes of this environment (OTTO's protocol, 7 runs: median 0.15, 99th percentile 3.8 steps; the
drawn-source protocol, 9 runs: 0.16 and 4.9 steps); P(never found) at most 1e-5 (OTTO's protocol:
each episode stops below 1e-6, and about one episode in 7000 gets stuck going back and forth, as
OTTO's agent can) or 1e-3 (drawn sources: at most 2 of 2000 missed). 2000 episodes of OTTO's
protocol take ~7-12 s of CPU, of the drawn-source protocol ~2.5 s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cpt_peers.core.otto import OttoParams, SourceTracking, belief_stats, drawn_stats

OTTO = {"mean": 11.86, "half_width": 0.39, "median": 7.58, "p99": 60.1, "p_not_found": 2.5e-7}
EPISODES = 2000
#: standard deviations of one run of 2000 episodes (module docstring): OTTO's protocol, drawn sources
SE = {"belief": {"median": 0.15, "p99": 3.8}, "drawn": {"median": 0.16, "p99": 4.9}}
P_NOT_FOUND = {"belief": 1e-5, "drawn": 1e-3}


@pytest.fixture(scope="module")
def env() -> SourceTracking:
    return SourceTracking()


def misses(stats: dict, protocol: str) -> list[str]:
    """The checks against OTTO's figures that ``stats`` fails (empty: it reproduces OTTO)."""
    bad = []
    bar = math.hypot(OTTO["half_width"], stats["half_width"])
    if abs(stats["mean"] - OTTO["mean"]) > bar:
        bad.append(f"mean {stats['mean']:.2f} vs {OTTO['mean']} ± {bar:.2f}")
    for k in ("median", "p99"):
        tol = 1.96 * math.sqrt(2.0) * SE[protocol][k]
        if not abs(stats[k] - OTTO[k]) <= tol:  # NaN (never reached) fails too
            bad.append(f"{k} {stats[k]:.2f} vs {OTTO[k]} ± {tol:.2f}")
    if stats["p_not_found"] > P_NOT_FOUND[protocol]:
        bad.append(f"P(never found) {stats['p_not_found']:.2g} vs {OTTO['p_not_found']}")
    return bad


def test_the_environment_is_ottos_case(env):
    """OTTO's automatic settings for L = 1, I = 2 (``sourcetracking.py``'s documented rules): N = 19 is
    the smallest grid holding the source with probability 1 - 1e-3 after any initial hit, and K = 4
    hit classes (μ(1) + sqrt(μ(1)), rounded up, + 1); the initial hit is never 0."""
    p = OttoParams()
    mu1 = float(env.mean_hits(np.array(1.0)))
    assert mu1 == pytest.approx(2.0 * 0.42102443824 / math.log(2.0), rel=1e-9)  # I K0(1) / ln 2L
    assert p.n_hits == math.ceil(mu1 + math.sqrt(mu1)) + 1 == 4
    r = np.arange(1, 1000).astype(float)
    for h in (1, 2, 3):
        shell = env.classes(env.mean_hits(r))[h] * 2 * math.pi * r
        inside = np.cumsum(shell) / shell.sum()
        assert p.n_grid >= 2 * (np.argmax(1 - inside < 1e-3) + 1) + 1
    assert env.n == 19 and env.p_initial_hit[0] == 0.0 and env.p_initial_hit.sum() == pytest.approx(1.0)
    assert np.allclose(env.lik.sum(axis=1), 1.0)
    assert env.candidates(env.centre).tolist() == [env.centre - 19, env.centre + 19, env.centre - 1, env.centre + 1]
    assert env.candidates(0).tolist() == [19, 1]  # a corner: the moves off the grid are not offered


def test_cpt_infotaxis_reproduces_ottos_figures_with_ottos_evaluation(env):
    """OTTO's own evaluation protocol (hits drawn from the belief, episodes continued until P(not
    found) < 1e-6): mean, median, 99th percentile and P(never found) as OTTO's."""
    s = belief_stats(env, EPISODES, seed=25)
    assert not misses(s, "belief"), (misses(s, "belief"), s)


def test_cpt_infotaxis_reproduces_ottos_figures_with_a_drawn_source(env):
    """The issue's protocol: the source drawn from the posterior after the first hit, the episode
    ends on entering its cell (T_max 500)."""
    s = drawn_stats(env, EPISODES, seed=25)
    assert not misses(s, "drawn"), (misses(s, "drawn"), s)


@pytest.mark.parametrize("broken", [{"not_found_here": False}, {"evidence_weight": 0.5}])
def test_with_the_science_broken_the_same_checks_fail(env, broken):
    """Without "not found here" the agent never learns the source is not under it (~10 % of the
    sources are never found); tempered evidence in a world of independent hits learns too slowly."""
    s = drawn_stats(env, EPISODES, seed=25, **broken)
    assert misses(s, "drawn"), s
