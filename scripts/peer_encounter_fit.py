"""Calibrate the Bayesian peers' detection model (cpt_peers.core.encounter) on the simulator's hit statistics.

The hit map: whether one fluorometer sample (every 1 / rate s) at a fixed point sees concentration >
threshold, on a grid in the mean-flow frame of the source, in the plumes of the missions
``montecarlo.mission_seeds(seed, missions)`` (each mission's own World; the vehicle does not
disturb the plume), ``samples`` samples each. From it:

* the calibrated model: at each knot a down-flow of the source, the peak and the cross-flow width
  of a Gaussian fitted by binomial maximum likelihood to that slice; up-flow, the width of the edge;
* Vergassola's model fitted the same way (R and D for a fixed searcher size a, τ = 1e6 s), for the
  ``vergassola`` option;
* the correlation of consecutive samples at fixed points in the plume: the marginal P(hit),
  P(hit | previous hit) and the integrated autocorrelation time (samples), which is why the
  peers temper each sample's evidence (``evidence_weight``);
* a table of the measured P(hit) beside both models at points near and far from the source —
  the measurement of "model against measured hit rate" the benchmark can quote (``--json``).

    .venv/bin/python scripts/peer_encounter_fit.py [--scenario paper] [--seed 7] [--missions 20]
        [--samples 600] [--json results/peer_hit_model.json]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from cpt_experiments import montecarlo as mc
from cpt_mission import params as P
from cpt_mission.scenario import load_scenario
from cpt_peers.core.encounter import EncounterParams, detection_probability
from cpt_sim.core.world import World

KNOTS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 7.5, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0, 75.0)
UPFLOW = (-3.0, -2.0, -1.0, -0.5, -0.25)
#: the table's points (along, cross), m: the axis near and far, beside it, up-flow
TABLE = ((-2.5, 0.0), (0.0, 0.0), (0.5, 0.0), (1.0, 0.0), (2.5, 0.0), (5.0, 0.0), (10.0, 0.0), (20.0, 0.0),
         (40.0, 0.0), (60.0, 0.0), (1.0, 1.0), (2.5, 2.5), (5.0, 2.5), (5.0, 5.0), (10.0, 5.0), (20.0, 5.0),
         (20.0, 10.0), (40.0, 10.0))
#: fixed points whose sample series give the correlation statistics
SERIES = ((1.0, 0.0), (2.5, 0.0), (5.0, 0.0), (10.0, 0.0), (20.0, 0.0), (40.0, 0.0), (5.0, 2.5), (10.0, 5.0),
          (20.0, 5.0))


def grid() -> tuple[np.ndarray, np.ndarray]:
    """Along (knots, up-flow rows, a 2.5 m lattice, the table's and series' points) and cross (fine
    near the axis, the 2.5 m lattice out to 40 m), m."""
    lattice = (float(a) for a in np.arange(-10.0, 80.001, 2.5))
    along = sorted({*KNOTS, *UPFLOW, *lattice, *(a for a, _ in TABLE), *(a for a, _ in SERIES)})
    cross = np.unique(np.round(np.concatenate([np.arange(-2.0, 2.001, 0.1), np.arange(-10.0, 10.001, 0.25),
                                               np.arange(-40.0, 40.001, 2.5)]), 6))
    return np.array(along), cross


def hit_samples(scenario: dict, seed: int, missions: int, samples: int, along, cross) -> np.ndarray:
    """hits[mission, sample, along, cross] (bool) at the grid points of the mean-flow frame."""
    wp = P.world_params(scenario)
    (sx, sy), (mu, mv) = scenario["source"], scenario["flow"]["mean"]
    f = math.hypot(mu, mv)
    ux, uy = mu / f, mv / f
    A, C = np.meshgrid(along, cross, indexing="ij")
    X, Y = sx + A * ux - C * uy, sy + A * uy + C * ux
    period = 1.0 / scenario["sensors"]["fluorometer"]["rate"]
    thr = scenario["behaviors"]["threshold"]
    out = np.zeros((missions, samples, *A.shape), dtype=bool)
    for i, s in enumerate(mc.mission_seeds(seed, missions)):
        w = World(wp, np.random.default_rng(s))
        w.spin_up()
        for k in range(samples):
            w.advance(period)
            out[i, k] = w.concentration_at(X, Y) > thr
    return out


def _binomial_nll(model, k, n) -> float:
    m = np.clip(model, 1e-9, 1 - 1e-9)
    return -float(np.sum(k * np.log(m) + (n - k) * np.log(1 - m))) / n


def fit_calibrated(along, cross, k, n) -> EncounterParams:
    """The peak and width of a Gaussian across the flow at each knot, the up-flow edge's width."""
    peaks, widths = [], []
    for a in KNOTS:
        row = k[list(along).index(a)]
        p0 = max(row.max() / n, 1e-3)

        def nll(th, row=row):
            return _binomial_nll(math.exp(th[0]) * np.exp(-cross ** 2 / (2.0 * math.exp(2.0 * th[1]))), row, n)

        r = minimize(nll, [math.log(p0), math.log(0.2 + 0.4 * a)], method="Nelder-Mead",
                     options={"xatol": 1e-8, "fatol": 1e-12, "maxiter": 10000})
        peaks.append(round(min(math.exp(r.x[0]), 1.0), 4))
        widths.append(round(math.exp(r.x[1]), 4))
    rows = [list(along).index(a) for a in UPFLOW]

    def nll_up(log_u):
        u = math.exp(log_u)
        m = np.array([[peaks[0] * math.exp(-a * a / (2 * u * u)) * math.exp(-c * c / (2 * widths[0] ** 2))
                       for c in cross] for a in UPFLOW])
        return _binomial_nll(m, k[rows], n)

    up = math.exp(minimize_scalar(nll_up, bounds=(math.log(0.02), math.log(5.0)), method="bounded").x)
    return EncounterParams(model="calibrated", hit_along=KNOTS, hit_peak=tuple(peaks), hit_width=tuple(widths),
                           hit_upflow=round(max(up, 0.05), 3))


