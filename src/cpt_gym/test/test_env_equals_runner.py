"""The environment is the runner's world: the same seed and actions give the same episode, tick for tick."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from cpt_gym.observation import Observer

import cpt_gym  # noqa: F401  (registers cpt/PlumeTracing-v0)
from cpt_mission import params as P
from cpt_mission.mission import Mission
from cpt_mission.scenario import load_scenario


def _runner(sets: list[str], seed: int, actions: list[tuple[float, float]]):
    """The in-process runner, its pilot replaying ``actions``: every tick's Sensing, and the mission."""
    seen = []
    replay = iter(actions)

    def pilot(s):
        seen.append(s)
        return next(replay, (0.0, 0.0))  # the last sensed tick (T_max) asks once more; nothing follows it

    m = Mission(load_scenario("paper", sets), seed, trace=True, pilot=pilot)
    m.run()
    return seen, m


def _env_episode(sets: list[str], seed: int, policy):
    """The environment stepped by ``policy(obs)``: observations, true poses, actions, the end flags and info."""
    env = gym.make("cpt/PlumeTracing-v0", sets=sets)
    obs, _ = env.reset(seed=seed)
    sim = env.unwrapped.sim
    observations, truth, actions = [obs], [sim.world.vehicle_state()], []
    while True:
        a = policy(obs)
        actions.append((float(a[0]), float(a[1])))
        obs, reward, terminated, truncated, info = env.step(a)
        observations.append(obs)
        truth.append(sim.world.vehicle_state())
        assert reward == pytest.approx(-0.1)
        if terminated or truncated:
            return observations, truth, actions, terminated, truncated, info


def _compare(observations, truth, seen, m):
    """Tick k: the env's observation is the runner's Sensing (and an Observer fed the runner's
    Sensings builds it whole, time since the last detection included); the true poses are equal."""
    assert len(seen) >= len(observations)
    observer = Observer(P.detection_params(m.scenario))
    for k, (obs, s) in enumerate(zip(observations, seen, strict=False)):
        assert obs["pose"].tolist() == [s.x, s.y, s.yaw], k
        assert obs["current"].tolist() == [s.flow_u, s.flow_v], k
        assert obs["concentration"].tolist() == [s.concentration], k
        assert {key: v.tolist() for key, v in observer(s).items()} == {key: v.tolist() for key, v in obs.items()}, k
        assert (truth[k].x, truth[k].y) == (m.trace.x[k], m.trace.y[k]), k


def test_steering_to_the_source_terminates_on_arrival_at_the_runners_t_arrive():
    """A policy steering from the nav pose to the true source arrives; the runner replaying the same
    actions sees the same Sensing at every tick, the same true track, and scores the arrival at the
    tick the environment terminated."""
    sc = load_scenario("paper")
    sx, sy = sc["source"]

    def to_source(obs):
        x, y, _ = obs["pose"]
        return np.array([math.atan2(sy - y, sx - x), 4.0])

    observations, truth, actions, terminated, truncated, info = _env_episode([], 4, to_source)
    assert terminated and not truncated
    seen, m = _runner([], 4, actions)
    _compare(observations, truth, seen, m)
    assert any(o["time_since_detection"][0] == 0.0 for o in observations[1:])  # it crossed the plume
    t_end = (len(observations) - 1) * 0.1
    assert info["mission"]["t_arrive_s"] == pytest.approx(t_end, abs=1e-9)
    assert m.result()["t_arrive_s"] == info["mission"]["t_arrive_s"]
    assert math.hypot(truth[-1].x - sx, truth[-1].y - sy) <= sc["mission"]["arrival_radius"]
    assert math.hypot(truth[-2].x - sx, truth[-2].y - sy) > sc["mission"]["arrival_radius"]


def test_random_actions_truncate_at_t_max_with_the_runners_mission_json():
    """Random headings and speeds (a fixed sequence) never arrive: the episode truncates at T_max, on
    the runner's last tick, and its mission JSON is the runner's."""
    sets = ["t_max=20", "flow.mean=[1.0, 0.5]"]
    env = gym.make("cpt/PlumeTracing-v0", sets=sets)
    env.action_space.seed(3)
    fixed = [env.action_space.sample() for _ in range(400)]
    it = iter(fixed)
    observations, truth, actions, terminated, truncated, info = _env_episode(sets, 11, lambda obs: next(it))
    assert truncated and not terminated
    assert len(actions) == 200  # T_max / control period
    seen, m = _runner(sets, 11, actions)
    assert len(seen) == len(observations)  # the runner senses t_0 .. T_max, as the episode observes them
    _compare(observations, truth, seen, m)
    runner = m.result()
    assert runner.pop("strategy") == "pilot" and runner.pop("method") is None
    assert info["mission"] == runner
    assert info["mission"]["active_ticks"] == {"pilot": 200}


def test_same_seed_same_episode_other_seed_another():
    env = gym.make("cpt/PlumeTracing-v0", sets=["t_max=5"])
    a = np.array([1.0, 2.0])

    def episode(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(30):
            out.append(env.step(a)[0])
        return np.concatenate([np.concatenate(list(o.values())) for o in out])

    assert np.array_equal(episode(5), episode(5))
    assert not np.array_equal(episode(5), episode(6))
