"""Running a plan's pending missions as Dask tasks (a local cluster or ``--scheduler``), each finished
task appended to the store at once; the workers' cpt version checked first; progress lines.
"""

from __future__ import annotations

import json
import logging
import math
import sys
import time
import uuid
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import cpt_experiments
from cpt_experiments import montecarlo as mc
from cpt_experiments.plan import Plan, Store
from cpt_mission.errors import CptError

log = logging.getLogger(__name__)
# A task's missions: up to 50 while much is left, so Dask's cost per task (~5 ms measured with 2
# workers) is ~0.03 % of a task (50 x ~0.3 s); fewer towards the end so the workers finish
# together (a 1000-mission run ends with single-mission tasks: ~1.5 % of those few tasks).
MIN_BATCH, MAX_BATCH = 1, 50
#: dask config for cpt's own local cluster. The nanny's default pre-spawn environment sets
#: MALLOC_TRIM_THRESHOLD_=65536 in every worker, which turns off glibc's dynamic mmap threshold: each
#: buffer over 128 kB a tick allocates is then mapped and unmapped every time (the plume map's
#: ~200 kB chains once cost ~86 page faults per tick, 3x its plain-process time). Unset for our
#: workers; the BLAS/OpenMP one-thread settings of the same block stay (a worker runs one mission).
WORKER_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}


class VersionMismatch(RuntimeError):
    """A worker's cpt is not the client's: its missions might differ, so it must not run them."""


def worker_cpt_version() -> str:
    return cpt_experiments.__version__


def _worker_address() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return ""


def run_task(jobs: list[tuple[int, int, int]], scenarios: dict[int, dict], client_version: str) -> dict:
    """One Dask task: run missions (cell, index, seed) here; the mission dicts (+ cell, index, wall_s)
    and the worker that ran them (for progress lines only)."""
    if cpt_experiments.__version__ != client_version:
        raise VersionMismatch(f"Dask worker {_worker_address()} runs cpt {cpt_experiments.__version__}, "
                              f"this client cpt {client_version}")
    from cpt_mission.mission import run_mission

    out = []
    for cell, index, seed in jobs:
        t0 = time.perf_counter()
        r = run_mission(scenarios[cell], seed)
        r["cell"], r["index"], r["wall_s"] = cell, index, time.perf_counter() - t0
        out.append(r)
    return {"worker": _worker_address(), "missions": out}


def guided_batch(remaining: int, nthreads: int) -> int:
    """Missions in the next task: large while much is left, small at the end so workers finish together."""
    return min(MAX_BATCH, max(MIN_BATCH, math.ceil(remaining / (4 * max(1, nthreads)))))


@dataclass
class Cluster:
    """A connected Dask client and what the run reports about it."""

    client: Any
    description: str
    local: bool

    def nthreads(self) -> int:
        return max(1, sum(self.client.nthreads().values()))


def _check_workers(client: Any, where: str) -> None:
    mine = cpt_experiments.__version__
    versions = client.run(worker_cpt_version, on_error="return")
    for addr, v in sorted(versions.items()):
        if isinstance(v, BaseException):
            raise CptError(f"Dask worker {addr} at {where} cannot run cpt ({type(v).__name__}: {v}); "
                           f"install cpt {mine} on every worker")
        if v != mine:
            raise CptError(f"Dask worker {addr} at {where} runs cpt {v}, this client cpt {mine}: refused; "
                           "install the same cpt on every worker")


