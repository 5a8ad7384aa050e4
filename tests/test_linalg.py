"""The shared dense and sparse helpers: the threaded sparse product gives the single-threaded bits."""

import numpy as np
import pytest
import scipy.sparse as sp

from oracle.linalg import blas_threads, real_times_complex, sparse_times_dense


@pytest.fixture
def banded():
    rng = np.random.default_rng(3)
    n = 5000
    rows = np.repeat(np.arange(n), 40)
    cols = (rows + rng.integers(-200, 200, rows.size)) % n
    keep = rows != 17  # an empty row
    A = sp.csr_matrix((rng.standard_normal(keep.sum()), (rows[keep], cols[keep])), shape=(n, n))
    return A, rng


@pytest.mark.parametrize("threads", [1, 2, 3, 7])
def test_threaded_sparse_product_has_the_same_bits(banded, threads):
    A, rng = banded
    X = np.asfortranarray(rng.standard_normal((A.shape[1], 64)))  # 12.8M entry-columns: split
    np.testing.assert_array_equal(sparse_times_dense(A, X, threads), A @ X)
    x = rng.standard_normal(A.shape[1])
    np.testing.assert_array_equal(sparse_times_dense(A, x, threads), A @ x)  # below the split: one thread
    np.testing.assert_array_equal(sparse_times_dense(A.tocsc(), X, threads), A @ X)


def test_default_threads_follow_the_blas_setting():
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        assert blas_threads() == 1
    assert blas_threads() >= 1


def test_real_times_complex(banded):
    A, rng = banded
    B = rng.standard_normal((A.shape[1], 3)) + 1j * rng.standard_normal((A.shape[1], 3))
    np.testing.assert_allclose(real_times_complex(A, B), A.astype(complex) @ B, rtol=1e-13, atol=1e-12)
