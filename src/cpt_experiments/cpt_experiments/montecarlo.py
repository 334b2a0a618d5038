"""Monte Carlo evaluation (Li et al. Sec. IV, Table I): independent seeded missions, in parallel.

Each mission gets its own seed derived from the batch seed with ``numpy.random.SeedSequence``,
so mission *i* of ``--seed S`` is reproduced exactly by ``cpt mission --seed <its seed>``.
"""

from __future__ import annotations

import csv
import json
import math
import multiprocessing as mp
import os
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

# Table I of Li et al. (eps_T = 6 m, N_dec = 6, 1000 runs); the text says 98.4 % and 14 over-time.
PAPER_TABLE_I = {
    "runs": 1000, "success": 980, "spurious": 6, "over_time": 10, "success_rate": 0.980,
    "mean_dx_m": 3.27, "mean_dy_m": 0.00, "within_2m": 86, "within_2_5m": 802, "within_5_10m": 91,
    "mean_t_d_s": 218.48, "mean_t_mission_s": 387.98,
}

CSV_FIELDS = ["index", "seed", "outcome", "declared_x", "declared_y", "error_m", "dx_m", "dy_m",
              "downflow_m", "t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "verified", "collisions", "wall_s",
              "active_ticks", "t_arrive_s", "t_within_s", "min_distance_m", "lcdp_near", "t_no_contact_s",
              "t_search_s"]


def to_row(result: dict) -> dict:
    """A mission dict as missions.csv columns: the declared point split in x/y, the control ticks
    per behavior as ``name:ticks`` words (``find_plume:812 maintain_plume:301``)."""
    row = dict(result)
    d = result.get("declared")
    row["declared_x"], row["declared_y"] = (d if d else (None, None))
    ticks = result.get("active_ticks")
    row["active_ticks"] = " ".join(f"{k}:{v}" for k, v in ticks.items()) if ticks else None
    return row


def ticks_from_text(text: str) -> dict[str, int]:
    """The ``active_ticks`` column back to a dict (the inverse of ``to_row``)."""
    return {k: int(v) for k, v in (w.rsplit(":", 1) for w in text.split())}


def mission_seeds(seed: int, runs: int) -> list[int]:
    """Independent 32-bit mission seeds from one batch seed (SeedSequence, not seed+i)."""
    return [int(s) for s in np.random.SeedSequence(seed).generate_state(runs, dtype=np.uint32)]