@contextmanager
def connect(scheduler: str | None, workers: int, worker_timeout: float = 60.0) -> Iterator[Cluster]:
    """A Dask client: an in-process LocalCluster of ``workers`` processes on 127.0.0.1, or ``scheduler``.

    The local cluster binds the loopback interface only (scheduler, workers, nannies and their
    HTTP endpoints on random ports): nothing is reachable from outside the host. One thread per
    worker process, as a mission holds the GIL.
    """
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise CptError(f"dask.distributed is not installed ({exc}); make setup installs it") from None
    cluster = client = None
    try:
        if scheduler is None:
            try:
                with dask.config.set(WORKER_CONFIG):
                    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                           dashboard_address="127.0.0.1:0", worker_dashboard_address=None,
                                           silence_logs=logging.ERROR)
                client = Client(cluster)
            except Exception as exc:  # noqa: BLE001 - any start-up failure is one line for the user
                raise CptError(f"cannot start a local Dask cluster: {type(exc).__name__}: {exc}", code=1) from None
            desc = f"local Dask cluster, {workers} worker process{'es' if workers != 1 else ''} on 127.0.0.1"
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise CptError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({exc})") from None
            try:
                client.wait_for_workers(1, timeout=worker_timeout)
            except TimeoutError:
                raise CptError(f"--scheduler {scheduler}: no Dask worker joined within {worker_timeout:.0f} s; "
                               f"start some with `dask worker {scheduler} --nthreads 1`", code=1) from None
            desc = f"Dask scheduler {scheduler}"
        _check_workers(client, scheduler or "the local cluster")
        c = Cluster(client, desc, scheduler is None)
        desc += f", {c.nthreads()} threads"
        c.description = desc
        yield c
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def execute(cluster: Cluster, plan: Plan, pending: list[tuple[int, int, int]], store: Store,
            on_task: Callable[[list[dict], str], None] | None = None, batch: int | None = None) -> bool:
    """Run the pending missions as Dask tasks, appending each finished task to the store.

    Tasks are submitted a window at a time (two per worker thread) so a 10^6-mission run holds
    few futures and the batch size can shrink towards the end (``guided_batch``); a worker lost
    mid-task is the scheduler's business (it re-runs the task elsewhere). Returns True if
    interrupted by Ctrl-C: the finished tasks are stored, the rest are cancelled.
    """
    from concurrent.futures import CancelledError

    from distributed import KilledWorker, as_completed

    client, version = cluster.client, cpt_experiments.__version__
    queue = deque(pending)
    scenarios = {c.index: c.scenario for c in plan.cells}
    ac = as_completed()
    tag = uuid.uuid4().hex[:8]
    state = {"n": 0, "nthreads": cluster.nthreads(), "checked": time.monotonic()}

    def submit_more() -> None:
        if time.monotonic() - state["checked"] > 5.0:  # workers may join or leave
            state["nthreads"], state["checked"] = cluster.nthreads(), time.monotonic()
        while queue and ac.count() < 2 * state["nthreads"]:
            size = batch or guided_batch(len(queue), state["nthreads"])
            jobs = [queue.popleft() for _ in range(min(size, len(queue)))]
            cells = {c for c, _, _ in jobs}
            state["n"] += 1
            fut = client.submit(run_task, jobs, {c: scenarios[c] for c in cells}, version,
                                key=f"cpt-missions-{tag}-{state['n']}", pure=False)
            ac.add(fut)

    try:
        submit_more()
        for fut in ac:
            try:
                done = fut.result()
            except VersionMismatch as exc:
                raise CptError(f"{exc}: refused; install the same cpt on every worker") from None
            except (KilledWorker, CancelledError, OSError) as exc:
                # the cluster lost the task (its workers kept dying) or the scheduler went away
                why = (str(exc).splitlines() or [""])[0][:160]
                raise CptError(f"the Dask cluster lost a task ({type(exc).__name__}: {why}); "
                               f"the finished missions are stored: continue with --resume {store.out}", code=1) from None
            fut.release()
            store.append(done["missions"])
            if on_task:
                on_task(done["missions"], done["worker"])
            submit_more()
    except KeyboardInterrupt:
        _cancel(client, ac)
        return True
    except BaseException:
        _cancel(client, ac)
        raise
    return False


def _cancel(client: Any, ac: Any) -> None:
    try:
        pending = list(ac.futures)
        if pending:
            client.cancel(pending)
    except Exception:  # noqa: BLE001 - best effort while stopping; closing the client cancels too
        log.debug("cancel failed", exc_info=True)


# ------------------------------------------------------------------------------------- progress
class TaskProgress:
    """One bar over all missions with ETA (stderr); with ``json_lines`` a JSON line a task instead,
    with the completion of each cell the task touched, for scripts."""

    def __init__(self, plan: Plan, done: set[tuple[int, int]], json_lines: bool = False, stream=None):
        stream = sys.stderr if stream is None else stream  # the stderr of now, not of import time
        self.plan, self.json_lines, self.stream = plan, json_lines, stream
        self.total, self.start_done = plan.total, len(done)
        self.done = len(done)
        self.cell_done = [0] * len(plan.cells)
        for c, _ in done:
            self.cell_done[c] += 1
        self.t0 = time.monotonic()
        self.bar = None if json_lines else mc.Progress(self.total, stream=stream, done=self.done)

    def restart_clock(self) -> None:
        """Time from when the cluster is up: its start-up is not the missions' pace."""
        self.t0 = time.monotonic()
        if self.bar is not None:
            self.bar.t0 = self.t0

    def eta(self) -> float | None:
        new = self.done - self.start_done
        if new <= 0:
            return None
        return (time.monotonic() - self.t0) / new * (self.total - self.done)

    def update(self, results: list[dict], worker: str = "") -> None:
        self.done += len(results)
        for r in results:
            self.cell_done[r["cell"]] += 1
        if self.bar is not None:
            self.bar.update(results[-1]["outcome"] if results else "", n=len(results))
            return
        cells = sorted({r["cell"] for r in results})
        eta = self.eta()
        line = {"event": "progress", "done": self.done, "total": self.total,
                "elapsed_s": round(time.monotonic() - self.t0, 2), "eta_s": None if eta is None else round(eta, 1),
                "worker": worker,
                "cells": [{"cell": c, "params": self.plan.cells[c].params, "done": self.cell_done[c],
                           "total": self.plan.runs} for c in cells]}
        self.stream.write(json.dumps(line) + "\n")
        self.stream.flush()
