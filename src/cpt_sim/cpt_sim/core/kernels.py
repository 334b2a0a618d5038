"""Numba kernels of the simulator: many dt-steps per call, no Python objects per filament.

All compiled code lives in this one module on purpose: numba's on-disk cache (``cache=True``)
is keyed on the source file of each function, so a kernel calling a helper in another file
could silently run a stale cached copy after that file changed.

State is passed as a few flat arrays whose slots are the module constants below (compile-time
constants inside numba). Random numbers are never drawn here: the caller fills three buffers (flow
noise ``fbuf``, plume ``buf``, sensors ``sbuf``) from its own ``numpy.random.Generator`` streams
and the kernels consume them in order, returning early (``NEED_NORMALS``) when a step might
run out. Two worlds therefore never share RNG state, and the
stream consumed does not depend on how a run is chunked into calls.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# ---- float parameters P ------------------------------------------------------------------
P_DT = 0
P_MEAN_U = 1
P_MEAN_V = 2
P_KX = 3
P_KY = 4
P_DX = 5          # grid spacing along x, m
P_DY = 6
P_GX0 = 7         # x of ghost node 0 (= area x0 − Δx), m
P_GY0 = 8
P_H_FLOW = 9      # flow update interval, s
P_X0 = 10         # area bounds, m
P_X1 = 11
P_Y0 = 12
P_Y1 = 13
P_SRC_X = 14
P_SRC_Y = 15
P_RATE = 16       # filament release rate, 1/s
P_SIGMA = 17      # centre-line relative dispersion, m/√s
P_R0SQ = 18       # R₀², m²
P_GAMMA = 19      # γ, m²/s
P_Q = 20          # Q
P_EXPO = 21       # a in exp(−a r²/R²)
P_VMAX = 22       # vehicle max speed, m/s
P_TURN = 23       # max turn rate, rad/s
P_ACCEL = 24      # max acceleration, m/s² (inf allowed)
P_CONC_STD = 25
P_CUR_STD = 26
P_NAV_STD = 27
P_YAW_STD = 28
P_VEL_STD = 29
P_IDX = 30        # 1/Δx, 1/Δy (multiplications in the per-filament loop)
P_IDY = 31
N_P = 32

# ---- integer parameters IP ---------------------------------------------------------------
IP_FLOW_EVERY = 0    # steps between flow updates
IP_SUBSTEPS = 1      # interior Euler steps per flow update
#: cell Péclet number |u|Δ/(½K) above which the interior advection is upwinded (see grid_step);
#: 8 = |u| > 8 m/s on the default grid (Δ = 5 m, K = 10), far above the paper's 2 m/s flow
PECLET_MAX = 8.0
IP_DISP_EVERY = 2    # steps between Brownian increments of the filaments
IP_CONC_EVERY = 3    # sensor periods, steps
IP_CUR_EVERY = 4
IP_NAV_EVERY = 5
IP_WATER = 6         # 1 = speed through water, 0 = over ground
IP_MARGIN = 7        # max releases one step may need room for
IP_ADV_EVERY = 8     # steps between re-interpolations of each filament's advection velocity
N_IP = 9

# ---- integer state IS --------------------------------------------------------------------
S_K = 0          # absolute step counter (0 at construction)
S_K0 = 1         # step of mission time 0
S_N = 2          # live filaments
S_BIDX = 3       # next unused normal in the environment buffer
S_SIDX = 4       # next unused normal in the sensor buffer
S_ACTIVE = 5     # 1 = vehicle moves and sensors sample; 0 during spin-up
S_RELEASED = 6
S_REMOVED = 7
S_DROPPED = 8    # releases lost to a full array (never expected; the caller grows it)
S_FIDX = 9       # next unused normal in the flow buffer
N_S = 10

# ---- float state FS ----------------------------------------------------------------------
F_TNEXT = 0      # absolute time of the next release, s
F_AGE_SUM = 1    # Σ residence time of removed filaments, s (Little's law check)
F_VX_ = 2        # vehicle true state: x, y, yaw, speed, vx, vy
F_CMD = 8        # command heading, speed
F_T = 10         # mission time, s (so the readings are one contiguous slice t..flow stamp)
F_RD = 11        # readings: nav x, y, yaw, vx, vy, stamp; conc, stamp; flow u, v, stamp
N_F = 22

RD_NAV = 0
RD_NAV_STAMP = 5
RD_CONC = 6
RD_CONC_STAMP = 7
RD_FLOW = 8
RD_FLOW_STAMP = 10

# return codes of run_steps
DONE = 0
NEED_NORMALS = 1
NEED_CAPACITY = 2

# exp(−x) is exactly 0.0 in float64 for x > 745.2, so skipping those terms is bit-exact.
EXP_CUTOFF = 746.0
INV_2PI_32 = (2.0 * math.pi) ** -1.5
TWO_PI = 2.0 * math.pi


@njit(cache=True)
def bilerp(G, gx0, gy0, dx, dy, x, y):
    """(u, v) at (x, y) by bilinear interpolation on grid G[2, NX, NY]; clamped outside."""
    nxm = G.shape[1] - 1
    nym = G.shape[2] - 1
    fx = (x - gx0) / dx
    fy = (y - gy0) / dy
    if fx < 0.0:
        fx = 0.0
    elif fx > nxm:
        fx = float(nxm)
    if fy < 0.0:
        fy = 0.0
    elif fy > nym:
        fy = float(nym)
    i = int(fx)
    j = int(fy)
    if i >= nxm:
        i = nxm - 1
    if j >= nym:
        j = nym - 1
    a = fx - i
    b = fy - j
    w00 = (1.0 - a) * (1.0 - b)
    w10 = a * (1.0 - b)
    w01 = (1.0 - a) * b
    w11 = a * b
    u = w00 * G[0, i, j] + w10 * G[0, i + 1, j] + w01 * G[0, i, j + 1] + w11 * G[0, i + 1, j + 1]
    v = w00 * G[1, i, j] + w10 * G[1, i + 1, j] + w01 * G[1, i, j + 1] + w11 * G[1, i + 1, j + 1]
    return u, v


@njit(cache=True)
def bilerp_inside(G, gx0, gy0, idx_, idy_, x, y):
    """bilerp for a point inside the area (one node from the ghost ring): no clamping needed."""
    fx = (x - gx0) * idx_
    fy = (y - gy0) * idy_
    i = int(fx)
    j = int(fy)
    a = fx - i
    b = fy - j
    u0 = G[0, i, j] + a * (G[0, i + 1, j] - G[0, i, j])
    u1 = G[0, i, j + 1] + a * (G[0, i + 1, j + 1] - G[0, i, j + 1])
    v0 = G[1, i, j] + a * (G[1, i + 1, j] - G[1, i, j])
    v1 = G[1, i, j + 1] + a * (G[1, i + 1, j + 1] - G[1, i, j + 1])
    return u0 + b * (u1 - u0), v0 + b * (v1 - v0)


@njit(cache=True)
def apply_boundary(G, N, mean_u, mean_v):
    """Ghost ring = mean + corner noise, linearly interpolated along each edge (Farrell 2002)."""
    nx = G.shape[1]
    ny = G.shape[2]
    for c in range(2):
        m = mean_u if c == 0 else mean_v
        c00 = m + N[4 * c + 0, 0]
        c10 = m + N[4 * c + 1, 0]
        c01 = m + N[4 * c + 2, 0]
        c11 = m + N[4 * c + 3, 0]
        for i in range(nx):
            r = i / (nx - 1)
            G[c, i, 0] = c00 + r * (c10 - c00)
            G[c, i, ny - 1] = c01 + r * (c11 - c01)
        for j in range(ny):
            s = j / (ny - 1)
            G[c, 0, j] = c00 + s * (c01 - c00)
            G[c, nx - 1, j] = c10 + s * (c11 - c10)


@njit(cache=True)
def grid_step(G, W, Kx, Ky, dx, dy, h):
    """One explicit Euler step of ∂u/∂t = −u u_x − v u_y + ½K_x u_xx + ½K_y u_yy (and v), centred differences."""
    nx = G.shape[1]
    ny = G.shape[2]
    i2dx = 0.5 / dx
    i2dy = 0.5 / dy
    kx = 0.5 * Kx / (dx * dx)
    ky = 0.5 * Ky / (dy * dy)
    for i in range(1, nx - 1):
        for j in range(1, ny - 1):
            u = G[0, i, j]
            v = G[1, i, j]
            ue = G[0, i + 1, j]
            uw = G[0, i - 1, j]
            un = G[0, i, j + 1]
            us = G[0, i, j - 1]
            ve = G[1, i + 1, j]
            vw = G[1, i - 1, j]
            vn = G[1, i, j + 1]
            vs = G[1, i, j - 1]
            # centred advection (the model's scheme) while the cell Péclet number |u|Δ/(½K) stays
            # below PECLET_MAX; donor-cell (upwind) beyond it, where centred differences of the
            # nonlinear term grow without bound (a strong meander gust blew ~0.4 % of 1000 s runs up)
            if abs(u) > PECLET_MAX * kx * dx:
                dux = (u - uw) / dx if u > 0.0 else (ue - u) / dx
                dvx = (v - vw) / dx if u > 0.0 else (ve - v) / dx
            else:
                dux = (ue - uw) * i2dx
                dvx = (ve - vw) * i2dx
            if abs(v) > PECLET_MAX * ky * dy:
                duy = (u - us) / dy if v > 0.0 else (un - u) / dy
                dvy = (v - vs) / dy if v > 0.0 else (vn - v) / dy
            else:
                duy = (un - us) * i2dy
                dvy = (vn - vs) * i2dy
            W[0, i - 1, j - 1] = (-u * dux - v * duy + kx * (ue - 2.0 * u + uw) + ky * (un - 2.0 * u + us))
            W[1, i - 1, j - 1] = (-u * dvx - v * dvy + kx * (ve - 2.0 * v + vw) + ky * (vn - 2.0 * v + vs))
    for i in range(1, nx - 1):
        for j in range(1, ny - 1):
            G[0, i, j] += h * W[0, i - 1, j - 1]
            G[1, i, j] += h * W[1, i - 1, j - 1]


@njit(cache=True)
def flow_update(P, IP, G, W, N, NM, buf, idx):
    """Advance the 8 corner-noise channels by the exact transition (NM[0] = Φ, NM[1] = chol Q_d),
    set the boundary, and step the interior; returns the new buffer index (16 normals used)."""
    for c in range(8):
        n1 = buf[idx]
        n2 = buf[idx + 1]
        idx += 2
        x1 = N[c, 0]
        x2 = N[c, 1]
        N[c, 0] = NM[0, 0, 0] * x1 + NM[0, 0, 1] * x2 + NM[1, 0, 0] * n1
        N[c, 1] = NM[0, 1, 0] * x1 + NM[0, 1, 1] * x2 + NM[1, 1, 0] * n1 + NM[1, 1, 1] * n2
    apply_boundary(G, N, P[P_MEAN_U], P[P_MEAN_V])
    sub = IP[IP_SUBSTEPS]
    h = P[P_H_FLOW] / sub
    for _ in range(sub):
        grid_step(G, W, P[P_KX], P[P_KY], P[P_DX], P[P_DY], h)
    return idx


@njit(cache=True)
def flow_run(n_updates, P, IP, G, W, N, NM, buf, idx, px, py, out_u, out_v, out_noise):
    """Flow-only run for tests/diagnostics: ``n_updates`` updates, recording (u, v) at the probe
    (px, py) and corner-noise channel outputs after each; returns the buffer index."""
    for k in range(n_updates):
        idx = flow_update(P, IP, G, W, N, NM, buf, idx)
        u, v = bilerp(G, P[P_GX0], P[P_GY0], P[P_DX], P[P_DY], px, py)
        out_u[k] = u
        out_v[k] = v
        for c in range(8):
            out_noise[k, c] = N[c, 0]
    return idx


@njit(cache=True)
def concentration_one(P, F, n, k, x, y):
    """C at (x, y) from n filaments at absolute step k: Σ Q/((2π)^{3/2} R³)·exp(−a r²/R²), terms
    with a r²/R² ≥ EXP_CUTOFF skipped (exactly 0.0 anyway); see :mod:`cpt_sim.core.plume`."""
    dt = P[P_DT]
    a = P[P_EXPO]
    r0 = P[P_R0SQ]
    g = P[P_GAMMA]
    qn = P[P_Q] * INV_2PI_32
    c = 0.0
    for i in range(n):
        ddx = x - F[0, i]
        ddy = y - F[1, i]
        d2 = ddx * ddx + ddy * ddy
        r2 = r0 + g * (k - F[2, i]) * dt
        # Cheap pre-test without a division; then the same arithmetic as concentration_points,
        # so the fluorometer reads exactly concentration_at.
        if d2 * a < EXP_CUTOFF * r2:
            e = d2 * (a / r2)
            if e < EXP_CUTOFF:
                c += qn / (r2 * math.sqrt(r2)) * math.exp(-e)
    return c


@njit(cache=True)
def concentration_points(P, F, n, k, xs, ys, out):
    """C at many points; per-filament R² and prefactor computed once."""
    dt = P[P_DT]
    a = P[P_EXPO]
    qn = P[P_Q] * INV_2PI_32
    inv = np.empty(n)
    pref = np.empty(n)
    for i in range(n):
        r2 = P[P_R0SQ] + P[P_GAMMA] * (k - F[2, i]) * dt
        inv[i] = a / r2
        pref[i] = qn / (r2 * math.sqrt(r2))
    for p in range(xs.shape[0]):
        x = xs[p]
        y = ys[p]
        c = 0.0
        for i in range(n):
            ddx = x - F[0, i]
            ddy = y - F[1, i]
            e = (ddx * ddx + ddy * ddy) * inv[i]
            if e < EXP_CUTOFF:
                c += pref[i] * math.exp(-e)
        out[p] = c


@njit(cache=True)
def flow_points(P, G, xs, ys, out_u, out_v):
    for p in range(xs.shape[0]):
        u, v = bilerp(G, P[P_GX0], P[P_GY0], P[P_DX], P[P_DY], xs[p], ys[p])
        out_u[p] = u
        out_v[p] = v


@njit(cache=True)
def filament_r2(P, F, n, k, out):
    for i in range(n):
        out[i] = P[P_R0SQ] + P[P_GAMMA] * (k - F[2, i]) * P[P_DT]


@njit(cache=True)
def sample_sensors(which, P, IS, FS, G, F, sbuf):
    """Sample the sensors selected by bit mask ``which`` (1 fluorometer, 2 current, 4 nav) into
    the readings slots, stamped with mission time. Always consumes 8 normals per sensor set
    drawn (1 / 2 / 5) whatever the stds, so noise settings never shift the other draws."""
    k = IS[S_K]
    t = (k - IS[S_K0]) * P[P_DT]
    j = IS[S_SIDX]
    x = FS[F_VX_ + 0]
    y = FS[F_VX_ + 1]
    if which & 1:
        c = concentration_one(P, F, IS[S_N], k, x, y) + P[P_CONC_STD] * sbuf[j]
        j += 1
        FS[F_RD + RD_CONC] = c if c > 0.0 else 0.0
        FS[F_RD + RD_CONC_STAMP] = t
    if which & 2:
        u, v = bilerp(G, P[P_GX0], P[P_GY0], P[P_DX], P[P_DY], x, y)
        FS[F_RD + RD_FLOW] = u + P[P_CUR_STD] * sbuf[j]
        FS[F_RD + RD_FLOW + 1] = v + P[P_CUR_STD] * sbuf[j + 1]
        j += 2
        FS[F_RD + RD_FLOW_STAMP] = t
    if which & 4:
        FS[F_RD + RD_NAV + 0] = x + P[P_NAV_STD] * sbuf[j]
        FS[F_RD + RD_NAV + 1] = y + P[P_NAV_STD] * sbuf[j + 1]
        yaw = FS[F_VX_ + 2] + P[P_YAW_STD] * sbuf[j + 2]
        FS[F_RD + RD_NAV + 2] = (yaw + math.pi) % TWO_PI - math.pi
        FS[F_RD + RD_NAV + 3] = FS[F_VX_ + 4] + P[P_VEL_STD] * sbuf[j + 3]
        FS[F_RD + RD_NAV + 4] = FS[F_VX_ + 5] + P[P_VEL_STD] * sbuf[j + 4]
        j += 5
        FS[F_RD + RD_NAV_STAMP] = t
    IS[S_SIDX] = j


@njit(cache=True)
def vehicle_step(P, IP, FS, G):
    """Kinematic vehicle: yaw slews toward the commanded heading at ≤ max turn rate, speed toward
    the clipped commanded speed at ≤ max accel; over ground or through water (+ current)."""
    dt = P[P_DT]
    yaw = FS[F_VX_ + 2]
    d = (FS[F_CMD] - yaw + math.pi) % TWO_PI - math.pi
    lim = P[P_TURN] * dt
    if d > lim:
        d = lim
    elif d < -lim:
        d = -lim
    yaw = (yaw + d + math.pi) % TWO_PI - math.pi
    target = FS[F_CMD + 1]
    if target < 0.0:
        target = 0.0
    elif target > P[P_VMAX]:
        target = P[P_VMAX]
    s = FS[F_VX_ + 3]
    ds = target - s
    alim = P[P_ACCEL] * dt
    if ds > alim:
        ds = alim
    elif ds < -alim:
        ds = -alim
    s += ds
    vx = s * math.cos(yaw)
    vy = s * math.sin(yaw)
    if IP[IP_WATER] == 1:
        u, v = bilerp(G, P[P_GX0], P[P_GY0], P[P_DX], P[P_DY], FS[F_VX_], FS[F_VX_ + 1])
        vx += u
        vy += v
    FS[F_VX_ + 0] += vx * dt
    FS[F_VX_ + 1] += vy * dt
    FS[F_VX_ + 2] = yaw
    FS[F_VX_ + 3] = s
    FS[F_VX_ + 4] = vx
    FS[F_VX_ + 5] = vy


@njit(cache=True)
def run_steps(n_steps, P, IP, IS, FS, G, W, N, NM, F, fbuf, buf, sbuf):
    """Advance up to ``n_steps`` dt-steps; returns (steps_done, code).

    Per step: flow update (every IP_FLOW_EVERY steps), filament advection p += (u, v) dt by the
    bilinearly interpolated flow (each filament's (u, v), rows 3–4 of F, re-interpolated every
    IP_ADV_EVERY steps and at release) + Brownian increment σ√(elapsed)·N(0,1) every IP_DISP_EVERY steps, removal outside the
    area (order-preserving compaction), Poisson releases at the source (exponential gaps), vehicle,
    then sensor samples due at the new mission time.
    """
    dt = P[P_DT]
    gx0 = P[P_GX0]
    gy0 = P[P_GY0]
    idx_ = P[P_IDX]
    idy_ = P[P_IDY]
    x0 = P[P_X0]
    x1 = P[P_X1]
    y0 = P[P_Y0]
    y1 = P[P_Y1]
    sigma = P[P_SIGMA]
    cap = F.shape[1]
    nbuf = buf.shape[0]
    disp_every = IP[IP_DISP_EVERY]
    margin = IP[IP_MARGIN]
    adv_every = IP[IP_ADV_EVERY]
    kick_full = sigma * math.sqrt(disp_every * dt)
    idx = IS[S_BIDX]
    n = IS[S_N]
    k = IS[S_K]
    done = 0
    code = DONE
    while done < n_steps:
        if (idx + 2 * n + 2 * margin > nbuf or IS[S_SIDX] + 24 > sbuf.shape[0]
                or IS[S_FIDX] + 16 > fbuf.shape[0]):
            code = NEED_NORMALS
            break
        if n + margin > cap:
            code = NEED_CAPACITY
            break
        if k % IP[IP_FLOW_EVERY] == 0:
            IS[S_FIDX] = flow_update(P, IP, G, W, N, NM, fbuf, IS[S_FIDX])
        interp = k % adv_every == 0
        kick = (k + 1) % disp_every == 0
        kn = float(k + 1)
        inside = True
        if not kick:
            # a step without a dispersion kick (9 in 10 at the defaults): p += (u, v) dt in place, with
            # the stored velocities (a loop LLVM vectorises) or, at a re-interpolation, the new ones; the
            # order-preserving removal runs only if a filament left the area. The same arithmetic in the
            # same order as the general loop below, so the state is bit-identical.
            if interp:
                for i in range(n):
                    u, v = bilerp_inside(G, gx0, gy0, idx_, idy_, F[0, i], F[1, i])
                    x = F[0, i] + u * dt
                    y = F[1, i] + v * dt
                    F[0, i] = x
                    F[1, i] = y
                    F[3, i] = u
                    F[4, i] = v
                    inside &= (x0 <= x) & (x <= x1) & (y0 <= y) & (y <= y1)
            else:
                for i in range(n):
                    x = F[0, i] + F[3, i] * dt
                    y = F[1, i] + F[4, i] * dt
                    F[0, i] = x
                    F[1, i] = y
                    inside &= (x0 <= x) & (x <= x1) & (y0 <= y) & (y <= y1)
        elif not interp:
            # a kick with the stored velocities: the same in place, two normals a filament in order
            for i in range(n):
                age = kn - F[2, i]
                if age >= disp_every:
                    s = kick_full
                else:
                    s = sigma * math.sqrt(age * dt)
                x = F[0, i] + F[3, i] * dt
                y = F[1, i] + F[4, i] * dt
                x += s * buf[idx]
                y += s * buf[idx + 1]
                idx += 2
                F[0, i] = x
                F[1, i] = y
                inside &= (x0 <= x) & (x <= x1) & (y0 <= y) & (y <= y1)
        if not (kick and interp):
            j = n
            if not inside:
                j = 0
                for i in range(n):
                    x = F[0, i]
                    y = F[1, i]
                    if x0 <= x <= x1 and y0 <= y <= y1:
                        for r in range(5):
                            F[r, j] = F[r, i]
                        j += 1
                    else:
                        IS[S_REMOVED] += 1
                        FS[F_AGE_SUM] += (kn - F[2, i]) * dt
        else:  # the general loop: a kick at a re-interpolation (not at the default periods)
            j = 0
            for i in range(n):
                if interp:
                    u, v = bilerp_inside(G, gx0, gy0, idx_, idy_, F[0, i], F[1, i])
                else:
                    u = F[3, i]
                    v = F[4, i]
                x = F[0, i] + u * dt
                y = F[1, i] + v * dt
                if kick:
                    age = kn - F[2, i]
                    if age >= disp_every:
                        s = kick_full
                    else:
                        s = sigma * math.sqrt(age * dt)
                    x += s * buf[idx]
                    y += s * buf[idx + 1]
                    idx += 2
                if x0 <= x <= x1 and y0 <= y <= y1:
                    F[0, j] = x
                    F[1, j] = y
                    F[2, j] = F[2, i]
                    F[3, j] = u
                    F[4, j] = v
                    j += 1
                else:
                    IS[S_REMOVED] += 1
                    FS[F_AGE_SUM] += (kn - F[2, i]) * dt
        n = j
        t_end = kn * dt
        while FS[F_TNEXT] <= t_end:
            if n < cap:
                F[0, n] = P[P_SRC_X]
                F[1, n] = P[P_SRC_Y]
                F[2, n] = kn
                u, v = bilerp_inside(G, gx0, gy0, idx_, idy_, P[P_SRC_X], P[P_SRC_Y])
                F[3, n] = u
                F[4, n] = v
                n += 1
                IS[S_RELEASED] += 1
            else:
                IS[S_DROPPED] += 1
            # Exp(1) = (Z₁² + Z₂²)/2 (χ²₂/2), so releases use the same normal stream.
            e = 0.5 * (buf[idx] * buf[idx] + buf[idx + 1] * buf[idx + 1])
            idx += 2
            FS[F_TNEXT] += e / P[P_RATE]
        IS[S_N] = n
        IS[S_BIDX] = idx
        if IS[S_ACTIVE] == 1:
            vehicle_step(P, IP, FS, G)
        k += 1
        IS[S_K] = k
        done += 1
        if IS[S_ACTIVE] == 1:
            m = k - IS[S_K0]
            which = 0
            if m % IP[IP_CONC_EVERY] == 0:
                which |= 1
            if m % IP[IP_CUR_EVERY] == 0:
                which |= 2
            if m % IP[IP_NAV_EVERY] == 0:
                which |= 4
            if which != 0:
                sample_sensors(which, P, IS, FS, G, F, sbuf)
    IS[S_N] = n
    IS[S_BIDX] = idx
    IS[S_K] = k
    FS[F_T] = (k - IS[S_K0]) * dt
    return done, code
