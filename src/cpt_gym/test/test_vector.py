"""gymnasium.make_vec, synchronous and asynchronous: each sub-environment is the single environment of its seed."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cpt_gym  # noqa: F401  (registers cpt/PlumeTracing-v0)

SETS = ["t_max=1"]  # 10 steps an episode, so the vector's autoreset is reached


def _single(seed: int, actions) -> list[np.ndarray]:
    env = gym.make("cpt/PlumeTracing-v0", sets=SETS)
    obs, _ = env.reset(seed=seed)
    out = [obs["pose"]]
    for a in actions:
        obs, _, term, trunc, _ = env.step(a)
        out.append(obs["pose"])
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_sub_envs_equal_the_single_env_of_their_seed_and_autoreset(mode):
    vec = gym.make_vec("cpt/PlumeTracing-v0", num_envs=2, vectorization_mode=mode, sets=SETS)
    try:
        actions = np.array([[0.5, 1.0], [-2.0, 3.0]])
        obs, info = vec.reset(seed=7)
        assert obs["pose"].shape == (2, 3) and obs["current"].shape == (2, 2)
        assert list(info["seed"]) == [7, 8]
        poses, ends = [obs["pose"]], []
        for _ in range(11):
            obs, reward, term, trunc, _ = vec.step(actions)
            poses.append(obs["pose"])
            ends.append(trunc.tolist())
        assert reward.tolist() == [-0.1, -0.1] or reward.tolist() == [0.0, 0.0]
        assert ends[9] == [True, True] and not any(any(e) for e in ends[:9])
        for i, seed in enumerate((7, 8)):
            want = _single(seed, [actions[i]] * 10)
            assert [p[i].tolist() for p in poses[:11]] == [w.tolist() for w in want]
    finally:
        vec.close()
