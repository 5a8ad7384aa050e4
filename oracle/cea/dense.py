"""Dense CEA: the companion pencil solved with LAPACK (QZ); for lumped and reduced models."""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla

from oracle.cea.qep import QEP, as_qep, backward_errors, band_mask, normalize_shapes
from oracle.cea.result import UNSTABLE_TOL, CEAResult

__all__ = ["solve_dense", "dense_eigenpairs", "MAX_DENSE_DOF"]

#: Above this many DOFs the dense pencil (2n x 2n) is refused: at n = 3000 one QZ takes about a
#: minute and 0.6 GB here; use the full-space or projection solver instead.
MAX_DENSE_DOF = 3000


def dense_eigenpairs(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All finite eigenpairs of the dense QEP via the companion pencil.

    Parameters
    ----------
    M, C, K : ndarray of float or complex, shape (n, n)

    Returns
    -------
    lam : ndarray of complex, shape (k,) [1/s + i rad/s]
        Finite eigenvalues (``k <= 2n``; ``k < 2n`` when ``M`` is singular).
    X : ndarray of complex, shape (n, k)
        Right eigenvectors (first block of the companion eigenvector).
    """
    n = M.shape[0]
    # Fan-Lin-Van Dooren scaling lambda = gamma*mu makes the companion pencil well balanced
    # (backward errors ~1e-15 instead of ~1e-9 on stiff systems with K ~ 1e7 M)
    nM, nC, nK = (np.linalg.norm(A) for A in (M, C, K))
    gamma = np.sqrt(nK / nM) if nM > 0 and nK > 0 else 1.0
    delta = 2.0 / (nK + nC * gamma) if nK + nC * gamma > 0 else 1.0
    Ms, Cs, Ks = (delta * gamma**2) * M, (delta * gamma) * C, delta * K
    eye = np.eye(n)
    Z = np.zeros((n, n))
    d = np.diag(Ms)
    if d.size and np.all(d > 0) and np.allclose(Ms, np.diag(d), rtol=0, atol=1e-14 * d.max()):
        A = np.block([[Z, eye], [-Ks / d[:, None], -Cs / d[:, None]]])  # diagonal mass: standard problem
        mu, V = sla.eig(A, check_finite=False)
    else:
        A = np.block([[Z, eye], [-Ks, -Cs]])
        B = np.block([[eye, Z], [Z, Ms]])
        mu, V = sla.eig(A, B, check_finite=False)
    with np.errstate(invalid="ignore", over="ignore"):  # infinite eigenvalues of a singular M
        lam = gamma * mu
    ok = np.isfinite(lam)
    return lam[ok], V[:n, ok]


def solve_dense(
    M,
    C,
    K,
    fmin: float = 0.0,
    fmax: float | None = None,
    observation_dofs=None,
    unstable_tol: float = UNSTABLE_TOL,
) -> CEAResult:
    """CEA of a small system by a dense QZ solve of the companion pencil.

    Parameters
    ----------
    M, C, K : array_like or sparse, shape (n, n)
        Mass, damping (``None`` for none) and stiffness matrices; ``n <= MAX_DENSE_DOF``.
    fmin, fmax : float [Hz]
        Band of kept frequencies; ``fmax=None`` keeps everything above ``fmin``.
    observation_dofs : array_like of int, optional
        DOFs kept in the mode shapes (default all).
    unstable_tol : float
        Tolerance of the instability test, see :class:`CEAResult`.

    Returns
    -------
    CEAResult
    """
    t0 = time.perf_counter()
    qep = M if isinstance(M, QEP) else as_qep(M, C, K)
    if qep.n > MAX_DENSE_DOF:
        raise ValueError(
            f"dense CEA refused for {qep.n} DOFs (limit {MAX_DENSE_DOF}); use method='full' or 'projection'"
        )
    lam, X = dense_eigenpairs(qep.M.toarray(), qep.C.toarray(), qep.K.toarray())
    return finish_result(qep, lam, X, fmin, fmax, "dense", observation_dofs, unstable_tol,
                         {"t_solve_s": time.perf_counter() - t0})


def finish_result(qep: QEP, lam, X, fmin, fmax, method, observation_dofs, unstable_tol, diagnostics):
    """Band-filter, sort, normalise and wrap eigenpairs of ``qep`` into a :class:`CEAResult`."""
    lam = np.asarray(lam, complex)
    scale = max(1.0, float(np.max(np.abs(lam[np.isfinite(lam)]), initial=1.0)))
    keep = band_mask(lam, fmin, fmax, imag_tol=1e-10 * scale)
    lam, X = lam[keep], X[:, keep]
    order = np.argsort(lam.imag, kind="stable")
    lam, X = lam[order], normalize_shapes(X[:, order])
    res = backward_errors(qep, lam, X)
    obs = None if observation_dofs is None else np.asarray(observation_dofs, dtype=np.int64)
    shapes = X if obs is None else X[obs]
    return CEAResult(
        eigenvalues=lam,
        mode_shapes=shapes,
        residuals=res,
        method=method,
        observation_dofs=obs,
        diagnostics={"n_dof": qep.n, "fmin_hz": fmin, "fmax_hz": fmax, **diagnostics},
        unstable_tol=unstable_tol,
    )
