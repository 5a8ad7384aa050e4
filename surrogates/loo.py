"""Analytic leave-one-out error of least-squares fits, and its corrected form.

For an OLS fit :math:`\\hat y = \\Psi c` with hat matrix :math:`H = \\Psi(\\Psi^T\\Psi)^{-1}\\Psi^T`,
the leave-one-out residual is exactly :math:`(y_i - \\hat y_i)/(1 - h_i)` with :math:`h_i = H_{ii}`,
so

.. math::

    \\mathrm{Err}_{LOO} = \\frac{1}{n}\\sum_i \\Bigl(\\frac{y_i - \\hat y_i}{1 - h_i}\\Bigr)^2, \\qquad
    \\varepsilon_{LOO} = \\frac{\\mathrm{Err}_{LOO}}{\\widehat{\\mathrm{Var}}[y]}\\, T(P, n),

    T(P, n) = \\frac{n}{n - P}\\Bigl(1 + \\operatorname{tr}\\bigl((\\Psi^T\\Psi)^{-1}\\bigr)\\Bigr)

(the corrected relative error of Blatman & Sudret 2011, doi:10.1016/j.jcp.2010.12.021, after
Chapelle, Vapnik & Bengio 2002; :math:`\\operatorname{tr}(C_{emp}^{-1})/n` with
:math:`C_{emp} = \\Psi^T\\Psi/n`). ``Q2 = 1 - eps_LOO``.

:func:`nested_loo` evaluates the error of every leading column subset of a matrix from one
thin QR factorisation, which is what an entry order from LAR or OMP needs: with
:math:`\\Psi_{:, :k} = Q_k R_k`, :math:`h^{(k)}_i = \\sum_{l<k} Q_{il}^2`, the residual drops by
:math:`Q_{:,k}(Q_{:,k}^T y)` per column, and :math:`\\operatorname{tr}((R_k^T R_k)^{-1})` is the
squared Frobenius norm of the leading block of :math:`R^{-1}`.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

__all__ = ["loo_residuals", "loo_error", "nested_loo"]

# Columns whose QR pivot falls below this fraction of the largest are treated as dependent.
_RANK_TOL = 1e-10


def loo_residuals(Psi, y) -> np.ndarray:
    """Leave-one-out residuals :math:`(y_i - \\hat y_i)/(1 - h_i)` of the OLS fit of ``y`` on ``Psi``.

    Parameters
    ----------
    Psi : array_like, shape (n, P), full column rank, P < n
    y : array_like, shape (n,) or (n, m)

    Returns
    -------
    ndarray, same shape as ``y``
    """
    Psi = np.asarray(Psi, dtype=float)
    y = np.asarray(y, dtype=float)
    n, P = Psi.shape
    if P >= n:
        raise ValueError(f"LOO needs fewer terms than points, got P = {P} terms for n = {n} points")
    Q, _ = np.linalg.qr(Psi)
    h = np.sum(Q * Q, axis=1)
    r = y - Q @ (Q.T @ y)
    return r / (1.0 - h).reshape((-1,) + (1,) * (y.ndim - 1))


def loo_error(Psi, y, *, corrected: bool = False) -> np.ndarray:
    """Relative LOO error :math:`\\varepsilon_{LOO}` (optionally times ``T(P, n)``), per column of ``y``.

    Returns a float for 1-D ``y`` and shape (m,) for ``y`` of shape (n, m). The variance is the
    sample variance (``ddof=1``) of ``y``.
    """
    Psi = np.asarray(Psi, dtype=float)
    y = np.asarray(y, dtype=float)
    r = loo_residuals(Psi, y)
    err = np.mean(r * r, axis=0) / _variance(y)
    if corrected:
        n, P = Psi.shape
        Rinv = linalg.solve_triangular(np.linalg.qr(Psi, mode="r"), np.eye(P))
        err = err * n / (n - P) * (1.0 + np.sum(Rinv * Rinv))
    return err


def _variance(y) -> np.ndarray:
    v = np.var(y, axis=0, ddof=1)
    return np.where(v > 0, v, 1.0)


def nested_loo(Psi, y, *, corrected: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Relative LOO error of the OLS fit on each leading column subset ``Psi[:, :k]``.

    Parameters
    ----------
    Psi : array_like, shape (n, K)
        Columns in entry order (e.g. the LAR path).
    y : array_like, shape (n,)
    corrected : bool
        Multiply by ``T(k, n)``.

    Returns
    -------
    errors : ndarray, shape (K,)
        ``errors[k - 1]`` for the first ``k`` columns; ``inf`` where ``k >= n - 1``, where a
        column is (numerically) dependent on the earlier ones, or past such a column.
    coef_fn : callable
        ``coef_fn(k)`` returns the OLS coefficients, shape (k,), of the first ``k`` columns.
    """
    Psi = np.asarray(Psi, dtype=float)
    y = np.asarray(y, dtype=float).ravel()
    n, K = Psi.shape
    Q, R = np.linalg.qr(Psi)
    diag = np.abs(np.diag(R))
    ok = diag > _RANK_TOL * max(diag.max(initial=0.0), 1e-300)
    K_ok = int(np.argmin(ok)) if not ok.all() else K  # first dependent column stops the path
    K_ok = min(K_ok, n - 2)
    errors = np.full(K, np.inf)
    if K_ok < 1:
        return errors, _coef_fn(Q, R, y)
    Qk = Q[:, :K_ok]
    beta = Qk.T @ y
    resid = y[:, None] - np.cumsum(Qk * beta, axis=1)
    h = np.cumsum(Qk * Qk, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.mean((resid / (1.0 - h)) ** 2, axis=0) / _variance(y)
        if corrected:
            Rinv = linalg.solve_triangular(R[:K_ok, :K_ok], np.eye(K_ok))
            trace = np.cumsum(np.sum(Rinv * Rinv, axis=0))
            k = np.arange(1, K_ok + 1)
            e = e * n / (n - k) * (1.0 + trace)
    errors[:K_ok] = np.where(np.isfinite(e), e, np.inf)
    return errors, _coef_fn(Q, R, y)


def _coef_fn(Q, R, y):
    def coef(k: int) -> np.ndarray:
        return linalg.solve_triangular(R[:k, :k], Q[:, :k].T @ y)

    return coef