def wilson_interval(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion k/n (good near 0 and 1)."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def _mean(xs: list[float]) -> float | None:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.mean(xs)) if xs else None


def mean_interval(xs: list[float], z: float = 1.959964) -> list[float] | None:
    """95 % interval of a mean (normal approximation, mean ± z s/√n): what a second batch's mean must
    fall in to count as the same method's (e.g. the plume map's exact and evidence-rate updates)."""
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    if len(xs) < 2:
        return None
    m, half = float(np.mean(xs)), z * float(np.std(xs, ddof=1)) / math.sqrt(len(xs))
    return [m - half, m + half]


def summarise(results: list[dict], wall_s: float) -> dict:
    """summary.json: the fixed keys (docs/missions.md, "Mission JSON") plus detail keys.

    Error statistics and the within-* counts are over successful missions, as in Table I
    ("86 of 980"); dx/dy are declared minus true source (map frame); ``mean_downflow_m`` is the
    same error projected on the mean flow direction (positive = down-flow of the source).
    """
    runs = len(results)
    succ = [r for r in results if r["outcome"] == "success"]
    errs = [r["error_m"] for r in succ]
    count = {o: sum(r["outcome"] == o for r in results) for o in ("success", "spurious", "over_time")}
    lo, hi = wilson_interval(count["success"], runs)
    return {
        "runs": runs,
        **count,
        "success_rate": count["success"] / runs if runs else None,
        "success_rate_ci95": [lo, hi],
        "mean_error_m": _mean(errs),
        "mean_dx_m": _mean([r["dx_m"] for r in succ]),
        "mean_dy_m": _mean([r["dy_m"] for r in succ]),
        "mean_downflow_m": _mean([r.get("downflow_m") for r in succ]),
        "within_2m": sum(e < 2.0 for e in errs),
        "within_2_5m": sum(2.0 <= e < 5.0 for e in errs),
        "within_5_10m": sum(5.0 <= e <= 10.0 for e in errs),
        "mean_t_d_s": _mean([r["t_d_s"] for r in succ]),
        "mean_error_ci95": mean_interval(errs),
        "mean_t_d_ci95": mean_interval([r["t_d_s"] for r in succ]),
        "mean_t_mission_s": _mean([r["t_mission_s"] for r in succ]),
        "mean_error_declared_m": _mean([r["error_m"] for r in results if r["declared"] is not None]),
        "collisions": sum(int(r.get("collisions") or 0) for r in results),
        "verified": sum(r.get("verified") is True for r in results),
        # the share of all control ticks each behavior was in control (the arbiter's choice)
        "active_share": _shares([r.get("active_ticks") or {} for r in results]),
        "wall_s": wall_s,
    }


def _shares(ticks: list[dict[str, int]]) -> dict[str, float]:
    total: dict[str, int] = {}
    for t in ticks:
        for k, v in t.items():
            total[k] = total.get(k, 0) + v
    n = sum(total.values())
    return {k: v / n for k, v in sorted(total.items())} if n else {}


def _fmt(x, spec=".2f"):
    return "—" if x is None else format(x, spec)


def table_one(s: dict, title: str = "") -> str:
    """Table I of the paper, ours beside the paper's figures."""
    p = PAPER_TABLE_I
    n, ns = s["runs"], s["success"]
    lo, hi = s["success_rate_ci95"]

    def pct(k, d):
        return f"{k} of {d} ({100 * k / d:.2f} %)" if d else f"{k} of {d}"

    rows = [
        ("Success rate", f"{pct(ns, n)}  95% CI {100 * lo:.1f}–{100 * hi:.1f} %", pct(p["success"], p["runs"])),
        ("Spurious / over limit", f"{s['spurious']} of {n} / {s['over_time']} of {n}",
         f"{p['spurious']} of {p['runs']} / {p['over_time']} of {p['runs']}"),
        ("Source error Δx̄, Δȳ (m)", f"{_fmt(s['mean_dx_m'])}, {_fmt(s['mean_dy_m'])}  (|e|̄ {_fmt(s['mean_error_m'])})",
         f"{p['mean_dx_m']:.2f}, {p['mean_dy_m']:.2f}"),
        ("Error within 2 m", pct(s["within_2m"], ns), pct(p["within_2m"], p["success"])),
        ("Error within 2–5 m", pct(s["within_2_5m"], ns), pct(p["within_2_5m"], p["success"])),
        ("Error within 5–10 m", pct(s["within_5_10m"], ns), pct(p["within_5_10m"], p["success"])),
        ("T̄_D declaration (s)", _fmt(s["mean_t_d_s"]), f"{p['mean_t_d_s']:.2f}"),
        ("T̄_T mission (s)", _fmt(s["mean_t_mission_s"]), f"{p['mean_t_mission_s']:.2f}"),
    ]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows + [("", "cpt")])
    lines = [f"TABLE I  PERFORMANCE OF SOURCE DECLARATION{'  — ' + title if title else ''}",
             f"{'':{w0}}  {'cpt':{w1}}  Li et al. (paper)"]
    lines += [f"{a:{w0}}  {b:{w1}}  {c}" for a, b, c in rows]
    lines.append(f"wall time {s['wall_s']:.1f} s for {n} missions")
    return "\n".join(lines)


