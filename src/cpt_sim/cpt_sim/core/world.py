"""The simulated world: flow, plume, vehicle and sensors stepped together at dt (paper: 0.01 s).

One seeded object, no global state::

    w = World(WorldParams(), np.random.default_rng(7))
    w.spin_up()                    # params.spin_up_s of flow + plume, vehicle frozen; then t = 0
    w.set_command(heading_rad, speed_mps)
    w.advance(0.1)                 # round(0.1 / dt) steps, following the last command
    r = w.readings()               # sample-and-hold sensor values with their stamps

Randomness: the constructor derives three independent child generators from ``rng`` (flow:
corner noise; plume: dispersion and releases; sensors: their noise) and fills normal buffers
from them; the numba kernels only read those buffers. Same seed ⇒ bit-identical state; worlds
never share RNG state; the flow does not depend on the plume parameters, and neither depends on
the vehicle's path, the sensor settings or how ``advance`` calls chunk the time (test_world).
"""

from __future__ import annotations

import math

import numpy as np

from cpt_sim.core import kernels as kn
from cpt_sim.core import sensors as sensors_mod
from cpt_sim.core import vehicle as vehicle_mod
from cpt_sim.core.flow import FlowField
from cpt_sim.core.params import WorldParams
from cpt_sim.core.plume import Plume
from cpt_sim.core.sensors import Readings
from cpt_sim.core.vehicle import VehicleState

__all__ = ["World", "Readings", "VehicleState"]

_run_steps = kn.run_steps

_BUF = 1 << 16
_TWO_PI = 2.0 * math.pi


