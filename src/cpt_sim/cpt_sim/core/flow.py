"""Stochastic flow field after Farrell, Murlis, Long, Li & Cardé (2002), Sec. 3, as pompy does it.

A coarse grid of nodes covering the area (Δ ≈ 5 m; 21×21 over 100×100 m) plus a ghost ring one
Δ outside it. The interior obeys

    ∂u/∂t = −u u_x − v u_y + ½K_x u_xx + ½K_y u_yy      (same for v),

explicit Euler in time, centred differences in space. The ghost ring is the boundary condition:
its four corners carry mean + coloured noise (8 channels: u and v at 4 corners), the edges are
linear between them. Each channel is the output x₁ of H(s) = G ω²/(s² + 2ζω s + ω²) driven by
white noise, i.e. the SDE

    dx₁ = x₂ dt,    dx₂ = (−ω² x₁ − 2ζω x₂) dt + b dW,    b = G·√dt_ref·ω².

The authors' code integrates x += dt·(A x + B n), n ~ N(0, 1), with B = (0, Gω²): that is the
Euler–Maruyama scheme of this SDE with gain G·√dt, so its meander amplitude depends on dt.
We keep their amplitude at their step (dt_ref = 0.01 s: corner std b/√(4ζω³) ≈ 1.41 m/s for the
large meander) but integrate the SDE *exactly* over the update interval h (Van Loan's method:
x ← Φ x + L n with Φ = e^{Ah}, L Lᵀ = ∫₀ʰ e^{As} B Bᵀ e^{Aᵀs} ds), so the noise has the same law
for any h, and it starts from its stationary distribution (no 1/(ζω) = 50 s transient).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from cpt_sim.core import kernels as kn
from cpt_sim.core.params import AreaParams, FlowParams


def noise_transition(flow: FlowParams, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discrete transition of one corner-noise channel over h seconds: (Φ, chol Q_d), each 2×2."""
    w, z, b = flow.noise_bandwidth, flow.noise_damping, flow.input_gain
    A = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
    BBt = np.array([[0.0, 0.0], [0.0, b * b]])
    M = np.zeros((4, 4))
    M[:2, :2] = -A
    M[:2, 2:] = BBt
    M[2:, 2:] = A.T
    E = expm(M * h)
    phi = E[2:, 2:].T
    qd = phi @ E[:2, 2:]
    qd = 0.5 * (qd + qd.T)
    if b == 0.0:
        chol = np.zeros((2, 2))
    else:
        chol = np.linalg.cholesky(qd)
    return phi, chol


def stationary_std(flow: FlowParams) -> tuple[float, float]:
    """Stationary std of (x₁, x₂) of the corner-noise filter: b/√(4ζω³), b/√(4ζω)."""
    w, z, b = flow.noise_bandwidth, flow.noise_damping, flow.input_gain
    return b / math.sqrt(4.0 * z * w**3), b / math.sqrt(4.0 * z * w)


