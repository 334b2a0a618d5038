"""``cpt/PlumeTracing-v0``: one mission's world side, stepped by an agent's heading and speed.

The world is the in-process runner's (``cpt_mission.mission``): the scenario's
``cpt_sim.core.pipeline.SimMission`` (flow, filament plume, vehicle, sensors, scoring), built by the
same ``params.sim_params`` and read through the same ``mission.sensing``. The agent takes the place
of the strategy's layers and arbiter, as a runner's *pilot* does, so a seed and an action sequence
give the same episode here as ``Mission(scenario, seed, pilot=...)`` (test_env_equals_runner.py)::

    reset(seed)  -> spin-up, sense t_0                       -> observation_0
    step(a_k)    -> follow a_k for one control period, sense t_{k+1} -> observation_{k+1}, ...

Spaces, reward and termination: docs/environment.md (and :mod:`cpt_gym.observation`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from cpt_gym.action import ENV_ID, EnvInputError, action_space, command
from cpt_gym.observation import Observer, observation_space
from cpt_mission import params as P
from cpt_mission.mission import PILOT, sensing
from cpt_mission.scenario import load_scenario
from cpt_sim.core.pipeline import SimMission

__all__ = ["ENV_ID", "EnvInputError", "PlumeTracingEnv"]

#: what ``reset(options=...)`` accepts: the scenario (a built-in name or a YAML file) and ``--set``-style overrides
OPTIONS = ("scenario", "sets")
_SEED_MAX = 2**32 - 1  # SimParams.seed's bound


def _sets(value: Any, where: str) -> list[str]:
    if isinstance(value, str) or not isinstance(value, Sequence) or not all(isinstance(v, str) for v in value):
        raise EnvInputError(f"{where}: expected a list of 'key=value' strings (like --set), got {value!r:.80}")
    return list(value)


class PlumeTracingEnv(gym.Env):
    """Trace a chemical plume to its source: observe the vehicle's sensors, command heading and speed.

    Parameters
    ----------
    scenario : a built-in scenario's name or a scenario YAML file (``cpt mission --scenario``).
    sets : ``key=value`` overrides, as ``--set`` (e.g. ``["t_max=300", "flow.mean=[1.0, 0.0]"]``).
    render_mode : none (this environment does not render; ``cpt mission --plot`` draws a mission).

    ``reset(seed=..., options={"scenario": ..., "sets": [...]})``: an episode's mission seed is
    ``seed`` (as ``cpt mission --seed``), or the next draw from the environment's generator when
    None; options replace the scenario for that episode only, provided its action bounds stay.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: str = "paper", sets: Sequence[str] = (), render_mode: str | None = None):
        if render_mode is not None:
            raise EnvInputError(f"render_mode {render_mode!r}: this environment has no render mode")
        self._base = (scenario, _sets(sets, "sets"))
        self._scenario = self._load(*self._base)
        self.observation_space = observation_space()
        self.action_space = self._action_space(self._scenario)
        self._low = self.action_space.low.tolist()
        self._high = self.action_space.high.tolist()
        self._sim: SimMission | None = None
        self._ended = True
        self.mission_seed: int | None = None

    @staticmethod
    def _load(scenario: Any, sets: list[str]) -> dict:
        if not isinstance(scenario, str):
            raise EnvInputError(f"scenario: expected a built-in name or a YAML file, got {scenario!r:.80}")
        try:
            return load_scenario(scenario, sets)
        except ValueError as exc:  # ScenarioError, FieldError: already one line naming the key
            raise EnvInputError(str(exc)) from None

    @staticmethod
    def _action_space(scenario: dict) -> spaces.Box:
        return action_space(P.world_params(scenario).vehicle.max_speed)

    @property
    def sim(self) -> SimMission | None:
        """The episode's world side (the truth, the scorer), for tests and tools; None before reset."""
        return self._sim

    # -- the Gymnasium API ----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None):
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                                 or not 0 <= seed <= _SEED_MAX):
            raise EnvInputError(f"seed {seed!r:.40}: expected an integer in 0 .. {_SEED_MAX}")
        scenario = self._episode(options)
        super().reset(seed=None if seed is None else int(seed))
        self.mission_seed = int(seed) if seed is not None else int(self.np_random.integers(0, _SEED_MAX + 1))
        self._sim = SimMission(P.sim_params(scenario, self.mission_seed))
        self._observer = Observer(P.detection_params(scenario))
        self._ended = False
        obs = self._observer(sensing(self._sim.sense()))  # sense() runs the plume's spin-up first
        return obs, {"seed": self.mission_seed, "scenario": scenario["name"]}

    def step(self, action):
        if self._ended:
            raise EnvInputError("step() before reset() or after the episode ended; call reset()")
        heading, speed = command(action, self._low, self._high)
        sim = self._sim
        sim.advance(heading, speed, PILOT)
        tick = sim.sense()
        obs = self._observer(sensing(tick))
        terminated = sim.scorer.t_arrive is not None
        truncated = not terminated and sim.finished(tick.t)
        if terminated or truncated:
            self._ended = True
            return obs, -sim.period, terminated, truncated, {"mission": sim.result()}
        return obs, -sim.period, False, False, {}

    # -- an episode's scenario ------------------------------------------------------------------------
    def _episode(self, options: Mapping[str, Any] | None) -> dict:
        """The episode's scenario: the constructor's, or it with the options applied."""
        if options is None or (isinstance(options, Mapping) and len(options) == 0):
            return self._scenario
        if not isinstance(options, Mapping):
            raise EnvInputError(f"options: expected a mapping with keys {list(OPTIONS)}, got {options!r:.80}")
        unknown = sorted(str(k) for k in options if k not in OPTIONS)
        if unknown:
            raise EnvInputError(f"options: unknown key {unknown[0]!r}; allowed {list(OPTIONS)}")
        base_scenario, base_sets = self._base
        scenario = self._load(options.get("scenario", base_scenario),
                              base_sets + _sets(options.get("sets", ()), "options['sets']"))
        if self._action_space(scenario) != self.action_space:
            raise EnvInputError("options change the action space (vehicle.max_speed); give that scenario to "
                                "gymnasium.make instead")
        return scenario
