"""BLAS/OpenMP thread counts: pinned for good by a process that owns itself, scoped for library calls.

One thread is what the runner computes with: on the 2-core project machine OpenBLAS with two
threads made a small least-squares solve about 150 times slower, and the sparse eigensolvers gain
nothing from a second thread. Who sets it:

* a process that owns itself (the ``uqbrake`` command line, a worker process the runner starts,
  a benchmark script, the test suite) calls :func:`pin_blas_threads` once, for good;
* a library function called from someone else's process (a notebook calling
  :func:`uqbrake.run.runner.run_study`) computes inside :func:`blas_threads`, which restores the
  caller's settings on exit.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["THREAD_ENV_VARS", "blas_threads", "pin_blas_threads"]

#: Environment variables read by BLAS and OpenMP runtimes when they are loaded.
THREAD_ENV_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")


def _check(n: int) -> int:
    if int(n) < 1:
        raise ValueError(f"number of BLAS threads must be >= 1, got {n}")
    return int(n)


def _torch():
    """The torch module when it has been imported already (it is never imported here), else ``None``."""
    return sys.modules.get("torch")


def _set_env_and_torch(n: int) -> None:
    """The part both entry points share: :data:`THREAD_ENV_VARS` and torch's intra-op pool set to ``n``."""
    for var in THREAD_ENV_VARS:
        os.environ[var] = str(n)
    torch = _torch()
    if torch is not None:
        torch.set_num_threads(n)


def pin_blas_threads(n: int = 1) -> None:
    """Limit the BLAS/OpenMP pools of this process (and of children it starts) to ``n`` threads, for good.

    Sets the environment variables :data:`THREAD_ENV_VARS` (for libraries loaded and processes
    started later) and, through threadpoolctl, the pools already loaded. Torch's intra-op pool is
    limited too when torch has been imported. Only for a process that owns itself; library code
    uses :func:`blas_threads`.

    Parameters
    ----------
    n : int
        Threads per pool, at least 1.

    Raises
    ------
    ValueError
        ``n < 1``.
    """
    n = _check(n)
    from threadpoolctl import threadpool_limits

    _set_env_and_torch(n)
    threadpool_limits(limits=n)


@contextmanager
def blas_threads(n: int = 1) -> Iterator[None]:
    """Compute with ``n`` BLAS/OpenMP threads inside the ``with`` block; restore the caller's settings on exit.

    Inside the block the same limits hold as after :func:`pin_blas_threads` (environment
    variables, the loaded pools through :class:`threadpoolctl.threadpool_limits`, torch's intra-op
    pool when torch has been imported). On exit the pools, the environment variables and torch's
    thread count are what they were on entry, also when the block raises. A library loaded for
    the first time inside the block keeps the limit it read on loading.

    Parameters
    ----------
    n : int
        Threads per pool, at least 1.

    Raises
    ------
    ValueError
        ``n < 1``.
    """
    n = _check(n)
    from threadpoolctl import threadpool_limits

    env = {var: os.environ.get(var) for var in THREAD_ENV_VARS}
    torch = _torch()
    torch_threads = torch.get_num_threads() if torch is not None else None
    try:
        _set_env_and_torch(n)
        with threadpool_limits(limits=n):
            yield
    finally:
        for var, value in env.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value
        if torch is not None:
            torch.set_num_threads(torch_threads)
