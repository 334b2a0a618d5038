"""Table I with teeth: a seeded batch that a broken reproduction cannot pass.

The bands are 99.9 % bootstrap intervals of a 100-mission batch's statistics, resampled from the
1000-mission run ``cpt montecarlo --runs 1000 --seed 2026`` (``scripts/table_one_bands.py``), then
rounded outwards: with the paper's method intact a 100-mission batch falls outside a band with
probability ~1e-3 per statistic. The batch seed (31) played no part in setting them. The mutation
test applies each break the issue names (wrong Eq. 2, wrong ε_T, a 10 Hz fluorometer) and requires
this check to fail for every one of them.

A break of the declarator alone (Eq. 2, ε_T) is evaluated exactly on the intact batch's own LCDP
streams: before a declaration the declarator steers nothing, so every mission is the intact one up
to the first declaration of either, and each of those breaks declares no later than SIZ_T does
(a weaker condition, or the same one with another point) — checked per mission. A sensing break
(the 10 Hz fluorometer) changes the path, so it runs its own batch.
"""

from __future__ import annotations

import functools
import math
import multiprocessing as mp
import types

import pytest

from cpt_declare.core.layer import DeclareSourceLayer
from cpt_declare.core.siz_t import SizT
from cpt_experiments import montecarlo as mc
from cpt_mission.mission import Mission
from cpt_mission.params import declare_source_params
from cpt_mission.scenario import load_scenario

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
#: the test groups itself on one pytest-xdist worker, so the intact batch runs once
pytestmark = pytest.mark.xdist_group("table_one")


_LCDPS: list = []  # a worker's LCDP events of the mission it runs: (emitted tick time, Lcdp)
_NOTIFY = DeclareSourceLayer.notify_lcdp


def _recording_notify(self, emitted_t, lcdp):
    _LCDPS.append((emitted_t, lcdp))
    return _NOTIFY(self, emitted_t, lcdp)


def _run(job):
    """One mission in a pool worker: its JSON, the LCDP events its Declare-Source got, the scorer's
    start and first time within the success radius (absolute s)."""
    scenario, seed = job
    DeclareSourceLayer.notify_lcdp = _recording_notify  # this worker's class only
    _LCDPS.clear()
    m = Mission(scenario, seed)
    r = m.run()
    scorer = m.sim.scorer
    return r, list(_LCDPS), scorer.t0, scorer.t_first_within


def _batch(sets: list[str]) -> list[tuple]:
    sc = load_scenario("paper", sets)
    # forkserver, not fork: the test process may hold DDS threads, and a fork copies their locks
    with mp.get_context("forkserver").Pool(2) as pool:
        return pool.map(_run, [(sc, s) for s in mc.mission_seeds(BATCH_SEED, N)], chunksize=5)


@functools.lru_cache(maxsize=1)
def _intact() -> list[tuple]:
    return _batch([])


def _stats(results: list[dict]) -> dict[str, float]:
    """The batch's Table I statistics (errors, T_D and the 2–5 m share over successes, as Table I)."""
    succ = [r for r in results if r["outcome"] == "success"]
    errs = [r["error_m"] for r in succ]
    t_d = [r["t_d_s"] for r in succ if r["t_d_s"] is not None]
    return {"success_rate": len(succ) / N, "mean_error_m": math.fsum(errs) / max(1, len(errs)),
            "mean_t_d_s": math.fsum(t_d) / max(1, len(t_d)),
            "share_2_5m": sum(2.0 <= e < 5.0 for e in errs) / max(1, len(errs))}


def _redeclared(sets: list[str], mutant: str | None) -> list[dict]:
    """Each intact mission's outcome under another declarator, from its own LCDP events (exact: see the
    module docstring), scored as the scorer scores (``cpt_sim.core.scoring``)."""
    sc = load_scenario("paper", sets)
    dp = declare_source_params(sc).declare
    source, radius, t_max = sc["source"], sc["mission"]["success_radius"], sc["t_max"]
    out = []
    for r, events, t0, t_first in _intact():
        decl = SizT(dp)
        if mutant is not None:
            decl._evaluate = types.MethodType(MUTANT_EVALUATE[mutant], decl)
        d = next((d for t, lcdp in events if (d := decl.add_lcdp(lcdp, t=t)) is not None), None)
        if r["declared"] is not None:  # the break declares no later than SIZ_T: the premise of the replay
            assert d is not None and d.t - t0 <= r["t_declare_s"] + 1e-9, (mutant, sets, r["seed"])
        if d is None or d.t - t0 > t_max:
            out.append({"outcome": "over_time", "error_m": None, "t_d_s": None})
            continue
        err = math.hypot(d.x - source[0], d.y - source[1])
        out.append({"outcome": "success" if err <= radius else "spurious", "error_m": err,
                    "t_d_s": d.t - t_first if t_first is not None and t_first <= d.t else None})
    return out


def table_stats(sets: list[str] | None = None, mutant: str | None = None) -> dict[str, float]:
    """Table I statistics of the batch with ``sets`` (a sensing change: a batch of its own) or a
    declarator break (``mutant``, or ``declare.*`` sets: the intact batch re-declared)."""
    sets = list(sets or [])
    if mutant is None and not sets:
        return _stats([r for r, *_ in _intact()])
    if all(s.startswith("declare.") for s in sets):
        return _stats(_redeclared(sets, mutant))
    assert mutant is None, "a sensing change and a declarator break at once"
    return _stats([r for r, *_ in _batch(sets)])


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