class World:
    """Flow field + filament plume + kinematic vehicle + sensors.

    Parameters
    ----------
    params : WorldParams
    rng : numpy.random.Generator; consumed once here (two child seeds and the initial state).
    """

    def __init__(self, params: WorldParams, rng: np.random.Generator):
        if not isinstance(params, WorldParams):
            raise ValueError(f"params must be a WorldParams, got {type(params).__name__}")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.params = params
        self._dt = float(params.dt)
        seeds = rng.integers(0, 2**63 - 1, size=(3, 4))
        self._env_rng = np.random.default_rng(seeds[0])
        self._sens_rng = np.random.default_rng(seeds[1])
        self._flow_rng = np.random.default_rng(seeds[2])
        dt = params.dt
        self.flow = FlowField(params.area, params.flow, dt, self._flow_rng)
        self.plume = Plume(params.area, params.plume, params.flow.mean, dt)
        self.P = np.zeros(kn.N_P)
        self.IP = np.zeros(kn.N_IP, dtype=np.int64)
        self.P[kn.P_DT] = dt
        self.flow.fill_params(self.P, self.IP)
        self.plume.fill_params(self.P, self.IP)  # after the flow's (IP_ADV_EVERY default)
        vehicle_mod.fill_params(params.vehicle, self.P, self.IP)
        sensors_mod.fill_params(params.sensors, dt, self.P, self.IP)
        self.IS = np.zeros(kn.N_S, dtype=np.int64)
        self.FS = np.zeros(kn.N_F)
        self.IS[kn.S_ACTIVE] = 1
        self.FS[kn.F_VX_: kn.F_VX_ + 3] = (params.start[0], params.start[1], _wrap(params.start_yaw))
        self.FS[kn.F_CMD] = _wrap(params.start_yaw)
        self.buf = self._env_rng.standard_normal(max(_BUF, 8 * self.plume.capacity))
        self.sbuf = self._sens_rng.standard_normal(_BUF // 4)
        self.fbuf = self._flow_rng.standard_normal(_BUF // 4)
        rate = params.plume.release_rate
        if rate > 0:
            e = 0.5 * (self.buf[0] ** 2 + self.buf[1] ** 2)
            self.IS[kn.S_BIDX] = 2
            self.FS[kn.F_TNEXT] = e / rate
        else:
            self.FS[kn.F_TNEXT] = np.inf
        self._spun_up = False
        self._sample_all()

    # ---- time -------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Mission time, s (0 after :meth:`spin_up`)."""
        k, k0 = self.IS[kn.S_K: kn.S_K0 + 1].tolist()
        return (k - k0) * self._dt

    @property
    def dt(self) -> float:
        return self.params.dt

    def spin_up(self) -> None:
        """Run ``params.spin_up_s`` of flow and plume with the vehicle frozen at its start pose and
        the sensors idle; then mission time restarts at 0 and all sensors sample."""
        if self._spun_up or self.IS[kn.S_K] != 0:
            raise RuntimeError("spin_up() must be called once, before advance()")
        self._spun_up = True
        self.IS[kn.S_ACTIVE] = 0
        self._run(self.params.steps(self.params.spin_up_s))
        self.IS[kn.S_ACTIVE] = 1
        self.IS[kn.S_K0] = self.IS[kn.S_K]
        self.FS[kn.F_T] = 0.0
        self._sample_all()

    def advance(self, duration_s: float) -> int:
        """Advance ``round(duration_s / dt)`` steps following the last command; returns the steps."""
        if not duration_s >= 0.0:
            raise ValueError(f"duration_s must be >= 0, got {duration_s!r}")
        n = int(round(duration_s / self._dt))
        self._run(n)
        return n

    def set_command(self, heading_rad: float, speed_mps: float) -> None:
        """Heading (rad, ENU yaw) and speed (m/s, clipped to [0, max_speed]) for the guidance."""
        h = float(heading_rad)
        s = float(speed_mps)
        if not (math.isfinite(h) and math.isfinite(s)):
            raise ValueError(f"command must be finite, got heading={heading_rad!r}, speed={speed_mps!r}")
        self.FS[kn.F_CMD: kn.F_CMD + 2] = ((h + math.pi) % _TWO_PI - math.pi, s)

    def _run(self, n: int) -> None:
        stalled = 0
        while n > 0:
            done, code = _run_steps(n, self.P, self.IP, self.IS, self.FS, self.flow.G, self.flow.W,
                                    self.flow.N, self.flow.NM, self.plume.F, self.fbuf, self.buf, self.sbuf)
            n -= done
            if code == kn.DONE:
                break
            stalled = stalled + 1 if done == 0 else 0
            if stalled > 2:  # buffers are sized so this cannot happen; fail loudly rather than spin
                raise RuntimeError(f"simulation kernel made no progress (code {code})")
            if code == kn.NEED_NORMALS:
                self._refill()
            elif code == kn.NEED_CAPACITY:
                self.plume.grow(int(self.IS[kn.S_N]))
                if self.buf.shape[0] < 8 * self.plume.capacity:
                    self._refill(8 * self.plume.capacity)

    def _refill(self, size: int | None = None) -> None:
        """Keep the unread tail, append fresh normals (the consumed stream is the generator's in order)."""
        for buf_name, idx_slot, rng in (("buf", kn.S_BIDX, self._env_rng), ("sbuf", kn.S_SIDX, self._sens_rng),
                                        ("fbuf", kn.S_FIDX, self._flow_rng)):
            old = getattr(self, buf_name)
            i = int(self.IS[idx_slot])
            if buf_name == "buf" and size is not None and size > old.shape[0]:
                new = np.empty(size)
            elif i < old.shape[0] // 2:
                continue
            else:
                new = old
            rem = old.shape[0] - i
            new[:rem] = old[i:].copy()
            rng.standard_normal(out=new[rem:])
            setattr(self, buf_name, new)
            self.IS[idx_slot] = 0

    def _sample_all(self) -> None:
        if self.IS[kn.S_SIDX] + 24 > self.sbuf.shape[0]:
            self._refill()
        kn.sample_sensors(7, self.P, self.IS, self.FS, self.flow.G, self.plume.F, self.sbuf)

    # ---- observation ------------------------------------------------------------------------
    def readings(self) -> Readings:
        """Latest (sample-and-hold) sensor values with their stamps, at mission time ``t``."""
        return sensors_mod.readings_from(self.FS)

    def correct_pose(self, x: float, y: float, vx: float, vy: float) -> None:
        """Move the true vehicle to (x, y) m with ground velocity (vx, vy) m/s, once per control tick.

        The obstacle model (:mod:`cpt_sim.core.obstacles`) corrects the kernel's free motion after each
        tick; the navigation reading moves with the vehicle (its noise offset is kept).
        """
        FS = self.FS
        dx, dy = x - FS[kn.F_VX_], y - FS[kn.F_VX_ + 1]
        FS[kn.F_VX_], FS[kn.F_VX_ + 1] = x, y
        FS[kn.F_VX_ + 4], FS[kn.F_VX_ + 5] = vx, vy
        FS[kn.F_RD + kn.RD_NAV] += dx
        FS[kn.F_RD + kn.RD_NAV + 1] += dy

    def vehicle_state(self) -> VehicleState:
        """True (x, y, yaw, vx, vy): m, rad ENU, ground velocity m/s."""
        s = self.FS[kn.F_VX_: kn.F_VX_ + 6].tolist()
        return VehicleState(s[0], s[1], s[2], s[4], s[5])

    def flow_at(self, xs, ys) -> tuple[np.ndarray, np.ndarray]:
        """True water velocity (u, v), m/s, at points (broadcast shapes), bilinear on the grid."""
        return self.flow.velocity_at(self.P, xs, ys)

    def concentration_at(self, xs, ys) -> np.ndarray:
        """True concentration at points (broadcast shapes); form per ``PlumeParams.concentration_form``."""
        xs = np.asarray(xs, dtype=np.float64)
        ys = np.asarray(ys, dtype=np.float64)
        shape = np.broadcast_shapes(xs.shape, ys.shape)
        xb = np.ascontiguousarray(np.broadcast_to(xs, shape)).ravel()
        yb = np.ascontiguousarray(np.broadcast_to(ys, shape)).ravel()
        out = np.empty(xb.shape[0])
        kn.concentration_points(self.P, self.plume.F, int(self.IS[kn.S_N]), int(self.IS[kn.S_K]), xb, yb, out)
        return out.reshape(shape)

    def filaments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Views (x, y, R²) of the live filaments (m, m, m²); valid until the next advance — copy to keep."""
        n = int(self.IS[kn.S_N])
        kn.filament_r2(self.P, self.plume.F, n, int(self.IS[kn.S_K]), self.plume.r2)
        return self.plume.F[0, :n], self.plume.F[1, :n], self.plume.r2[:n]

    @property
    def n_filaments(self) -> int:
        return int(self.IS[kn.S_N])

    def stats(self) -> dict:
        """Counters since construction: released, removed, dropped, mean residence of removed (s)."""
        removed = int(self.IS[kn.S_REMOVED])
        return {"released": int(self.IS[kn.S_RELEASED]), "removed": removed, "dropped": int(self.IS[kn.S_DROPPED]),
                "mean_residence_s": float(self.FS[kn.F_AGE_SUM] / removed) if removed else float("nan"),
                "live": self.n_filaments}

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Copies of the full state (for determinism checks and snapshots)."""
        n = int(self.IS[kn.S_N])
        return {"G": self.flow.G.copy(), "N": self.flow.N.copy(), "F": self.plume.F[:, :n].copy(),
                "IS": self.IS.copy(), "FS": self.FS.copy()}


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)