class FlowField:
    """The flow grid, its corner noise and the packed parameters the kernels read.

    Parameters
    ----------
    area, flow : parameters.
    dt : simulation step, s; the flow updates every ``round(flow.update_period / dt)`` steps.
    rng : draws the stationary initial corner-noise state (16 normals).
    """

    def __init__(self, area: AreaParams, flow: FlowParams, dt: float, rng: np.random.Generator):
        self.area = area
        self.params = flow
        self.nx = max(2, int(round(area.width / flow.grid_spacing))) + 1
        self.ny = max(2, int(round(area.height / flow.grid_spacing))) + 1
        self.dx = area.width / (self.nx - 1)
        self.dy = area.height / (self.ny - 1)
        self.every = max(1, int(round(flow.update_period / dt)))
        self.h = self.every * dt
        self._check_stability()
        # Node i of the ghost-ringed grid sits at x0 + (i − 1)Δx.
        self.xs = area.x[0] + (np.arange(self.nx + 2) - 1) * self.dx
        self.ys = area.y[0] + (np.arange(self.ny + 2) - 1) * self.dy
        self.G = np.empty((2, self.nx + 2, self.ny + 2))
        self.W = np.zeros((2, self.nx, self.ny))
        phi, chol = noise_transition(flow, self.h)
        self.NM = np.ascontiguousarray(np.stack([phi, chol]))
        s1, s2 = stationary_std(flow)
        self.N = rng.standard_normal((8, 2)) * np.array([s1, s2])
        self._init_grid()

    def _check_stability(self) -> None:
        # Explicit Euler of the diffusion term is stable for ½K h (1/Δx² + 1/Δy²) ≤ ½.
        f = self.params
        h = self.h / f.grid_substeps
        d = 0.5 * f.K_x * h / self.dx**2 + 0.5 * f.K_y * h / self.dy**2
        if d > 0.5:
            raise ValueError(
                f"flow grid step unstable: ½K h(1/Δx² + 1/Δy²) = {d:.3g} > 0.5 "
                f"(h = {h:g} s); lower flow.update_period or raise flow.grid_substeps")

    def _init_grid(self) -> None:
        """Whole grid = bilinear blend of the corner values (consistent with the boundary)."""
        mu, mv = self.params.mean
        r = np.linspace(0.0, 1.0, self.nx + 2)[:, None]
        s = np.linspace(0.0, 1.0, self.ny + 2)[None, :]
        for c, m in ((0, mu), (1, mv)):
            c00, c10, c01, c11 = m + self.N[4 * c: 4 * c + 4, 0]
            self.G[c] = (1 - r) * (1 - s) * c00 + r * (1 - s) * c10 + (1 - r) * s * c01 + r * s * c11

    def fill_params(self, P: np.ndarray, IP: np.ndarray) -> None:
        """Write this field's slots of the packed kernel parameters."""
        f = self.params
        P[kn.P_MEAN_U], P[kn.P_MEAN_V] = f.mean
        P[kn.P_KX], P[kn.P_KY] = f.K_x, f.K_y
        P[kn.P_DX], P[kn.P_DY] = self.dx, self.dy
        P[kn.P_IDX], P[kn.P_IDY] = 1.0 / self.dx, 1.0 / self.dy
        P[kn.P_GX0], P[kn.P_GY0] = self.xs[0], self.ys[0]
        P[kn.P_H_FLOW] = self.h
        IP[kn.IP_FLOW_EVERY] = self.every
        IP[kn.IP_SUBSTEPS] = f.grid_substeps

    def velocity_at(self, P: np.ndarray, xs, ys) -> tuple[np.ndarray, np.ndarray]:
        """(u, v) at points, m/s, bilinear; clamped to the ghost ring outside it."""
        xs = np.ascontiguousarray(xs, dtype=np.float64)
        ys = np.ascontiguousarray(ys, dtype=np.float64)
        shape = np.broadcast_shapes(xs.shape, ys.shape)
        xb = np.ascontiguousarray(np.broadcast_to(xs, shape)).ravel()
        yb = np.ascontiguousarray(np.broadcast_to(ys, shape)).ravel()
        u = np.empty(xb.shape[0])
        v = np.empty(xb.shape[0])
        kn.flow_points(P, self.G, xb, yb, u, v)
        return u.reshape(shape), v.reshape(shape)


def run_flow_only(area: AreaParams, flow: FlowParams, dt: float, rng: np.random.Generator, n_updates: int,
                  probe: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flow without plume or vehicle, for statistics: returns (u, v) at ``probe`` after each of
    ``n_updates`` updates and the corner-noise outputs, shape (n_updates, 8). Diagnostic helper."""
    field = FlowField(area, flow, dt, rng)
    P = np.zeros(kn.N_P)
    IP = np.zeros(kn.N_IP, dtype=np.int64)
    P[kn.P_DT] = dt
    field.fill_params(P, IP)
    out_u = np.empty(n_updates)
    out_v = np.empty(n_updates)
    out_n = np.empty((n_updates, 8))
    buf = rng.standard_normal(16 * n_updates)
    kn.flow_run(n_updates, P, IP, field.G, field.W, field.N, field.NM, buf, 0, float(probe[0]), float(probe[1]),
                out_u, out_v, out_n)
    return out_u, out_v, out_n
