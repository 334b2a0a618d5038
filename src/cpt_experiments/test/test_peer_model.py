"""The Bayesian peers' detection model against the simulator it is meant to describe.

The calibrated model (``cpt_peers.core.encounter``, fitted by ``scripts/peer_encounter_fit.py`` on
the plumes of batch seed 7's missions) must reproduce the per-sample hit probability of plumes it
was not fitted on (batch seed 11's missions) near the source and far from it; the parametric
Vergassola cone, the model of today's peers, misses the narrow ribbon at the source.
"""

from __future__ import annotations

import math

import numpy as np

from cpt_experiments import montecarlo as mc
from cpt_mission import params as P
from cpt_mission.scenario import load_scenario
from cpt_peers.core.encounter import detection_probability
from cpt_sim.core.world import World

#: (along, cross) m from the source in the mean-flow frame: the ribbon at the source, beside it,
#: up-flow, the far field
POINTS = ((0.5, 0.0), (1.0, 0.0), (0.0, 2.5), (1.0, 2.5), (-2.5, 0.0), (2.5, 0.0), (2.5, 2.5), (5.0, 0.0),
          (10.0, 5.0), (20.0, 0.0), (40.0, 0.0))
#: |model - measured| allowed: 4 missions x 300 samples at an integrated autocorrelation of ~6
#: samples leave ~200 independent samples a point, a standard error <= 0.035, and the plumes' own
#: mission-to-mission spread about as much again
TOL = 0.1


def _measured(scenario: dict, seed: int, missions: int = 4, samples: int = 300) -> np.ndarray:
    wp = P.world_params(scenario)
    sx, sy = scenario["source"]
    A, C = np.array(POINTS).T
    period = 1.0 / scenario["sensors"]["fluorometer"]["rate"]
    hits = np.zeros(len(POINTS))
    for s in mc.mission_seeds(seed, missions):
        w = World(wp, np.random.default_rng(s))
        w.spin_up()
        for _ in range(samples):
            w.advance(period)
            hits += w.concentration_at(sx + A, sy + C) > scenario["behaviors"]["threshold"]
    return hits / (missions * samples)


def test_the_calibrated_model_reproduces_hold_out_plumes_and_vergassolas_cone_does_not():
    sc = load_scenario("paper")
    assert sc["flow"]["mean"] == [2.0, 0.0]  # the frame below: along = +x
    measured = _measured(sc, seed=11)
    period = 1.0 / sc["sensors"]["fluorometer"]["rate"]
    models = {}
    for strategy in ("infotaxis", "particle_filter"):
        enc = (P.infotaxis_params if strategy == "infotaxis" else P.particle_filter_params)(sc).encounter
        models[strategy] = np.array([detection_probability(enc, a, c, np.zeros(1), np.zeros(1), 2.0, 0.0, period)[0]
                                     for a, c in POINTS])
        assert enc.model == "calibrated"
        bad = [(pt, round(m, 3), round(h, 3)) for pt, m, h in zip(POINTS, models[strategy], measured, strict=True)
               if abs(m - h) > TOL]
        assert not bad, (strategy, bad)
    assert measured[0] > 0.65 and measured[2] < 0.01  # the ribbon: ~0.73 on the axis, none 2.5 m across
    cone = load_scenario("paper", ["behaviors.infotaxis.model=vergassola"])
    enc = P.infotaxis_params(cone).encounter
    v = np.array([detection_probability(enc, a, c, np.zeros(1), np.zeros(1), 2.0, 0.0, period)[0] for a, c in POINTS])
    assert max(abs(v - measured)) > 2 * TOL and not math.isclose(v[2], measured[2], abs_tol=TOL)
