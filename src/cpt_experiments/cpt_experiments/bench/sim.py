"""Benchmark of the simulator core (cpt_sim.core.world) against a per-filament Python loop.

Keys: ``sim_step_us`` — wall µs per 0.01 s step at the steady filament count, in the mission
runner's pattern (set_command + advance(0.1) + readings per control tick); ``sim_realtime_factor``
— dt / that; ``sim_speedup_vs_loop`` — the loop reference's µs per step / ``sim_step_us``.
Each figure is the best of 3 repetitions (the machine is shared). Detail keys: both patterns,
spin-up wall time, first-call (compile or cache load) time,
and the projected wall time of 1000 Monte Carlo missions on 2 cores (simulator only).

The reference (:class:`LoopReference`) is what pompy does: one Python object per filament, a
Python loop per step, no numpy vectorisation, same model and parameters as the world, started
from the world's own state.
"""

from __future__ import annotations

import math
import random
import time

import numpy as np

KEYS = ["sim_step_us", "sim_realtime_factor", "sim_speedup_vs_loop"]


class _Puff:
    __slots__ = ("x", "y", "k_rel")

    def __init__(self, x: float, y: float, k_rel: float):
        self.x, self.y, self.k_rel = x, y, k_rel


class LoopReference:
    """Straightforward per-filament Python loop of the same model (flow grid in nested lists)."""

    def __init__(self, world, seed: int = 0):
        from cpt_sim.core import kernels as kn

        p = world.params
        self.rnd = random.Random(seed)
        P = world.P
        self.dt = p.dt
        self.gx0, self.gy0, self.dx, self.dy = P[kn.P_GX0], P[kn.P_GY0], P[kn.P_DX], P[kn.P_DY]
        self.area = (p.area.x[0], p.area.x[1], p.area.y[0], p.area.y[1])
        self.src = p.plume.source
        self.rate, self.sigma = p.plume.release_rate, p.plume.sigma
        self.flow_every, self.disp_every = int(world.IP[kn.IP_FLOW_EVERY]), int(world.IP[kn.IP_DISP_EVERY])
        self.h = P[kn.P_H_FLOW]
        self.mean = p.flow.mean
        self.K = (p.flow.K_x, p.flow.K_y)
        self.phi = world.flow.NM[0].tolist()
        self.chol = world.flow.NM[1].tolist()
        self.noise = world.flow.N.tolist()
        self.u = world.flow.G[0].tolist()
        self.v = world.flow.G[1].tolist()
        x, y, _ = world.filaments()
        k_rel = world.plume.F[2, : x.size]
        self.puffs = [_Puff(float(a), float(b), float(c)) for a, b, c in zip(x, y, k_rel, strict=True)]
        self.k = int(world.IS[kn.S_K])
        self.t_next = self.k * self.dt + self.rnd.expovariate(self.rate)

    def _interp(self, x: float, y: float) -> tuple[float, float]:
        nx, ny = len(self.u) - 1, len(self.u[0]) - 1
        fx = min(max((x - self.gx0) / self.dx, 0.0), nx)
        fy = min(max((y - self.gy0) / self.dy, 0.0), ny)
        i, j = min(int(fx), nx - 1), min(int(fy), ny - 1)
        a, b = fx - i, fy - j
        u, v = self.u, self.v
        uu = (1 - a) * (1 - b) * u[i][j] + a * (1 - b) * u[i + 1][j] + (1 - a) * b * u[i][j + 1] + a * b * u[i + 1][j + 1]
        vv = (1 - a) * (1 - b) * v[i][j] + a * (1 - b) * v[i + 1][j] + (1 - a) * b * v[i][j + 1] + a * b * v[i + 1][j + 1]
        return uu, vv

    def _flow_update(self) -> None:
        g = self.rnd.gauss
        ph, ch = self.phi, self.chol
        for c in self.noise:
            n1, n2 = g(0.0, 1.0), g(0.0, 1.0)
            x1, x2 = c
            c[0] = ph[0][0] * x1 + ph[0][1] * x2 + ch[0][0] * n1
            c[1] = ph[1][0] * x1 + ph[1][1] * x2 + ch[1][0] * n1 + ch[1][1] * n2
        nx, ny = len(self.u), len(self.u[0])
        for comp, m, base in ((self.u, self.mean[0], 0), (self.v, self.mean[1], 4)):
            c00, c10, c01, c11 = (m + self.noise[base + q][0] for q in range(4))
            for i in range(nx):
                r = i / (nx - 1)
                comp[i][0] = c00 + r * (c10 - c00)
                comp[i][ny - 1] = c01 + r * (c11 - c01)
            for j in range(ny):
                s = j / (ny - 1)
                comp[0][j] = c00 + s * (c01 - c00)
                comp[nx - 1][j] = c10 + s * (c11 - c10)
        u, v, dx, dy = self.u, self.v, self.dx, self.dy
        kx, ky = 0.5 * self.K[0] / dx**2, 0.5 * self.K[1] / dy**2
        du = [[0.0] * ny for _ in range(nx)]
        dv = [[0.0] * ny for _ in range(nx)]
        for i in range(1, nx - 1):
            for j in range(1, ny - 1):
                uc, vc = u[i][j], v[i][j]
                du[i][j] = (-uc * (u[i + 1][j] - u[i - 1][j]) / (2 * dx) - vc * (u[i][j + 1] - u[i][j - 1]) / (2 * dy)
                            + kx * (u[i + 1][j] - 2 * uc + u[i - 1][j]) + ky * (u[i][j + 1] - 2 * uc + u[i][j - 1]))
                dv[i][j] = (-uc * (v[i + 1][j] - v[i - 1][j]) / (2 * dx) - vc * (v[i][j + 1] - v[i][j - 1]) / (2 * dy)
                            + kx * (v[i + 1][j] - 2 * vc + v[i - 1][j]) + ky * (v[i][j + 1] - 2 * vc + v[i][j - 1]))
        for i in range(1, nx - 1):
            for j in range(1, ny - 1):
                u[i][j] += self.h * du[i][j]
                v[i][j] += self.h * dv[i][j]

    def step(self) -> None:
        if self.k % self.flow_every == 0:
            self._flow_update()
        kick = (self.k + 1) % self.disp_every == 0
        x0, x1, y0, y1 = self.area
        dt, g = self.dt, self.rnd.gauss
        live = []
        for p in self.puffs:
            u, v = self._interp(p.x, p.y)
            p.x += u * dt
            p.y += v * dt
            if kick:
                s = self.sigma * math.sqrt(min(self.k + 1 - p.k_rel, self.disp_every) * dt)
                p.x += s * g(0.0, 1.0)
                p.y += s * g(0.0, 1.0)
            if x0 <= p.x <= x1 and y0 <= p.y <= y1:
                live.append(p)
        self.k += 1
        while self.t_next <= self.k * dt:
            live.append(_Puff(self.src[0], self.src[1], float(self.k)))
            self.t_next += self.rnd.expovariate(self.rate)
        self.puffs = live


