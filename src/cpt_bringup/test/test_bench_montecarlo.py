"""`cpt bench --only montecarlo`: the plume map's tick on a recorded mission and the Monte Carlo rates."""

import pytest

from cpt_experiments.bench import montecarlo as bm


def test_the_registry_has_the_montecarlo_keys():
    from cpt_bringup.cli.bench import modules

    keys = {k for _, mod in modules() for k in mod.KEYS}
    assert keys >= {"plume_map_tick_us", "montecarlo_missions_per_s", "montecarlo_best_missions_per_s"}


def test_plume_map_tick_replays_a_recorded_mission_into_a_fresh_map():
    out = bm.plume_map_tick(quick=True)
    assert out["plume_map_ticks"] > 1000  # every tick of a whole mission
    assert out["plume_map_window_transitions"] == 600  # the default 60 s window at 10 Hz: the full cost
    assert out["plume_map_tick_us"] > 0 and out["montecarlo_mission_tick_us"] > 0
    assert out["plume_map_tick_ratio"] == pytest.approx(out["plume_map_tick_us"] / out["montecarlo_mission_tick_us"],
                                                        rel=1e-2)


@pytest.mark.slow
def test_batch_rate_runs_cpt_montecarlos_path_to_the_end():
    # the paper scenario: the path (store, Dask workers, summary) is the same for every --set, and two
    # refined + map missions cost minutes in fresh Dask workers (issue 27's allocator), nothing more to test
    rate, wall = bm.batch_rate(bm.PAPER, 2)
    assert wall > 0 and rate == pytest.approx(2 / wall)
