"""Pin BLAS/OpenMP threads: on the 2-core project machine OpenBLAS with 2 threads made a small
least-squares solve about 150x slower, and sparse eigensolvers gain nothing from a second thread
(``../shared/notes``). Worker processes and tests call :func:`pin_blas_threads` first."""

from __future__ import annotations

import os

__all__ = ["pin_blas_threads", "THREAD_ENV_VARS"]

THREAD_ENV_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")


def pin_blas_threads(n: int = 1) -> None:
    """Limit BLAS/OpenMP pools of this process (and of children it starts) to ``n`` threads.

    Sets the environment variables (for processes started later) and, through threadpoolctl,
    the pools already loaded in this process. Torch's intra-op pool is limited too when torch
    has been imported.
    """
    if int(n) < 1:
        raise ValueError(f"number of BLAS threads must be >= 1, got {n}")
    for var in THREAD_ENV_VARS:
        os.environ[var] = str(int(n))
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=int(n))
    import sys

    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(int(n))
