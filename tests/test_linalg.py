"""The shared dense and sparse helpers: the threaded sparse product gives the single-threaded bits."""

import numpy as np
import pytest
import scipy.sparse as sp

from oracle.linalg import blas_thread_count, real_times_complex, sparse_times_dense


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
        assert blas_thread_count() == 1
    assert blas_thread_count() >= 1


def test_real_times_complex(banded):
    A, rng = banded
    B = rng.standard_normal((A.shape[1], 3)) + 1j * rng.standard_normal((A.shape[1], 3))
    np.testing.assert_allclose(real_times_complex(A, B), A.astype(complex) @ B, rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("n_thin, n_thick", [(30, 12), (30, 0), (0, 12)])
def test_split_columns_products_equal_the_dense_ones(n_thin, n_thick):
    from oracle.linalg import SplitColumns

    rng = np.random.default_rng(5)
    p = 400
    F = np.zeros((p, n_thin + n_thick))
    for j in range(n_thin):  # two entries each, like a pair load
        F[rng.choice(p, 2, replace=False), j] = [1.0, -1.0]
    lining = rng.choice(p, 150, replace=False)
    F[np.ix_(lining, np.arange(n_thin, n_thin + n_thick))] = rng.standard_normal((150, n_thick))
    F = F[:, rng.permutation(F.shape[1])]  # kinds interleaved
    Fs = SplitColumns(F)
    assert Fs.thin.size == n_thin and Fs.thick.size == n_thick
    X, W = rng.standard_normal((p, 7)), rng.standard_normal((F.shape[1], 5))
    np.testing.assert_allclose(Fs.t_times(X), F.T @ X, rtol=0, atol=1e-12)
    np.testing.assert_allclose(Fs.times(W), F @ W, rtol=0, atol=1e-12)
    np.testing.assert_allclose(Fs.gram(), F.T @ F, rtol=0, atol=1e-12)
