"""refined on seeds that played no part in its tuning: no spurious declaration, >= 99 % success.

refined's values were tuned on the LCDP streams of the batches ``--seed 7`` and ``--seed 2026``
(README, Results); this batch (``--seed 5``, its first 200 missions) is neither.
"""

from __future__ import annotations

import multiprocessing as mp

import pytest

from cpt_experiments import montecarlo as mc
from cpt_mission.mission import run_mission
from cpt_mission.scenario import load_scenario

TUNING_SEEDS = (7, 2026)
HOLDOUT_SEED, N = 5, 200


def _run(job):
    return run_mission(*job)


@pytest.mark.slow
def test_refined_declares_no_spurious_source_on_a_holdout_batch():
    assert HOLDOUT_SEED not in TUNING_SEEDS
    sc = load_scenario("paper", ["declare.method=refined"])
    with mp.get_context("forkserver").Pool(2) as pool:
        results = pool.map(_run, [(sc, s) for s in mc.mission_seeds(HOLDOUT_SEED, N)], chunksize=5)
    s = mc.summarise(results, 0.0)
    assert s["spurious"] == 0, s
    assert s["success"] >= 0.99 * N, s
    assert s["mean_error_m"] < 2.0, s  # refined's point: ~1.6 m, not SIZ_T's ~2.8 m down-flow bias
