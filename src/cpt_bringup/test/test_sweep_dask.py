"""cpt sweep on real Dask clusters (all on 127.0.0.1): interrupt + resume, a killed worker, a foreign cpt.

One small grid (2 cells x 4 missions, batches of 2) is the reference: an uninterrupted run on the
default local cluster. Every other run must reproduce its per-mission rows exactly (all columns
but wall time): one stopped by SIGINT and resumed, one on a separate scheduler + 2 workers of
which one is SIGKILLed mid-run, and `cpt montecarlo --executor pool` (the old pool) for one cell.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from cpt_ros.waits import wait_until

GRID = ["--grid", "declare.n_dec=4,6"]
# a 10 Hz fluorometer and home near the source: ~0.13 s missions, all kinds of rows still differ by seed
SETS = ["--set", "sensors.fluorometer.rate=10", "--set", "home=[35,-5]"]
COMMON = [*GRID, "--runs", "4", "--seed", "11", *SETS, "--batch", "2"]
TIMEOUT = 240


def cpt(*args: str, **kw) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    return subprocess.Popen([sys.executable, "-m", "cpt_bringup.cli.main", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, **kw)


def finish(p: subprocess.Popen) -> tuple[int, str, str]:
    out, err = p.communicate(timeout=TIMEOUT)
    return p.returncode, out, err


def rows(path: Path) -> list[dict]:
    """missions.csv without the wall time: what must be identical between runs."""
    out = list(csv.DictReader(open(path)))
    for r in out:
        r.pop("wall_s")
    return out


def listening_hosts(pids: list[int]) -> set[str]:
    """The addresses every listening TCP socket of these processes (and their children) is bound to."""
    hosts = set()
    for pid in pids:
        procs = [psutil.Process(pid), *psutil.Process(pid).children(recursive=True)]
        for pr in procs:
            try:
                conns = pr.net_connections(kind="inet")
            except psutil.NoSuchProcess:
                continue
            hosts |= {c.laddr.ip for c in conns if c.status == psutil.CONN_LISTEN}
    return hosts


def progress_lines(p: subprocess.Popen):
    """The JSON progress lines of a `--json` run, as they come (stderr)."""
    for line in p.stderr:
        if line.startswith("{"):
            yield json.loads(line)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ref") / "sweep"
    rc, _, err = finish(cpt("sweep", *COMMON, "--out", str(out), "--workers", "2"))
    assert rc == 0, err
    return out


@pytest.mark.slow
def test_sigint_then_resume_gives_the_uninterrupted_runs_files_and_binds_only_loopback(reference, tmp_path):
    out = tmp_path / "sweep"
    p = cpt("sweep", *COMMON, "--out", str(out), "--workers", "2", "--json")
    seen = []
    for line in progress_lines(p):
        if line["event"] == "progress":
            seen.append(line)
            hosts = listening_hosts([p.pid])  # client, scheduler, nannies, workers: loopback only
            p.send_signal(signal.SIGINT)
            break
    rc, _, err = finish(p)
    assert rc == 130 and "--resume" in err, err
    assert hosts and hosts <= {"127.0.0.1"}, hosts
    stored = (out / "store" / "missions.csv").read_text().splitlines()[1:]
    assert 2 <= len(stored) < 8, "stopped after some tasks, before the end"
    assert not (out / "sweep.csv").exists()

    rc, text, err = finish(cpt("sweep", "--resume", str(out), "--workers", "2"))
    assert rc == 0, err
    assert f"{len(stored)} stored" in err
    assert rows(out / "missions.csv") == rows(reference / "missions.csv")
    assert len(rows(out / "missions.csv")) == 8

    def cells(d: Path):
        doc = json.loads((d / "sweep.json").read_text())
        for c in doc["cells"]:
            c["summary"].pop("wall_s")
        return doc["cells"], doc["best"]["params"]

    assert cells(out) == cells(reference)
    assert (out / "heatmap.png").read_bytes() == (reference / "heatmap.png").read_bytes()
    assert seen[0]["cells"][0]["total"] == 4 and "done" in seen[0]["cells"][0]


@pytest.mark.slow
def test_a_sweep_cell_equals_montecarlo_on_the_same_seeds_with_the_old_pool(reference, tmp_path):
    out = tmp_path / "mc"
    p = cpt("montecarlo", "--runs", "4", "--seed", "11", *SETS,
            "--set", "declare.n_dec=6", "--executor", "pool", "--workers", "1", "--out", str(out), "--json")
    rc, text, err = finish(p)
    assert rc == 0, err
    cell = [{k: v for k, v in r.items() if k not in ("cell", "declare.n_dec")}
            for r in rows(reference / "missions.csv") if r["declare.n_dec"] == "6"]
    assert rows(out / "missions.csv") == cell
    mc_summary = json.loads(text)
    sweep_cell = next(c for c in json.loads((reference / "sweep.json").read_text())["cells"]
                      if c["params"] == {"declare.n_dec": 6})["summary"]
    assert {k: v for k, v in sweep_cell.items() if k != "wall_s"} == \
        {k: mc_summary[k] for k in sweep_cell if k != "wall_s"}


def _start(args: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=open(log, "w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A real `dask scheduler` and two `dask worker` processes (no nanny: a kill is a lost machine)."""
    d = tmp_path_factory.mktemp("cluster")
    procs = []
    try:
        sched = _start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                        "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(d / "s.json")], d / "s.log")
        procs.append(sched)

        def scheduler_address() -> str | None:
            """The address in the scheduler's file, once the file is complete (it may be caught half written)."""
            try:
                return json.loads((d / "s.json").read_text())["address"]
            except (OSError, ValueError, KeyError):
                return None

        address = wait_until(scheduler_address, "the scheduler's file", lambda: time.sleep(0.2), procs=[sched],
                             detail=lambda: (d / "s.log").read_text()[-2000:])
        assert address.startswith("tcp://127.0.0.1:")

        def worker(name: str, *extra: str) -> subprocess.Popen:
            w = _start(["worker", address, "--host", "127.0.0.1", "--no-dashboard", "--dashboard-address",
                        "127.0.0.1:0", "--nthreads", "1", "--no-nanny", "--name", name,
                        "--local-directory", str(d / name), *extra], d / f"{name}.log")
            procs.append(w)
            return w

        workers = [worker("w0"), worker("w1")]
        from distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
            names = {w["name"]: a for a, w in c.scheduler_info()["workers"].items()}
        yield {"address": address, "procs": dict(zip(("w0", "w1"), workers, strict=True)), "names": names,
               "scheduler": sched, "worker": worker, "dir": d}
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.mark.slow
def test_sweep_survives_a_sigkilled_worker_and_equals_the_local_run(reference, cluster, tmp_path):
    from distributed import Client

    out = tmp_path / "sweep"
    by_addr = {a: n for n, a in cluster["names"].items()}
    killed, after, lost = None, [], []
    with Client(cluster["address"], timeout="30s") as c:
        p = cpt("sweep", *COMMON, "--out", str(out), "--scheduler", cluster["address"], "--json")
        for line in progress_lines(p):
            if line["event"] != "progress":
                continue
            if killed is None:
                # after the first task, kill a worker while it runs one: wait until one does (when the first
                # progress line is read, a loaded machine's scheduler may be between two tasks: none assigned)
                busy = wait_until(lambda: {a: t for a, t in c.processing().items() if t}, "a worker running a task",
                                  deadline_s=60, procs=[p])
                addr = line["worker"] if line["worker"] in busy else next(iter(busy))
                lost = busy[addr]
                killed = by_addr[addr]
                hosts = listening_hosts([cluster["scheduler"].pid, *(w.pid for w in cluster["procs"].values())])
                cluster["procs"][killed].send_signal(signal.SIGKILL)
            else:
                after.append(line)
        rc, text, err = finish(p)
    assert lost, "the killed worker was running a task: it had to be run again elsewhere"
    assert rc == 0, err
    assert hosts <= {"127.0.0.1"}, hosts
    survivor = cluster["names"]["w1" if killed == "w0" else "w0"]
    assert survivor in {a["worker"] for a in after}, "the other worker carried on"
    stored = list(csv.DictReader(open(out / "store" / "missions.csv")))
    keys = [(r["cell"], r["index"]) for r in stored]
    assert len(keys) == len(set(keys)) == 8, "every mission exactly once"
    assert rows(out / "missions.csv") == rows(reference / "missions.csv")


@pytest.mark.slow
def test_a_worker_with_another_cpt_version_is_refused_with_one_line(cluster, tmp_path):
    pre = tmp_path / "other_cpt.py"
    pre.write_text("import cpt_experiments\ncpt_experiments.__version__ = '0.0.0-other'\n")
    bad = cluster["worker"]("bad", "--preload", str(pre))
    from distributed import Client

    def names(c) -> set[str]:
        return {w["name"] for w in c.scheduler_info()["workers"].values()}

    with Client(cluster["address"], timeout="30s") as c:
        try:
            wait_until(lambda: "bad" in names(c), "the other cpt's worker registered", procs=[bad])
            rc, _, err = finish(cpt("sweep", *COMMON, "--out", str(tmp_path / "s"), "--scheduler",
                                    cluster["address"]))
        finally:
            # the cluster is the module's: a sweep of a later test would be refused while this worker stays
            bad.terminate()
            bad.wait(timeout=60)
            wait_until(lambda: "bad" not in names(c), "the scheduler dropped the other cpt's worker")
    assert rc == 2
    assert "runs cpt 0.0.0-other, this client cpt" in err and "refused" in err
    assert len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "s").exists()  # no mission ran; the new run folder is removed again
