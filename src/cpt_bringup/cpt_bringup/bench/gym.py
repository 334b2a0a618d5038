"""Benchmark of the Gymnasium environment ``cpt/PlumeTracing-v0`` (cpt_gym; docs/environment.md).

Keys:

* ``gym_steps_per_s`` — env steps per wall second of one environment as ``gymnasium.make`` gives it
  (its checker and order wrappers included), stepped inside episodes of the paper scenario with a
  precomputed action sequence (the agent costs nothing); the best of 16 windows of 1000 steps, the
  machine being shared. One process, one core.
* ``gym_vec8_steps_per_s`` — env steps per wall second (8 × vector steps) of
  ``gymnasium.make_vec(..., num_envs=8, vectorization_mode="sync")``, autoreset included.
* ``gym_step_over_runner_tick`` — one env step's wall time over the in-process runner's mean tick
  (``Mission.tick`` over a whole mission: the paper scenario, seed 1, every layer and the arbiter; best
  of 3), measured in the same run.

Detail keys: the raw environment (``env.unwrapped``), the async vector of 8 (8 processes on this
machine's cores), the CPU-time rate of one env, the reset (spin-up) time, where a step's time goes
(the world side's advance — ten 0.01 s steps, the normals they draw included — and sense, the wire
conversions), the live filaments, the cost of one of the world's normals (numpy's
``Generator.standard_normal``), and the machine's 1-minute load before and after.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

KEYS = ["gym_steps_per_s", "gym_vec8_steps_per_s", "gym_step_over_runner_tick"]
SEED = 1
REPS = 3


def _actions(n: int) -> list[np.ndarray]:
    """A slow circle at 2 m/s (stays near home, in the plume's area, for ~1000 steps a lap)."""
    return [np.array([((0.006 * k + math.pi) % (2 * math.pi)) - math.pi, 2.0]) for k in range(n)]


def _runner_tick_us() -> float:
    """The runner's mean wall µs per tick over a whole mission (the mean, as the env's rate is: the
    world's buffer refills, ~1 ms every ~80 ticks, count in both)."""
    from cpt_mission.mission import Mission
    from cpt_mission.scenario import load_scenario

    best = math.inf
    for _ in range(REPS):
        m = Mission(load_scenario("paper", []), SEED)
        ticks = 0
        t0 = time.perf_counter()
        while m.tick():
            ticks += 1
        best = min(best, (time.perf_counter() - t0) / (ticks + 1) * 1e6)
    return best


def _step_rate(env, actions, n: int, windows: int) -> tuple[float, float]:
    """(best wall µs, best CPU µs) per step over ``windows`` windows of ``n`` steps, 8 windows an
    episode (seed 1, ``actions`` in order: the same episodes every run): the machine is shared, so the
    quietest window is the closest to the cost of a step."""
    wall = cpu = math.inf
    step = env.step
    for w in range(windows):
        if w % 8 == 0:
            env.reset(seed=SEED)
        t0, c0 = time.perf_counter(), time.process_time()
        for a in actions[(w % 8) * n: (w % 8 + 1) * n]:
            step(a)
        wall = min(wall, (time.perf_counter() - t0) / n * 1e6)
        cpu = min(cpu, (time.process_time() - c0) / n * 1e6)
    return wall, cpu


def _vec_rate(mode: str, n_steps: int) -> float:
    import gymnasium as gym

    vec = gym.make_vec("cpt/PlumeTracing-v0", num_envs=8, vectorization_mode=mode)
    try:
        batch = np.stack(_actions(8))
        vec.reset(seed=SEED)
        vec.step(batch)
        best = math.inf
        for _ in range(REPS):
            t0 = time.perf_counter()
            for _ in range(n_steps):
                vec.step(batch)
            best = min(best, time.perf_counter() - t0)
    finally:
        vec.close()
    return 8 * n_steps / best


def _parts_us(n: int) -> dict:
    """Where one step's time goes: the world side's advance (ten 0.01 s steps) and sense, the Sensing."""
    from cpt_gym.env import PlumeTracingEnv

    from cpt_mission.mission import PILOT, sensing

    env = PlumeTracingEnv()
    env.reset(seed=SEED)
    sim = env.sim
    tick = sim.sense()
    out = {}
    for name, call in (("advance", lambda: sim.advance(1.0, 2.0, PILOT)), ("sense", sim.sense),
                       ("sensing", lambda: sensing(tick))):
        best = math.inf
        for _ in range(8):  # the quietest of 8 windows, as the steps
            t0 = time.perf_counter()
            for _ in range(n // 4):
                call()
            best = min(best, (time.perf_counter() - t0) / (n // 4) * 1e6)
        out[name] = best
    out["filaments"] = sim.world.n_filaments
    # the world's normals (2 a filament a dispersion kick, one kick a tick): numpy's generator, the
    # stream the plume is defined by, so an exact step cannot draw them any cheaper
    rng, buf = np.random.default_rng(SEED), np.empty(1 << 16)
    best = math.inf
    for _ in range(REPS):
        t0 = time.perf_counter()
        rng.standard_normal(out=buf)
        best = min(best, (time.perf_counter() - t0) / buf.size * 1e9)
    out["normal_ns"] = best
    return out


def run(quick: bool = False) -> dict:
    import gymnasium as gym

    import cpt_gym  # noqa: F401  (registers cpt/PlumeTracing-v0)

    load_start = os.getloadavg()[0]
    n, windows = (500, 4) if quick else (1000, 16)  # steps a window; 8 windows an episode (< T_max)
    env = gym.make("cpt/PlumeTracing-v0")
    t0 = time.perf_counter()
    env.reset(seed=SEED)  # the first also loads the numba cache
    first_reset = time.perf_counter() - t0
    t0 = time.perf_counter()
    env.reset(seed=SEED + 1)
    reset_s = time.perf_counter() - t0
    actions = _actions(8 * n)
    wrapped_us, wrapped_cpu_us = _step_rate(env, actions, n, windows)
    raw_us, _ = _step_rate(env.unwrapped, actions, n, windows)
    tick_us = _runner_tick_us()
    vec_steps = 200 if quick else 1000
    vec8 = _vec_rate("sync", vec_steps)
    vec8_async = _vec_rate("async", vec_steps)
    parts = _parts_us(n)
    return {
        "gym_steps_per_s": round(1e6 / wrapped_us),
        "gym_vec8_steps_per_s": round(vec8),
        "gym_step_over_runner_tick": round(wrapped_us / tick_us, 3),
        "gym_step_us": round(wrapped_us, 2),
        "gym_steps_per_cpu_s": round(1e6 / wrapped_cpu_us),
        "gym_raw_steps_per_s": round(1e6 / raw_us),
        "gym_async_vec8_steps_per_s": round(vec8_async),
        "gym_runner_tick_us": round(tick_us, 2),
        "gym_world_advance_us": round(parts["advance"], 2),
        "gym_world_sense_us": round(parts["sense"], 2),
        "gym_sensing_us": round(parts["sensing"], 2),
        "gym_filaments": parts["filaments"],
        "gym_normal_ns": round(parts["normal_ns"], 2),
        "gym_reset_ms": round(reset_s * 1e3, 1),
        "gym_first_reset_s": round(first_reset, 3),
        "gym_steps": n * windows,
        "gym_load_start": round(load_start, 2),
        "gym_load_end": round(os.getloadavg()[0], 2),
    }
