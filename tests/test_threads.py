"""BLAS/OpenMP thread settings: pinned for good by a process that owns itself, scoped for library calls."""

import os

import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from uqbrake.run.threads import THREAD_ENV_VARS, blas_threads


def pools():
    return {d["filepath"]: d["num_threads"] for d in threadpool_info()}


def test_blas_threads_limits_inside_and_restores_pools_and_environment():
    with threadpool_limits(limits=2):
        before = pools()
        if all(n == 1 for n in before.values()):
            pytest.skip("no thread pool here accepts two threads")
        os.environ.pop("BLIS_NUM_THREADS", None)
        env = {v: os.environ.get(v) for v in THREAD_ENV_VARS}
        with blas_threads(1):
            inside = pools()
            assert all(inside[p] == 1 for p in before)
            assert all(os.environ[v] == "1" for v in THREAD_ENV_VARS)
        assert pools() == before
        assert {v: os.environ.get(v) for v in THREAD_ENV_VARS} == env  # an unset variable is unset again


def test_blas_threads_restores_after_an_exception():
    with threadpool_limits(limits=2):
        before = pools()
        with pytest.raises(RuntimeError, match="oracle failed"):
            with blas_threads(1):
                raise RuntimeError("oracle failed")
        assert pools() == before


def test_blas_threads_restores_torch_when_it_is_loaded():
    torch = pytest.importorskip("torch")
    n = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        with blas_threads(1):
            assert torch.get_num_threads() == 1
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(n)


def test_thread_count_below_one_is_refused():
    with pytest.raises(ValueError, match="must be >= 1, got 0"):
        with blas_threads(0):
            pass
