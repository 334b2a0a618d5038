"""`cpt bench --only gym`: the Gymnasium environment's rates and the runner's tick, from one run."""

import pytest

from cpt_bringup.bench import gym as bg


def test_the_registry_has_the_gym_keys():
    from cpt_bringup.cli.bench import modules

    keys = {k for _, mod in modules(["gym"]) for k in mod.KEYS}
    assert keys == {"gym_steps_per_s", "gym_vec8_steps_per_s", "gym_step_over_runner_tick"}


def test_the_figures_are_consistent_with_each_other():
    out = bg.run(quick=True)
    assert set(bg.KEYS) <= out.keys()
    assert out["gym_steps_per_s"] == pytest.approx(1e6 / out["gym_step_us"], rel=1e-3)
    assert out["gym_step_over_runner_tick"] == pytest.approx(out["gym_step_us"] / out["gym_runner_tick_us"], rel=1e-2)
    assert out["gym_vec8_steps_per_s"] > 0 and out["gym_async_vec8_steps_per_s"] > 0
    assert out["gym_filaments"] > 100 and out["gym_normal_ns"] > 0  # a spun-up plume, a measured draw
    assert out["gym_steps"] == 2000 and 0 <= out["gym_load_start"] and 0 <= out["gym_load_end"]
