"""The quadratic eigenvalue problem (QEP) of CEA and the pieces every solver shares.

.. math::

    P(\\lambda)\\,x = (\\lambda^2 M + \\lambda C + K)\\,x = 0

with sparse or dense, possibly non-symmetric ``C`` and ``K`` and a possibly singular ``M``
(first-order states such as a LuGre bristle have no mass). The first companion linearisation

.. math::

    A z = \\lambda B z,\\quad
    A = \\begin{bmatrix} 0 & I \\\\ -K & -C \\end{bmatrix},\\quad
    B = \\begin{bmatrix} I & 0 \\\\ 0 & M \\end{bmatrix},\\quad
    z = \\begin{bmatrix} x \\\\ \\lambda x \\end{bmatrix}

has the same finite eigenvalues (and infinite ones for each zero pivot of ``M``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["QEP", "as_qep", "backward_errors", "normalize_shapes", "band_mask"]


@dataclass(frozen=True)
class QEP:
    """Validated matrices of :math:`(\\lambda^2 M + \\lambda C + K)x = 0`.

    Parameters
    ----------
    M, C, K : scipy.sparse.csr_matrix, shape (n, n)
        Mass [kg], damping [N s/m] and stiffness [N/m] (any consistent unit system).
    """

    M: sp.csr_matrix
    C: sp.csr_matrix
    K: sp.csr_matrix

    @property
    def n(self) -> int:
        """Number of DOFs."""
        return self.M.shape[0]

    @property
    def norms(self) -> tuple[float, float, float]:
        """Frobenius norms of (M, C, K)."""
        return tuple(float(sp.linalg.norm(A)) if A.nnz else 0.0 for A in (self.M, self.C, self.K))

    def apply(self, lam: complex, x: np.ndarray) -> np.ndarray:
        """:math:`P(\\lambda) x` for ``x`` of shape (n,) or (n, k) with one ``lam`` per column."""
        return lam**2 * (self.M @ x) + lam * (self.C @ x) + self.K @ x


def _as_csr(A, name: str, n: int | None) -> sp.csr_matrix:
    if A is None:
        if n is None:
            raise ValueError(f"{name} is missing and its size cannot be inferred")
        return sp.csr_matrix((n, n))
    A = sp.csr_matrix(A) if not sp.issparse(A) else A.tocsr()
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"{name} must be square, got shape {A.shape}")
    if n is not None and A.shape[0] != n:
        raise ValueError(f"{name} has shape {A.shape}, expected ({n}, {n}) to match the mass matrix")
    if A.nnz and not np.all(np.isfinite(A.data)):
        raise ValueError(f"{name} contains {int(np.sum(~np.isfinite(A.data)))} NaN or infinite entries")
    if np.iscomplexobj(A.data):
        raise ValueError(f"{name} must be real, got dtype {A.dtype}")
    return A.astype(float)


def as_qep(M, C, K) -> QEP:
    """Validate and convert the three matrices of the QEP.

    Parameters
    ----------
    M : array_like or sparse, shape (n, n)
        Mass matrix.
    C : array_like or sparse, shape (n, n), or None
        Damping matrix; ``None`` means undamped.
    K : array_like or sparse, shape (n, n)
        Stiffness matrix (may be non-symmetric).

    Returns
    -------
    QEP
    """
    M = _as_csr(M, "mass matrix M", None)
    n = M.shape[0]
    if n == 0:
        raise ValueError("mass matrix M is empty (0 x 0)")
    return QEP(M=M, C=_as_csr(C, "damping matrix C", n), K=_as_csr(K, "stiffness matrix K", n))


def backward_errors(qep: QEP, lam: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Relative backward errors of eigenpairs, shape (k,).

    .. math:: \\eta_j = \\frac{\\|P(\\lambda_j) x_j\\|_2}
              {(|\\lambda_j|^2\\|M\\|_F + |\\lambda_j|\\|C\\|_F + \\|K\\|_F)\\,\\|x_j\\|_2}
    """
    lam = np.asarray(lam, complex)
    if lam.size == 0:
        return np.zeros(0)
    nM, nC, nK = qep.norms
    R = (lam**2)[None, :] * (qep.M @ X) + lam[None, :] * (qep.C @ X) + qep.K @ X
    scale = (np.abs(lam) ** 2 * nM + np.abs(lam) * nC + nK) * np.linalg.norm(X, axis=0)
    return np.linalg.norm(R, axis=0) / np.where(scale > 0, scale, 1.0)


def normalize_shapes(X: np.ndarray) -> np.ndarray:
    """Unit 2-norm columns with the largest-modulus entry real and positive (deterministic phase)."""
    X = np.array(X, dtype=complex, copy=True)
    if X.size == 0:
        return X
    X /= np.linalg.norm(X, axis=0, keepdims=True)
    k = np.argmax(np.abs(X), axis=0)
    ph = X[k, np.arange(X.shape[1])]
    X *= (np.abs(ph) / ph)[None, :]
    return X


def band_mask(lam: np.ndarray, fmin: float, fmax: float | None, imag_tol: float = 0.0) -> np.ndarray:
    """Finite eigenvalues of the positive-frequency half inside ``[fmin, fmax]`` [Hz].

    ``imag_tol`` [rad/s] excludes eigenvalues with ``imag <= imag_tol`` (real eigenvalues and the
    negative half of each conjugate pair).
    """
    lam = np.asarray(lam, complex)
    f = lam.imag / (2 * np.pi)
    ok = np.isfinite(lam) & (lam.imag > imag_tol) & (f >= fmin)
    if fmax is not None:
        ok &= f <= fmax
    return ok
