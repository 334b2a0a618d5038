"""cpt/PlumeTracing-v0 against Gymnasium's API: check_env, the spaces, reset options, bad input."""

from __future__ import annotations

import math
import traceback
import warnings

import gymnasium as gym
import numpy as np
import pytest
from cpt_gym.env import EnvInputError
from gymnasium.utils.env_checker import check_env

import cpt_gym  # noqa: F401  (registers cpt/PlumeTracing-v0)

#: what check_env may say about this environment's spaces (documented in docs/environment.md): the
#: sensors' unbounded values and the action in physical units rather than [-1, 1]
EXPECTED_WARNINGS = ("is infinity", "is -infinity", "symmetric and normalized")


def test_passes_check_env_with_only_the_documented_warnings():
    env = gym.make("cpt/PlumeTracing-v0", sets=["t_max=5"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    other = [str(w.message) for w in caught if not any(e in str(w.message) for e in EXPECTED_WARNINGS)]
    assert not other


def test_action_bounds_come_from_the_scenario():
    env = gym.make("cpt/PlumeTracing-v0", sets=["vehicle.max_speed=2.5"])
    assert env.action_space.low.tolist() == [-math.pi, 0.0]
    assert env.action_space.high.tolist() == [math.pi, 2.5]


def test_observation_is_in_its_space_and_starts_at_home():
    env = gym.make("cpt/PlumeTracing-v0", scenario="moved", sets=["sensors.nav.noise_std=0"])
    obs, info = env.reset(seed=2)
    assert env.observation_space.contains(obs)
    home = env.unwrapped.sim.p.world.start
    assert obs["pose"][:2].tolist() == list(home)
    assert obs["time_since_detection"].tolist() == [0.0]
    assert info == {"seed": 2, "scenario": "moved"}


def test_time_since_detection_counts_up_without_contact_and_resets_on_one():
    """Above every reading nothing is detected: the time grows by one period a step; at 0 every
    positive reading is a detection."""
    env = gym.make("cpt/PlumeTracing-v0", sets=["behaviors.threshold=1e30"])
    env.reset(seed=1)
    for k in range(1, 6):
        obs = env.step(np.array([0.0, 0.0]))[0]
        assert obs["time_since_detection"][0] == pytest.approx(0.1 * k)
    env = gym.make("cpt/PlumeTracing-v0", sets=["behaviors.threshold=0"])  # any reading above 0 is one
    env.reset(seed=1)
    seen = [env.step(np.array([math.pi, 0.0]))[0] for _ in range(30)]
    hits = [o["time_since_detection"][0] == 0.0 for o in seen if o["concentration"][0] > 0.0]
    assert hits and all(hits)


def test_reset_options_override_the_scenario_for_that_episode_only():
    env = gym.make("cpt/PlumeTracing-v0")
    obs, info = env.reset(seed=1, options={"scenario": "moved", "sets": ["t_max=3"]})
    assert info["scenario"] == "moved" and env.unwrapped.sim.p.t_max == 3.0
    env.reset(seed=1)
    assert env.unwrapped.sim.p.t_max == 1000.0


def test_reset_without_seed_draws_the_next_mission_seed_reproducibly():
    a, b = gym.make("cpt/PlumeTracing-v0"), gym.make("cpt/PlumeTracing-v0")
    seeds_a = [a.reset(seed=9)[1]["seed"], a.reset()[1]["seed"], a.reset()[1]["seed"]]
    seeds_b = [b.reset(seed=9)[1]["seed"], b.reset()[1]["seed"], b.reset()[1]["seed"]]
    assert seeds_a == seeds_b and seeds_a[0] == 9 and len(set(seeds_a)) == 3


def _one_line_error(call) -> str:
    """The EnvInputError ``call`` raises: one line, raised by cpt_gym itself (no chained traceback)."""
    with pytest.raises(EnvInputError) as exc:
        call()
    msg = str(exc.value)
    assert msg.startswith("cpt/PlumeTracing-v0: ") and "\n" not in msg and len(msg) < 300
    assert exc.value.__cause__ is None and exc.value.__suppress_context__ or exc.value.__context__ is None
    assert traceback.extract_tb(exc.value.__traceback__)[-1].filename.endswith(("cpt_gym/env.py", "cpt_gym/action.py"))
    return msg


@pytest.mark.parametrize("action, words", [
    ([math.nan, 1.0], "outside the action space"),
    ([0.0, math.inf], "outside the action space"),
    ([0.0, -0.5], "speed 0 .. 4 m/s"),
    ([4.0, 1.0], "heading -3.1416 .. 3.1416 rad"),
    ([1.0], "expected shape (2,)"),
    ([[1.0, 2.0]], "expected shape (2,)"),
    ("north", "expected [heading rad, speed m/s]"),
    (None, "expected shape (2,)"),
])
def test_a_bad_action_is_one_line_naming_what_is_allowed(action, words):
    env = gym.make("cpt/PlumeTracing-v0", disable_env_checker=True)
    env.reset(seed=1)
    assert words in _one_line_error(lambda: env.step(action))
    assert env.step(np.array([0.0, 1.0]))[0]["pose"].shape == (3,)  # the episode goes on


@pytest.mark.parametrize("seed", [-1, 2**32, 1.5, True, "1"])
def test_a_bad_seed_is_one_line(seed):
    env = gym.make("cpt/PlumeTracing-v0")
    assert "expected an integer in 0 .. 4294967295" in _one_line_error(lambda: env.reset(seed=seed))


@pytest.mark.parametrize("options, words", [
    ({"set": ["t_max=3"]}, "unknown key 'set'; allowed ['scenario', 'sets']"),
    ({"sets": "t_max=3"}, "expected a list of 'key=value' strings"),
    ({"sets": ["declare.eps_tt=3"]}, "did you mean 'declare.eps_t'"),
    ({"sets": ["t_max=0"]}, "t_max: 0"),
    ({"scenario": "nosuch"}, "nosuch"),
    ({"sets": ["vehicle.max_speed=2"]}, "options change the action space"),
    (["t_max=3"], "expected a mapping"),
])
def test_bad_options_are_one_line(options, words):
    env = gym.make("cpt/PlumeTracing-v0")
    assert words in _one_line_error(lambda: env.reset(seed=1, options=options))


def test_bad_constructor_arguments_are_one_line():
    assert "did you mean" in _one_line_error(lambda: cpt_gym.env.PlumeTracingEnv(sets=["flow.meen=[1, 0]"]))
    assert "no render mode" in _one_line_error(lambda: cpt_gym.env.PlumeTracingEnv(render_mode="human"))


def test_step_before_reset_and_after_the_end_is_one_line():
    env = cpt_gym.env.PlumeTracingEnv(sets=["t_max=1"])
    assert "call reset()" in _one_line_error(lambda: env.step(np.array([0.0, 1.0])))
    env.reset(seed=1)
    ends = [env.step(np.array([0.0, 1.0]))[3] for _ in range(10)]
    assert ends == [False] * 9 + [True]
    assert "call reset()" in _one_line_error(lambda: env.step(np.array([0.0, 1.0])))


def test_the_environment_is_ros_free():
    """gym.make and an episode's first steps load no rclpy: the environment runs where ROS is not installed."""
    import subprocess
    import sys

    code = ("import sys, gymnasium as gym; e = gym.make('cpt_gym:cpt/PlumeTracing-v0', sets=['t_max=1']); "
            "e.reset(seed=1); e.step([0.0, 1.0]); sys.exit('rclpy' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
