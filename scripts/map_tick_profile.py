#!/usr/bin/env python3
"""Where the plume map's tick goes, part by part, on this machine (docs/performance.md).

    .venv/bin/python scripts/map_tick_profile.py [--reps 7]

The ticks ``cpt bench`` replays (the paper scenario with the map, seed 1) are replayed into a fresh
map with the default update, each timed and sorted into scoring ticks (the backward pass ran) and
the others; then the kernels of a scoring are timed alone at the window's full length (600
transitions): the two chains, the matrix product, the per-cell pass, and the presence map's
transition and release term. Each figure is the best of ``--reps`` repetitions (µs, wall).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np


def best_us(fn, n: int, reps: int) -> float:
    fn()
    out = float("inf")
    for _ in range(reps):
        t0 = time.perf_counter_ns()
        for _ in range(n):
            fn()
        out = min(out, (time.perf_counter_ns() - t0) / n / 1e3)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=7, help="repetitions of each timing (the best is kept)")
    a = ap.parse_args()
    from cpt_behaviors.core import plume_map_kernels as kn
    from cpt_behaviors.core.plume_map import PlumeMap
    from cpt_experiments.bench.montecarlo import _recorded_map_ticks

    load0 = os.getloadavg()[0]
    ticks, params = _recorded_map_ticks()
    PlumeMap(params).update(*ticks[0])
    scoring, other = [], []
    for _ in range(a.reps):
        pm = PlumeMap(params)
        sc, ot = [], []
        for s, z in ticks:
            n0 = pm.n_scorings
            t0 = time.perf_counter_ns()
            pm.update(s, z)
            dt = (time.perf_counter_ns() - t0) / 1e3
            (sc if pm.n_scorings > n0 else ot).append(dt)
        if not scoring or statistics.fmean(sc) + statistics.fmean(ot) < statistics.fmean(scoring) + statistics.fmean(other):
            scoring, other = sc, ot
    n = len(ticks)
    print(f"{n} ticks, {len(scoring)} scorings ({pm.n_detections} detections); load {load0:.2f}")
    print(f"  scoring tick     mean {statistics.fmean(scoring):7.1f} us   median {statistics.median(scoring):7.1f} us")
    print(f"  other tick       mean {statistics.fmean(other):7.1f} us   median {statistics.median(other):7.1f} us")
    print(f"  every tick       mean {(sum(scoring) + sum(other)) / n:7.1f} us")

    st, h, c = pm._state.copy(), pm._hist, pm._ctr
    end, L = int(c[1]), int(c[1] - c[0])
    ny, nx = pm.ny, pm.nx
    fx = pm._fx[: L * nx].reshape(L, nx)
    ay = pm._a[: L * ny].reshape(L, ny)
    out = np.empty((ny, nx))
    iy, ix = ny // 2, nx // 2
    k = 2000
    parts = {
        "chain along x": best_us(lambda: kn._chain(ix, h, 1, end, fx, 0.0, pm._f, pm._g), k, a.reps),
        "chain along y": best_us(lambda: kn._chain(iy, h, 5, end, ay, params.release_rate, pm._f, pm._g), k, a.reps),
        "matrix product": best_us(lambda: np.dot(ay.T, fx, out), k, a.reps),
    }
    mu = best_us(lambda: kn.expected_filaments(h, int(c[0]), end, ix, iy, params.release_rate, pm._mu, pm._fx,
                                               pm._a, pm._f, pm._g), k, a.reps)
    miss = best_us(lambda: kn.score(st, h, c, ix, iy, 0, 10, pm._prm, pm._mu, pm._fx, pm._a, pm._f, pm._g,
                                    pm._s1, pm._s2), k, a.reps)
    det = best_us(lambda: kn.score(st, h, c, ix, iy, 1, 3, pm._prm, pm._mu, pm._fx, pm._a, pm._f, pm._g,
                                   pm._s1, pm._s2), k, a.reps)
    parts["per-cell pass, misses (vectorised)"] = miss - mu
    parts["per-cell pass, a detection (libm)"] = det - mu
    parts["presence transition + Bayes"] = best_us(
        lambda: kn.transition_and_observe(st, h, c.copy(), pm._hsum.copy(), 0.1, 1, 2.0, 0.1, ix, iy, False,
                                          pm._prm, pm._em, pm._work), k, a.reps)
    parts["presence release term (1600 expm1)"] = best_us(lambda: kn.presence_release(st[2], 1.0, pm._em), k, a.reps)
    print(f"kernels at the full window ({L} transitions, {ny} x {nx} cells):")
    for name, us in parts.items():
        print(f"  {name:38s} {us:7.1f} us")
    print(f"  {'backward pass (chains + product)':38s} {mu:7.1f} us")


if __name__ == "__main__":
    main()
