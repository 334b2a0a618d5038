"""No core allocates a buffer per tick: the simulator, every behavior, the declarators and the peers
keep their arrays with the object (issue 27: a ~200 kB pair per tick cost the plume map a page-fault
storm inside a Dask worker, where the nanny's allocator setting maps every large buffer).

Each core's step (and the simulator's sense and advance) is timed in memory by ``tracemalloc``:
the peak a call allocates above what was live before it. A tick's own Python objects (a Sensing, a
Command, a few floats) are a few hundred bytes; a grid, particle or candidate array is 10 kB and
more. Records that grow over a mission (the trace, the track) grow by amortised doubling, in well
under 1 % of the ticks, so the 99th percentile of the calls is what is bounded.
"""

from __future__ import annotations

import functools
import statistics
import tracemalloc

import pytest

from cpt_mission.mission import Mission
from cpt_mission.scenario import load_scenario

#: bytes a call may allocate above what was live before it (a 40 x 40 float grid is 12.8 kB)
BUDGET = 8 * 1024
WARM, TICKS = 300, 1000

CASES = {
    "paper": ("paper", []),
    "paper+map+refined": ("paper", ["behaviors.plume_map.enabled=true", "declare.method=refined"]),
    "paper+map exact": ("paper", ["behaviors.plume_map.enabled=true", "behaviors.plume_map.evidence_period=0"]),
    "obstacles": pytest.param("obstacles", [], marks=pytest.mark.xfail(
        strict=True, reason="left (issue 27's note): Avoid-Obstacle's candidate paths and the sonar's ray_hits "
                            "are numpy temporaries, ~470 kB a tick in the obstacles scenario")),
    "surge_cast": ("paper", ["strategy=surge_cast"]),
    "surge_spiral": ("paper", ["strategy=surge_spiral"]),
    "infotaxis": ("paper", ["strategy=infotaxis"]),
    "particle_filter": ("paper", ["strategy=particle_filter"]),
}


def _measured(peaks: dict[str, list[int]], name: str, fn):
    @functools.wraps(fn)
    def call(*a, **k):
        if not tracemalloc.is_tracing():
            return fn(*a, **k)
        before = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        out = fn(*a, **k)
        peaks.setdefault(name, []).append(tracemalloc.get_traced_memory()[1] - before)
        return out
    return call


def tick_allocations(scenario: str, sets: list[str], seed: int = 3) -> dict[str, list[int]]:
    """Per core (and sim.sense, sim.advance): the bytes each of TICKS calls allocated above the live
    memory before it, after WARM ticks."""
    peaks: dict[str, list[int]] = {}
    m = Mission(load_scenario(scenario, sets), seed)
    m.sim.sense = _measured(peaks, "sim.sense", m.sim.sense)
    m.sim.advance = _measured(peaks, "sim.advance", m.sim.advance)
    m._steps = [(_measured(peaks, name, step), names) for name, (step, names) in zip(m.layers, m._steps, strict=True)]
    for _ in range(WARM):
        assert m.tick(), "the mission ended during the warm-up: pick a longer seed"
    tracemalloc.start()
    try:
        for _ in range(TICKS):
            if not m.tick():
                break
    finally:
        tracemalloc.stop()
    return peaks


@pytest.mark.slow
@pytest.mark.parametrize("scenario, sets", list(CASES.values()), ids=list(CASES))
def test_no_core_allocates_a_buffer_per_tick(scenario, sets):
    peaks = tick_allocations(scenario, sets)
    assert {"sim.sense", "sim.advance"} <= peaks.keys() and len(peaks) > 2
    over = {name: (statistics.quantiles(v, n=100)[98], max(v)) for name, v in peaks.items()
            if statistics.quantiles(v, n=100)[98] > BUDGET}
    assert not over, f"allocating per tick (99th percentile, max bytes): {over}"