def fit_vergassola(along, cross, k, n, speed: float, period: float, a: float) -> EncounterParams:
    """Binomial maximum likelihood of R and D (a fixed, τ = 1e6 s) over the map's 2.5 m lattice
    (the map is finer near the axis; the lattice weighs the area evenly)."""
    down = np.round(along / 2.5, 6) % 1 == 0
    lat = np.round(cross / 2.5, 6) % 1 == 0
    k = k[down][:, lat]
    A, C = np.meshgrid(along[down], cross[lat], indexing="ij")

    def model(theta):
        ep = EncounterParams(model="vergassola", rate=math.exp(theta[0]), diffusivity=math.exp(theta[1]),
                             searcher_size=a, p_false=0.0)
        return detection_probability(ep, 0.0, 0.0, -A.ravel(), -C.ravel(), speed, 0.0, period).reshape(A.shape)

    r = minimize(lambda th: _binomial_nll(model(th), k, n), [0.0, 1.0], method="Nelder-Mead",
                 options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 4000})
    return EncounterParams(model="vergassola", rate=round(math.exp(r.x[0]), 3), diffusivity=round(math.exp(r.x[1]), 3),
                           searcher_size=a)


def correlation(series: np.ndarray) -> dict:
    """Marginal P(hit), P(hit | previous hit) and the integrated autocorrelation time of the
    sample series (missions x samples) at one point: 1 + 2 Σ ρ_k up to the first ρ_k < 0."""
    h = series.astype(float)
    prev = h[:, :-1].sum()
    x = h - h.mean(axis=1, keepdims=True)
    var = float((x * x).mean())
    tau = 1.0
    for lag in range(1, h.shape[1] // 4):
        rho = float((x[:, lag:] * x[:, :-lag]).mean()) / var if var > 0 else 0.0
        if rho < 0.0:
            break
        tau += 2.0 * rho
    return {"p_hit": round(float(h.mean()), 3), "p_hit_after_hit": round(float((h[:, 1:] * h[:, :-1]).sum() / prev), 3)
            if prev else None, "tau_int_samples": round(tau, 2)}


def code_version() -> str:
    repo = Path(__file__).resolve().parents[1]
    out = subprocess.run(["git", "-C", str(repo), "describe", "--always", "--dirty", "--abbrev=12"],
                         capture_output=True, text=True)
    return out.stdout.strip() or "unknown"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--seed", type=int, default=7, help="batch seed whose missions' plumes are measured (tuning: 7)")
    ap.add_argument("--missions", type=int, default=20)
    ap.add_argument("--samples", type=int, default=600, help="fluorometer samples per mission (600: 500 s at 1.2 Hz)")
    ap.add_argument("--a", type=float, default=1.0, help="Vergassola's searcher size a, m")
    ap.add_argument("--json", default=None, metavar="PATH", help="write the fits, the table and the correlations")
    args = ap.parse_args(argv)
    if args.missions < 1 or args.samples < 8:
        print("peer_encounter_fit: --missions >= 1 and --samples >= 8", file=sys.stderr)
        return 2
    sc = load_scenario(args.scenario)
    along, cross = grid()
    t0 = time.perf_counter()
    hits = hit_samples(sc, args.seed, args.missions, args.samples, along, cross)
    n = hits.shape[0] * hits.shape[1]
    k = hits.sum(axis=(0, 1)).astype(float)
    cal = fit_calibrated(along, cross, k, n)
    speed, period = math.hypot(*sc["flow"]["mean"]), 1.0 / sc["sensors"]["fluorometer"]["rate"]
    ver = fit_vergassola(along, cross, k, n, speed, period, args.a)
    print(f"# {args.missions} missions of batch seed {args.seed} x {args.samples} samples, "
          f"{time.perf_counter() - t0:.0f} s", file=sys.stderr)
    print("calibrated (paper.yaml):")
    for name in ("hit_along", "hit_peak", "hit_width"):
        print(f"  {name}: [{', '.join(str(v) for v in getattr(cal, name))}]")
    print(f"  hit_upflow: {cal.hit_upflow}")
    print(f"vergassola: rate {ver.rate} /s, diffusivity {ver.diffusivity} m^2/s (a = {args.a} m, tau = 1e6 s)")
    table = []
    for a, c in TABLE:
        i, j = list(along).index(a), int(np.argmin(np.abs(cross - c)))
        row = {"along_m": a, "cross_m": c, "measured": round(float(k[i, j] / n), 3)}
        for name, ep in (("calibrated", cal), ("vergassola", ver)):
            row[name] = round(float(detection_probability(ep, a, c, np.zeros(1), np.zeros(1), speed, 0.0, period)[0]), 3)
        table.append(row)
    print("\nP(hit) per sample      along  cross   measured  calibrated  vergassola")
    for r in table:
        print(f"{'':22} {r['along_m']:5.1f}  {r['cross_m']:5.1f}   {r['measured']:8.3f}  {r['calibrated']:10.3f}"
              f"  {r['vergassola']:10.3f}")
    corr = []
    for a, c in SERIES:
        i, j = list(along).index(a), int(np.argmin(np.abs(cross - c)))
        corr.append({"along_m": a, "cross_m": c, **correlation(hits[:, :, i, j])})
    print("\nconsecutive samples    along  cross   P(hit)  P(hit|hit)  tau_int (samples)")
    for r in corr:
        print(f"{'':22} {r['along_m']:5.1f}  {r['cross_m']:5.1f}   {r['p_hit']:6.3f}  {r['p_hit_after_hit']!s:>10}"
              f"  {r['tau_int_samples']:6.2f}")
    if args.json:
        doc = {"command": "scripts/peer_encounter_fit.py " + " ".join(argv if argv is not None else sys.argv[1:]),
               "code_version": code_version(), "scenario": args.scenario, "seed": args.seed,
               "missions": args.missions, "samples": args.samples,
               "calibrated": {f: getattr(cal, f) for f in ("hit_along", "hit_peak", "hit_width", "hit_upflow")},
               "vergassola": {"rate": ver.rate, "diffusivity": ver.diffusivity, "searcher_size": args.a,
                              "lifetime": ver.lifetime},
               "table": table, "correlation": corr}
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
