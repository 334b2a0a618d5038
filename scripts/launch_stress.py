#!/usr/bin/env python3
"""Launch the graph back to back and count what a flaky graph would show: hangs, stuck teardowns,
leftover processes, incomplete mission JSONs; report the slowest stop.

    .venv/bin/python scripts/launch_stress.py --seeds 1:150 --modes composed,isolated --out /tmp/stress
    .venv/bin/python scripts/launch_stress.py --set t_max=120 ...   # each mission ends by T_max sooner

Each launch is `cpt launch --seed S --json [--isolated] --run-dir OUT/<mode>-<seed>`, the modes
interleaved seed by seed (composed S, isolated S, composed S+1, ...), each under a wall bound (--bound);
a launch still running then is a hang (its process group is killed). After each launch every pid of its
run folder must be gone and no process may still name its run folder. One line per launch; the summary
(also OUT/summary.json) at the end. Exit 0 only when every launch was clean.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

#: the mission JSON's fixed keys (docs/missions.md, "Mission JSON")
FIXED = ("outcome", "declared", "error_m", "t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "seed")
#: what a clean launch's JSON never holds
FAULTS = ("teardown_stuck", "failed_nodes", "dead_nodes", "degraded_ticks", "error")


def seeds(text: str) -> list[int]:
    a, sep, b = text.partition(":")
    return list(range(int(a), int(b) + 1)) if sep else [int(x) for x in text.split(",")]


def leftovers(run_dir: Path) -> list[str]:
    """Processes still alive from a launch: its pids, or any process whose command line names its run folder."""
    out = []
    try:
        pids = json.loads((run_dir / "pids.json").read_text())
    except (OSError, ValueError):
        pids = {}
    for key, pid in pids.items():
        try:
            os.kill(int(pid), 0)
            out.append(f"{key} (pid {pid})")
        except ProcessLookupError:
            pass
        except PermissionError:
            out.append(f"{key} (pid {pid})")
    needle = str(run_dir).encode()
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            if needle in (proc / "cmdline").read_bytes():
                out.append(f"pid {proc.name}")
        except OSError:
            continue
    return sorted(set(out))


def one(cpt: str, seed: int, mode: str, out: Path, bound: float, sets: list[str] = ()) -> dict:
    run_dir = out / f"{mode}-{seed}"
    argv = [cpt, "launch", "--seed", str(seed), "--json", "--run-dir", str(run_dir),
            *(x for kv in sets for x in ("--set", kv))]
    if mode == "isolated":
        argv.append("--isolated")
    t0 = time.monotonic()
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    row: dict = {"seed": seed, "mode": mode}
    try:
        stdout, stderr = p.communicate(timeout=bound)
        row["hang"] = False
    except KeyboardInterrupt:  # the run is being stopped: stop this launch as a user would, then say so
        os.killpg(p.pid, signal.SIGINT)
        try:
            p.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
        raise
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        stdout, stderr = p.communicate()
        row["hang"] = True
    row["wall_s"] = round(time.monotonic() - t0, 1)
    row["rc"] = p.returncode
    try:
        result = json.loads(stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        result = {}
    row["complete"] = bool(result) and all(k in result for k in FIXED) and result.get("outcome") is not None
    row["faults"] = {k: result[k] for k in FAULTS if result.get(k)}
    row["stop_s"] = result.get("stop_s")
    row["outcome"] = result.get("outcome")
    row["leftovers"] = leftovers(run_dir)
    row["clean"] = (not row["hang"] and row["rc"] == 0 and row["complete"] and not row["faults"]
                    and not row["leftovers"])
    if not row["clean"]:
        row["stderr_tail"] = stderr.strip().splitlines()[-3:]
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="1:150", help="S:E (inclusive) or a comma list (default 1:150)")
    ap.add_argument("--modes", default="composed,isolated", help="composed and/or isolated (default both)")
    ap.add_argument("--out", default="runs/stress", help="folder for the run folders and summary.json")
    ap.add_argument("--bound", type=float, default=900.0, help="wall s after which a launch counts as hung")
    ap.add_argument("--cpt", default=str(Path(sys.executable).parent / "cpt"), help="the cpt executable")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override for every launch, e.g. t_max=120: shorter missions, the same "
                         "start and stop (repeatable)")
    a = ap.parse_args(argv)
    modes = [m for m in a.modes.split(",") if m]
    if not modes or set(modes) - {"composed", "isolated"}:
        ap.error(f"--modes {a.modes}: expected composed and/or isolated")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    load0, t0 = os.getloadavg(), time.monotonic()
    rows = []
    todo = [(s, m) for s in seeds(a.seeds) for m in modes]
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # SIGTERM stops the run as Ctrl-C does
    with contextlib.suppress(ValueError):
        signal.signal(signal.SIGINT, signal.default_int_handler)  # even when started in the background
    interrupted = False
    for i, (seed, mode) in enumerate(todo, 1):
        try:
            row = one(a.cpt, seed, mode, out, a.bound, a.sets)
        except KeyboardInterrupt:
            interrupted = True
            print(f"stopped after {len(rows)} of {len(todo)} launches; the summary covers those", file=sys.stderr)
            break
        rows.append(row)
        print(f"[{i}/{len(todo)}] seed {seed} {mode}: {'clean' if row['clean'] else 'NOT CLEAN'} "
              f"outcome={row['outcome']} wall={row['wall_s']} s stop={row['stop_s']} s"
              + ("" if row["clean"] else f" {json.dumps({k: row[k] for k in row if k not in ('seed', 'mode')})}"),
              flush=True)
    stops = [r for r in rows if r["stop_s"] is not None]
    slowest = max(stops, key=lambda r: r["stop_s"], default=None)
    summary = {
        "launches": len(rows), "planned": len(todo), "interrupted": interrupted, "sets": a.sets, "by_mode": {m: sum(r["mode"] == m for r in rows) for m in modes},
        "clean": sum(r["clean"] for r in rows), "hangs": sum(r["hang"] for r in rows),
        "teardown_stuck": sum("teardown_stuck" in r["faults"] for r in rows),
        "faults": sum(bool(r["faults"]) for r in rows), "nonzero_exit": sum(r["rc"] != 0 for r in rows),
        "incomplete_json": sum(not r["complete"] for r in rows),
        "with_leftovers": sum(bool(r["leftovers"]) for r in rows),
        "slowest_stop_s": slowest and slowest["stop_s"],
        "slowest_stop": slowest and f"seed {slowest['seed']} {slowest['mode']}",
        "max_wall_s": max((r["wall_s"] for r in rows), default=None),
        "wall_s": round(time.monotonic() - t0, 1), "load_before": [round(x, 2) for x in load0],
        "load_after": [round(x, 2) for x in os.getloadavg()],
        "not_clean": [r for r in rows if not r["clean"]],
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps({k: v for k, v in summary.items() if k != "not_clean"}))
    if interrupted:
        return 130
    return 0 if summary["clean"] == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