class Progress:
    """A one-line progress bar with ETA on stderr (redrawn in place on a terminal).

    ``done`` missions were finished before (a resumed run): the ETA is from this run's pace only.
    """

    def __init__(self, total: int, stream=None, done: int = 0):
        stream = sys.stderr if stream is None else stream  # the stderr of now, not of import time
        self.total, self.stream, self.t0, self.done = total, stream, time.monotonic(), done
        self.start = done
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self._last_pct = -1

    def update(self, outcome: str, n: int = 1) -> None:
        """``n`` more missions finished (a Dask task brings several), the last one's outcome."""
        self.done += n
        el = time.monotonic() - self.t0
        eta = el / max(1, self.done - self.start) * (self.total - self.done)
        pct = int(100 * self.done / self.total)
        if not self.tty and pct // 10 == self._last_pct // 10 and self.done != self.total:
            return
        self._last_pct = pct
        bar = "#" * (pct * 30 // 100)
        line = f"[{bar:30s}] {self.done}/{self.total} {pct:3d}%  elapsed {el:6.1f} s  ETA {eta:6.1f} s  last: {outcome}"
        self.stream.write(("\r" + line) if self.tty else line + "\n")
        if self.tty and self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


def _worker(job: tuple[dict, int, int]) -> dict:
    from cpt_mission.mission import run_mission

    scenario, index, seed = job
    t0 = time.perf_counter()
    result = run_mission(scenario, seed)
    result["index"] = index
    result["wall_s"] = time.perf_counter() - t0
    return result


def run_batch(scenario: dict, seeds: list[int], workers: int, on_result: Callable[[dict], None] | None = None,
              indices: list[int] | None = None) -> tuple[list[dict], bool]:
    """Run missions in ``workers`` processes; return (finished results by index, interrupted?).

    ``indices``: the missions' indices in the batch (default 0, 1, ...; a resumed batch runs only
    the missing ones). ``on_result`` sees each mission as it finishes (``cpt montecarlo`` stores it
    then). Ctrl-C stops the pool and returns what finished, so partial batches are still written.
    """
    jobs = [(scenario, i, s) for i, s in zip(indices if indices is not None else range(len(seeds)), seeds,
                                             strict=True)]
    results: list[dict] = []
    interrupted = False
    if workers <= 1:
        try:
            for job in jobs:
                r = _worker(job)
                results.append(r)
                if on_result:
                    on_result(r)
        except KeyboardInterrupt:
            interrupted = True
    else:
        # fork: workers inherit the imported, JIT-compiled modules (no rclpy is loaded here)
        ctx = mp.get_context("fork")
        pool = ctx.Pool(workers, initializer=_ignore_sigint)
        try:
            for r in pool.imap_unordered(_worker, jobs, chunksize=1):
                results.append(r)
                if on_result:
                    on_result(r)
            pool.close()
        except KeyboardInterrupt:
            interrupted = True
            pool.terminate()
        finally:
            pool.join()
    results.sort(key=lambda r: r["index"])
    return results, interrupted


def _ignore_sigint():
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def write_outputs(out: Path, scenario: dict, results: list[dict], summary: dict, table: str) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    with open(out / "missions.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in results:
            w.writerow(to_row(r))
    (out / "table1.txt").write_text(table + "\n")
    (out / "scenario.json").write_text(json.dumps(scenario, indent=2) + "\n")
    return [out / "summary.json", out / "missions.csv", out / "table1.txt", *plot_batch(out, scenario, results)]


def plot_batch(out: Path, scenario: dict, results: Iterable[dict]) -> list[Path]:
    """Figures: declared points around the source, error histogram, T_D distribution."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results = list(results)
    sx, sy = scenario["source"]
    decl = [r for r in results if r["declared"] is not None]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    ax = axes[0]
    colours = {"success": "tab:green", "spurious": "tab:red"}
    for o, c in colours.items():
        pts = np.array([r["declared"] for r in decl if r["outcome"] == o]).reshape(-1, 2)
        ax.scatter(pts[:, 0], pts[:, 1], s=8, c=c, label=f"{o} ({len(pts)})", alpha=0.6)
    ax.plot([sx], [sy], "k*", ms=14, label="true source")
    ax.add_patch(plt.Circle((sx, sy), scenario["mission"]["success_radius"], fill=False, ls="--", color="gray"))
    ax.set_aspect("equal")
    ax.set_xlim(sx - 15, sx + 15)
    ax.set_ylim(sy - 15, sy + 15)
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_title("declared sources")
    ax.legend(fontsize=8, loc="upper right")
    errs = [r["error_m"] for r in decl]
    axes[1].hist(errs, bins=np.arange(0, max(errs + [12]) + 0.5, 0.5), color="tab:blue")
    for x in (2, 5, 10):
        axes[1].axvline(x, color="gray", ls="--", lw=0.8)
    axes[1].set_xlabel("declaration error (m)")
    axes[1].set_title("error histogram")
    tds = [r["t_d_s"] for r in results if r.get("t_d_s") is not None]
    axes[2].hist(tds, bins=30, color="tab:orange")
    axes[2].set_xlabel("T_D (s)")
    axes[2].set_title("declaration time T_D")
    fig.tight_layout()
    path = out / "montecarlo.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return [path]


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)))
