"""cpt_gym: the Gymnasium front end of cpt (docs/environment.md).

Importing it registers ``cpt/PlumeTracing-v0``::

    import gymnasium as gym
    import cpt_gym  # noqa: F401  (or gym.make("cpt_gym:cpt/PlumeTracing-v0"))

    env = gym.make("cpt/PlumeTracing-v0", scenario="paper", sets=["t_max=300"])
    obs, info = env.reset(seed=1)
"""

from __future__ import annotations

import gymnasium

# ENV_ID from cpt_gym.action, not cpt_gym.env: a policy layer (cpt_gym.policy) is imported while
# cpt_mission builds its layer registry, before cpt_gym.env's imports of cpt_mission can run
from cpt_gym.action import ENV_ID

__all__ = ["ENV_ID"]

if ENV_ID not in gymnasium.registry:
    # no max_episode_steps: the scenario's T_max truncates (the scorer's rule), whatever its value
    gymnasium.register(id=ENV_ID, entry_point="cpt_gym.env:PlumeTracingEnv")