def _world(seed: int):
    from cpt_sim.core.params import WorldParams
    from cpt_sim.core.world import World

    return World(WorldParams(), np.random.default_rng(seed))


def run(quick: bool = False) -> dict:
    t0 = time.perf_counter()
    w = _world(0)
    w.advance(0.1)  # compiles (fresh clone) or loads the on-disk cache
    first_call = time.perf_counter() - t0

    w = _world(1)
    t0 = time.perf_counter()
    w.spin_up()
    spin_wall = time.perf_counter() - t0
    dt = w.dt

    # Best of 3 repetitions of each pattern: the machine is shared, the minimum is the cost.
    reps = 3
    # Pattern 1: one long advance.
    long_s = 20.0 if quick else 100.0
    long_us = math.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        w.advance(long_s)
        long_us = min(long_us, (time.perf_counter() - t0) / w.params.steps(long_s) * 1e6)

    # Pattern 2: the mission runner's control tick.
    ticks = 200 if quick else 1000
    tick_us = math.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        for k in range(ticks):
            w.set_command(math.pi + 0.3 * math.sin(0.01 * k), 2.0)
            w.advance(0.1)
            w.readings()
        tick_us = min(tick_us, (time.perf_counter() - t0) / (ticks * w.params.steps(0.1)) * 1e6)
    n_fil = w.n_filaments

    ref = LoopReference(w)
    n_ref = 30 if quick else 100
    loop_us = math.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(n_ref):
            ref.step()
        loop_us = min(loop_us, (time.perf_counter() - t0) / n_ref * 1e6)

    step_us = max(tick_us, long_us)
    mission_wall = spin_wall + 400.0 / dt * step_us * 1e-6
    return {
        "sim_step_us": round(step_us, 3),
        "sim_realtime_factor": round(dt / (step_us * 1e-6), 1),
        "sim_speedup_vs_loop": round(loop_us / step_us, 1),
        "sim_step_us_long_advance": round(long_us, 3),
        "sim_step_us_control_tick": round(tick_us, 3),
        "sim_loop_reference_step_us": round(loop_us, 1),
        "sim_filaments": n_fil,
        "sim_loop_filaments": len(ref.puffs),
        "sim_spin_up_wall_s": round(spin_wall, 3),
        "sim_first_call_s": round(first_call, 3),
        "sim_montecarlo_1000_on_2_cores_s": round(1000 * mission_wall / 2, 1),
    }
