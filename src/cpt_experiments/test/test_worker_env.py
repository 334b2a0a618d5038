"""cpt's own Dask workers run numerical code as a plain process does: no allocator setting that
turns every large buffer into an mmap, BLAS on one thread (docs/performance.md, "Where users run")."""

from __future__ import annotations

import os

from cpt_experiments import dask_run


def _env() -> tuple[str | None, str | None]:
    return os.environ.get("MALLOC_TRIM_THRESHOLD_"), os.environ.get("OPENBLAS_NUM_THREADS")


def test_the_local_clusters_workers_have_no_malloc_trim_threshold_and_one_blas_thread(monkeypatch):
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)  # an earlier nanny of this process set it
    with dask_run.connect(None, 1) as cluster:
        env = cluster.client.run(_env)
    assert list(env.values()) == [(None, "1")]
