"""`cpt bench --only montecarlo`: the plume map's tick on a recorded mission and the Monte Carlo rates."""

import pytest

from cpt_experiments.bench import montecarlo as bm


def test_the_registry_has_the_montecarlo_keys():
    from cpt_bringup.cli.bench import modules

    keys = {k for _, mod in modules() for k in mod.KEYS}
    assert keys >= {"plume_map_tick_us", "montecarlo_missions_per_s", "montecarlo_best_missions_per_s"}


def test_plume_map_tick_replays_a_recorded_mission_into_a_fresh_map_here_and_in_a_worker():
    out = bm.plume_map_tick(quick=True)
    assert out["plume_map_ticks"] > 1000  # every tick of a whole mission
    assert out["plume_map_window_transitions"] == 600  # the default 60 s window at 10 Hz: the full cost
    # the default scores misses once per second: about a tenth of the ticks, more where detections are
    assert out["plume_map_ticks"] / 20 < out["plume_map_scorings"] < out["plume_map_ticks"] / 3
    for k in ("plume_map_tick_us", "plume_map_tick_mean_us", "plume_map_exact_tick_mean_us",
              "montecarlo_mission_tick_mean_us", "plume_map_worker_tick_mean_us",
              "plume_map_exact_worker_tick_mean_us", "montecarlo_worker_mission_tick_mean_us"):
        assert out[k] > 0, k
    assert out["plume_map_tick_ratio"] == pytest.approx(
        out["plume_map_tick_mean_us"] / out["montecarlo_mission_tick_mean_us"], rel=1e-2)


def test_the_simulator_floor_runs_each_missions_length_with_a_pilot():
    rows = [{"index": "0", "seed": "3", "t_mission_s": "20.0", "wall_s": "1.0"},
            {"index": "1", "seed": "4", "t_mission_s": "", "wall_s": "2.0"}]  # over time: to T_max
    floor, own = bm.sim_floor(rows, 2)
    assert own == pytest.approx(1.5) and 0 < floor


@pytest.mark.slow
def test_batch_rate_runs_cpt_montecarlos_path_to_the_end():
    # the paper scenario: the path (store, Dask workers, summary) is the same for every --set, and two
    # refined + map missions cost minutes in fresh Dask workers (issue 27's allocator), nothing more to test
    rate, wall, rows = bm.batch_rate(bm.PAPER, 2)
    assert wall > 0 and rate == pytest.approx(2 / wall) and len(rows) == 2
