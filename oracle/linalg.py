"""Small dense and sparse helpers shared by the FE oracle and the reduced-order oracle.

Each is one line of NumPy/SciPy; they live here so that every module computes them the same way
(same operations, same bits) and none has to import another's private helper.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["real_times_complex", "symmetric_part", "nonzero_rows"]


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
