"""Small dense and sparse helpers shared by the FE oracle and the reduced-order oracle.

Most are one line of NumPy/SciPy; the threaded sparse product and the split of thin and thick
columns are the two that are not. They live here so that every module computes them the same way
(same operations, same bits) and none has to import another's private helper.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp

__all__ = ["real_times_complex", "symmetric_part", "nonzero_rows", "blas_thread_count", "sparse_times_dense",
           "SplitColumns"]

#: the least work (stored entries x columns) a product is split across threads for
SPLIT_WORK = 4_000_000


def real_times_complex(A, B: np.ndarray) -> np.ndarray:
    """``A @ B`` for a real ``A`` (dense or sparse) and a complex ``B``, as one real product.

    ``A`` is never cast to complex: the real and imaginary parts of ``B`` are stacked side by side,
    multiplied at once and split again.

    Parameters
    ----------
    A : ndarray or sparse matrix of float, shape (n, p)
    B : ndarray of complex, shape (p, k)

    Returns
    -------
    ndarray of complex, shape (n, k)
    """
    k = B.shape[1]
    Y = A @ np.hstack([B.real, B.imag])
    return Y[:, :k] + 1j * Y[:, k:]


def symmetric_part(A: np.ndarray) -> np.ndarray:
    """:math:`(A + A^T)/2` of a square dense matrix, shape (n, n)."""
    return 0.5 * (A + A.T)


def nonzero_rows(A) -> np.ndarray:
    """Indices of the rows of a sparse matrix that hold a stored entry, ascending, shape (n_rows,).

    Explicitly stored zeros count as entries (the sparsity pattern, not the values, decides).
    """
    A = sp.csr_matrix(A) if not sp.issparse(A) else A.tocsr()
    return np.flatnonzero(np.diff(A.indptr))


def blas_thread_count() -> int:
    """Threads the loaded BLAS pools may use now (their largest setting; 1 where none is loaded).

    Not :func:`uqbrake.run.threads.blas_threads`, which sets them for a block of code.

    The caller's BLAS setting stands for how many cores this process may take: a study pins one
    thread per worker, a warm-up may allow more (:mod:`uqbrake.run.threads`).
    """
    from threadpoolctl import threadpool_info

    return max([int(p.get("num_threads", 1)) for p in threadpool_info() if p.get("user_api") == "blas"] or [1])


def sparse_times_dense(A, X: np.ndarray, threads: int | None = None) -> np.ndarray:
    """``A @ X`` of a sparse ``A`` and a dense ``X``, its rows split across ``threads`` threads.

    SciPy's sparse-times-dense kernel runs on one core and releases the GIL, so contiguous row
    ranges of ``A`` (equal stored entries each) multiply in parallel into one output, with the
    same bits as ``A @ X`` (each output row is the same sum in the same order).

    Parameters
    ----------
    A : sparse matrix, shape (n, p)
    X : ndarray, shape (p,) or (p, k)
    threads : int, optional
        Default :func:`blas_thread_count`. Products under :data:`SPLIT_WORK` stored entries times
        columns run on one thread.

    Returns
    -------
    ndarray, shape (n,) or (n, k)
    """
    A = A if sp.issparse(A) and A.format == "csr" else sp.csr_matrix(A)
    X = np.asarray(X)
    k = 1 if X.ndim == 1 else X.shape[1]
    threads = blas_thread_count() if threads is None else int(threads)
    if threads < 2 or A.nnz * k < SPLIT_WORK or A.shape[0] < 2 * threads:
        return np.asarray(A @ X)
    Xc = np.ascontiguousarray(X)
    out = np.empty((A.shape[0],) + X.shape[1:], dtype=np.result_type(A.dtype, X.dtype))
    cuts = np.searchsorted(A.indptr, np.linspace(0, A.nnz, threads + 1)[1:-1])
    bounds = np.concatenate([[0], np.clip(cuts, 0, A.shape[0]), [A.shape[0]]])

    def rows(i):
        r0, r1 = int(bounds[i]), int(bounds[i + 1])
        if r1 > r0:
            a, b = A.indptr[r0], A.indptr[r1]
            part = sp.csr_matrix((A.data[a:b], A.indices[a:b], A.indptr[r0:r1 + 1] - a), shape=(r1 - r0, A.shape[1]))
            out[r0:r1] = part @ Xc

    with ThreadPoolExecutor(threads) as ex:
        list(ex.map(rows, range(threads)))
    return out


class SplitColumns:
    """A dense ``(p, c)`` matrix ``F`` whose columns are either *thin* (a few entries: the pair loads)
    or *thick* (dense on some rows: the lining loads), multiplied as such: the thin columns as a
    sparse matrix, the thick ones as a dense block on their nonzero rows (BLAS 3 there; SciPy's
    sparse-times-dense kernel runs at about 1 Gflop/s on one core, 50-100x under the dense rate).

    Parameters
    ----------
    F : ndarray, shape (p, c)
        The matrix (not kept: the split holds copies of its parts).

    Attributes
    ----------
    thin, thick : ndarray of int
        Column indices of each kind (a column with at most :attr:`THIN` entries is thin).
    rows : ndarray of int
        Rows where some thick column is nonzero.
    """

    THIN = 8  # entries per column at most for the sparse part

    def __init__(self, F: np.ndarray):
        nnz = np.count_nonzero(F, axis=0)
        self.shape = F.shape
        self.thin, self.thick = np.flatnonzero(nnz <= self.THIN), np.flatnonzero(nnz > self.THIN)
        self.F_thin = sp.csc_matrix(F)[:, self.thin]  # no dense copy of the thin columns
        self.rows = np.flatnonzero(np.any(F[:, self.thick] != 0, axis=1))
        self.F_thick = np.ascontiguousarray(F[np.ix_(self.rows, self.thick)])

    def t_times(self, X: np.ndarray) -> np.ndarray:
        """:math:`F^T X`, shape ``(c, k)`` for ``X`` of shape ``(p, k)``."""
        out = np.empty((self.shape[1], X.shape[1]))
        out[self.thin] = np.asarray(self.F_thin.T @ X)
        out[self.thick] = self.F_thick.T @ X[self.rows]
        return out

    def times(self, W: np.ndarray) -> np.ndarray:
        """:math:`F W`, shape ``(p, k)`` for ``W`` of shape ``(c, k)``."""
        out = np.asarray(self.F_thin @ W[self.thin])
        out[self.rows] += self.F_thick @ W[self.thick]
        return out

    def gram(self) -> np.ndarray:
        """:math:`F^T F`, shape ``(c, c)``."""
        out = np.empty((self.shape[1], self.shape[1]))
        thin, thick = self.thin, self.thick
        out[np.ix_(thin, thin)] = (self.F_thin.T @ self.F_thin).toarray()
        cross = np.asarray(self.F_thin[self.rows].T @ self.F_thick)
        out[np.ix_(thin, thick)] = cross
        out[np.ix_(thick, thin)] = cross.T
        out[np.ix_(thick, thick)] = self.F_thick.T @ self.F_thick
        return out
