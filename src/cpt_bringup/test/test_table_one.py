"""Table I with teeth: a seeded batch that a broken reproduction cannot pass.

The bands are 99.9 % bootstrap intervals of a 100-mission batch's statistics, resampled from the
1000-mission run ``cpt montecarlo --runs 1000 --seed 2026`` (``scripts/table_one_bands.py``), then
rounded outwards: with the paper's method intact a 100-mission batch falls outside a band with
probability ~1e-3 per statistic. The batch seed (31) played no part in setting them. The mutation
test applies each break the issue names (wrong Eq. 2, wrong ε_T, a 10 Hz fluorometer) and requires
this check to fail for every one of them.
"""

from __future__ import annotations

import math
import multiprocessing as mp

import pytest

from cpt_bringup.core import montecarlo as mc
from cpt_bringup.core.mission import run_mission
from cpt_bringup.core.scenario import load_scenario
from cpt_declare.core.siz_t import SizT

N, BATCH_SEED = 100, 31
#: statistic -> (lo, hi); see the module docstring for how they were set
#: (1000-run --seed 2026: 98.9 %, 2.77 m, 191.7 s, 75.3 %; N=100 99.9 % bootstrap: 0.940 .. 1, 2.447 .. 3.144 m,
#: 147.4 .. 244.9 s, 0.610 .. 0.888)
BANDS = {
    "success_rate": (0.93, 1.0),
    "mean_error_m": (2.40, 3.20),
    "mean_t_d_s": (145.0, 250.0),
    "share_2_5m": (0.60, 0.90),
}


def _run(job):
    scenario, seed, mutant = job
    if mutant is not None:  # applied in the worker process: the break under test
        SizT._evaluate = MUTANT_EVALUATE[mutant]
    return run_mission(scenario, seed)


def table_stats(sets: list[str] | None = None, mutant: str | None = None) -> dict[str, float]:
    """The batch's Table I statistics (errors, T_D and the 2–5 m share over successes, as Table I)."""
    sc = load_scenario("paper", sets)
    # forkserver, not fork: the test process may hold DDS threads, and a fork copies their locks
    with mp.get_context("forkserver").Pool(2) as pool:
        results = pool.map(_run, [(sc, s, mutant) for s in mc.mission_seeds(BATCH_SEED, N)], chunksize=5)
    succ = [r for r in results if r["outcome"] == "success"]
    errs = [r["error_m"] for r in succ]
    t_d = [r["t_d_s"] for r in succ if r["t_d_s"] is not None]
    return {"success_rate": len(succ) / N, "mean_error_m": math.fsum(errs) / max(1, len(errs)),
            "mean_t_d_s": math.fsum(t_d) / max(1, len(t_d)),
            "share_2_5m": sum(2.0 <= e < 5.0 for e in errs) / max(1, len(errs))}


def check_table_one(stats: dict[str, float]) -> None:
    outside = {k: round(v, 3) for k, v in stats.items() if not BANDS[k][0] <= v <= BANDS[k][1]}
    assert not outside, f"outside the Table I bands {BANDS}: {outside}"


@pytest.mark.slow
def test_table_one_batch_lies_within_the_bands_of_the_1000_mission_run():
    check_table_one(table_stats())


def _most_downflow(self):
    w = self.window()
    if len(w) < self.params.n_dec:
        return None
    p = max(w, key=lambda q: q.x)  # the flow goes to +x
    return p.x, p.y, len(w)


def _oldest(self):
    w = self.window()
    return (w[0].x, w[0].y, len(w)) if len(w) >= self.params.n_dec and _zone_ok(self, w) else None


def _mean_plus_2m(self):
    r = ORIGINAL_EVALUATE(self)
    return None if r is None else (r[0] + 2.0, r[1], r[2])


def _zone_ok(self, w) -> bool:
    xs, ys = [p.x for p in w], [p.y for p in w]
    return math.hypot(max(xs) - min(xs), max(ys) - min(ys)) <= self.params.eps_t


ORIGINAL_EVALUATE = SizT._evaluate
#: replacements of Eq. 2 (SizT._evaluate), applied in each worker
MUTANT_EVALUATE = {"eq2_most_downflow_lcdp": _most_downflow, "eq2_oldest_lcdp": _oldest,
                   "eq2_mean_plus_2m_downflow": _mean_plus_2m}
#: mutant -> scenario overrides
MUTANTS = {**{name: [] for name in MUTANT_EVALUATE}, "eps_t_12": ["declare.eps_t=12"],
           "fluorometer_10_hz": ["sensors.fluorometer.rate=10"]}


@pytest.mark.slow
@pytest.mark.parametrize("mutant", sorted(MUTANTS))
def test_the_table_one_check_fails_when_the_science_is_broken(mutant):
    stats = table_stats(MUTANTS[mutant], mutant if mutant in MUTANT_EVALUATE else None)
    with pytest.raises(AssertionError, match="outside the Table I bands"):
        check_table_one(stats)
