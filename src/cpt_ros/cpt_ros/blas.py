"""One BLAS thread per cpt process (threadpoolctl), ROS-free.

OpenBLAS starts a thread per core. cpt's products are small (the plume map's 40 × 600 · 600 × 40
per tick is the largest) and its parallelism is across processes (nodes, Monte Carlo workers), so a
second BLAS thread gains nothing and, when the other core is busy, spins waiting for it: a refined +
map mission cost 6.8 s of CPU instead of 0.9 s at load 4–6, a paper mission 15 % more (docs/performance.md).
Mission results are unchanged (byte-identical JSONs, test_results_unchanged).
"""

from __future__ import annotations

_done = False


def one_blas_thread() -> None:
    """Limit every BLAS of this process to one thread (once). numba's ``np.dot`` calls scipy's
    OpenBLAS, numpy has its own: scipy's is loaded here so both are limited."""
    global _done
    if _done:
        return
    import scipy.linalg.cython_blas  # noqa: F401 - the library numba's np.dot calls
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")
    _done = True
