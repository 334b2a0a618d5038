"""Bands for the Table I test: 99.9 % bootstrap intervals of an N-mission batch's statistics.

Usage: python scripts/table_one_bands.py MC_DIR/missions.csv N
MC_DIR is a `cpt montecarlo --runs 1000 --seed 2026 --out MC_DIR` of the paper scenario (siz_t).
Resamples N missions 20000 times from the 1000 and prints, per statistic, the 0.05 % and 99.95 %
quantiles: with the science intact an N-mission batch falls outside a band with probability
~1e-3 per statistic, whatever its seeds.
"""

from __future__ import annotations

import csv
import sys

import numpy as np


def stats(rows) -> dict[str, float]:
    succ = [r for r in rows if r["outcome"] == "success"]
    err = np.array([float(r["error_m"]) for r in succ])
    return {"success_rate": len(succ) / len(rows), "mean_error_m": float(err.mean()),
            "mean_t_d_s": float(np.mean([float(r["t_d_s"]) for r in succ if r["t_d_s"] not in ("", "None")])),
            "share_2_5m": float(np.mean((err >= 2.0) & (err < 5.0)))}


def main() -> None:
    rows = list(csv.DictReader(open(sys.argv[1])))
    n = int(sys.argv[2])
    rng = np.random.default_rng(0)
    boot = [stats([rows[i] for i in rng.integers(0, len(rows), n)]) for _ in range(20000)]
    full = stats(rows)
    for key in full:
        v = np.array([b[key] for b in boot])
        print(f"{key}: 1000-run {full[key]:.4f}; N={n}: {np.quantile(v, 0.0005):.4f} .. {np.quantile(v, 0.9995):.4f}")


if __name__ == "__main__":
    main()
