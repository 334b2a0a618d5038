"""cpt_gym.policy, ROS-free: a policy layer feeds its policy the environment's observation and follows
its action through the environment's check (the whole mission: tests/test_policy_layer.py)."""

from __future__ import annotations

import math

import pytest
from cpt_gym.action import EnvInputError
from cpt_gym.observation import Observer
from cpt_gym.policy import PolicyParams, policy_layer

from cpt_ros.types import Sensing


def _sensings(n: int) -> list[Sensing]:
    return [Sensing(0.1 * k, 10.0 + k, -3.0, 0.2, 1.9, 0.1, 4.0 if k % 7 == 3 else 0.5) for k in range(n)]


def test_the_policy_gets_the_observers_observation_and_its_action_is_the_command():
    seen = []

    def policy(obs):
        seen.append({k: v.tolist() for k, v in obs.items()})
        return [obs["pose"][2] - 1.0, 1.5]

    layer = policy_layer("probe", policy)(PolicyParams())
    observer = Observer(PolicyParams().detection)
    for s in _sensings(30):
        c = layer.step(s)
        assert (c.behavior, c.active, c.heading, c.speed) == ("probe", True, s.yaw - 1.0, 1.5)
    assert seen == [{k: v.tolist() for k, v in observer(s).items()} for s in _sensings(30)]


def test_an_action_the_env_refuses_stops_the_layer_with_the_envs_line():
    layer = policy_layer("probe", lambda obs: [math.nan, 1.0])(PolicyParams(max_speed=3.0))
    with pytest.raises(EnvInputError, match=r"^cpt/PlumeTracing-v0: action \[nan, 1.0\] is outside the action "
                                            r"space: heading -3.1416 .. 3.1416 rad, speed 0 .. 3 m/s"):
        layer.step(_sensings(1)[0])


def test_a_policy_with_memory_is_reset_by_every_new_layer():
    class Counter:
        def __init__(self):
            self.n = 0

        def reset(self):
            self.n = 0

        def __call__(self, obs):
            self.n += 1
            return [0.0, 1.0]

    policy = Counter()
    cls = policy_layer("probe", policy)
    first = cls(PolicyParams())
    for s in _sensings(5):
        first.step(s)
    assert policy.n == 5
    cls(PolicyParams())  # the next mission's layer
    assert policy.n == 0


def test_a_policy_must_be_callable():
    with pytest.raises(TypeError, match="the policy must be callable"):
        policy_layer("probe", "pkg.module:act")
