"""Fit Vergassola's encounter model (cpt_peers.core.encounter) to the simulated plume's hit map.

The hit map: the probability that one fluorometer sample (every 1 / rate s) at a fixed point sees
concentration > threshold, on a grid around the source, over several seeded plumes (the vehicle
stays at home and does not disturb the plume). The fit: binomial maximum likelihood of R and D for
a fixed searcher size a and τ = 1e6 s. Prints the fit and the data beside the model.

    .venv/bin/python scripts/peer_encounter_fit.py [--scenario paper] [--seeds 12] [--a 1.0]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.optimize import minimize

from cpt_bringup.core import params as P
from cpt_bringup.core.scenario import load_scenario
from cpt_peers.core.encounter import EncounterParams, detection_probability
from cpt_sim.core.world import World


def hit_map(scenario: dict, seeds: int, samples: int = 360) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(along, cross, P(hit)) on a 2.5 m grid in the mean-flow frame of the source."""
    wp = P.world_params(scenario)
    (sx, sy), (mu, mv) = scenario["source"], scenario["flow"]["mean"]
    f = math.hypot(mu, mv)
    ux, uy = mu / f, mv / f
    along, cross = np.arange(-10.0, 81.0, 2.5), np.arange(-40.0, 41.0, 2.5)
    A, C = np.meshgrid(along, cross, indexing="ij")
    X, Y = sx + A * ux - C * uy, sy + A * uy + C * ux
    period = 1.0 / scenario["sensors"]["fluorometer"]["rate"]
    hits = np.zeros(A.shape)
    for seed in range(seeds):
        w = World(wp, np.random.default_rng(1000 + seed))
        w.spin_up()
        for _ in range(samples):
            w.advance(period)
            hits += w.concentration_at(X, Y) > scenario["behaviors"]["threshold"]
    return along, cross, hits / (seeds * samples)


def fit(along, cross, p, speed: float, period: float, a: float) -> EncounterParams:
    A, C = np.meshgrid(along, cross, indexing="ij")

    def model(theta):
        ep = EncounterParams(rate=math.exp(theta[0]), diffusivity=math.exp(theta[1]), searcher_size=a, p_false=0.0)
        return detection_probability(ep, 0.0, 0.0, -A.ravel(), -C.ravel(), speed, 0.0, period).reshape(A.shape)

    def nll(theta):
        m = np.clip(model(theta), 1e-6, 1 - 1e-6)
        return -float(np.sum(p * np.log(m) + (1 - p) * np.log(1 - m)))

    r = minimize(nll, [0.0, 1.0], method="Nelder-Mead", options={"xatol": 1e-5, "fatol": 1e-7, "maxiter": 4000})
    best = EncounterParams(rate=math.exp(r.x[0]), diffusivity=math.exp(r.x[1]), searcher_size=a, p_false=0.0)
    print(f"R = {best.rate:.3f} /s, D = {best.diffusivity:.3f} m^2/s (a = {a} m, tau = {best.lifetime:g} s), "
          f"-log L = {r.fun:.2f}")
    m = model(r.x)
    i0 = list(cross).index(0.0)
    print("along  data (cross -15..15 m every 5 m)              | model")
    for x in (0.0, 2.5, 5.0, 10.0, 20.0, 40.0, 60.0):
        i = list(along).index(x)
        row = slice(i0 - 6, i0 + 7, 2)
        print(f"{x:5.1f}  " + " ".join(f"{v:4.2f}" for v in p[i, row]) + "  | " + " ".join(f"{v:4.2f}" for v in m[i, row]))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--a", type=float, default=1.0, help="searcher size a, m")
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    along, cross, p = hit_map(sc, args.seeds)
    fit(along, cross, p, math.hypot(*sc["flow"]["mean"]), 1.0 / sc["sensors"]["fluorometer"]["rate"], args.a)


if __name__ == "__main__":
    main()
