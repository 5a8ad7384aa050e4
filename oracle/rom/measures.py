r"""Error measures of approximate eigentriplets of a quadratic eigenproblem, and the reduced solve.

For an approximate eigenvalue :math:`\lambda` with right and left vectors :math:`x, y` of
:math:`P(\lambda) = \lambda^2M + \lambda C + K`: the relative backward error :math:`\eta`, the
first-order eigenvalue error bound :math:`\epsilon` (:func:`eigenpair_errors`) and the scaled
two-sided measure :math:`\|Dr\|\|Ds\|/|y^HP'x|` behind the ROM's error estimate
(:func:`second_order_measure`); what each means and how it was measured is in :mod:`oracle.rom.online`.
:func:`reduced_eigentriplets` solves the small dense reduced QEP with both vector sets.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from oracle.linalg import real_times_complex

__all__ = ["reduced_eigentriplets", "eigenpair_errors", "second_order_measure"]


def reduced_eigentriplets(M: np.ndarray, C: np.ndarray, K: np.ndarray):
    r"""Finite eigenvalues with right *and* left eigenvectors of a small dense QEP, ``M`` invertible.

    Standard companion matrix :math:`A = [[0, I], [-M^{-1}K, -M^{-1}C]]` (one LAPACK ``geev``, much
    faster than QZ; the reduced mass :math:`V^TMV` of an M-orthonormal basis is the identity). A left
    eigenvector :math:`w = (w_1, w_2)` of :math:`A` gives the left eigenvector
    :math:`y = M^{-1}w_2` of the QEP, :math:`y^HP(\lambda) = 0`. Scaled by
    :math:`\gamma = \sqrt{\|K\|/\|M\|}` (:math:`\lambda = \gamma\mu`) for balance.

    Returns
    -------
    lam : ndarray, shape (2r,) ; Q, W : ndarray, shape (r, 2r) (right, left)
    """
    n = M.shape[0]
    nM, nK = np.linalg.norm(M), np.linalg.norm(K)
    gamma = np.sqrt(nK / nM) if nM > 0 and nK > 0 else 1.0
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-(Mi @ K) / gamma**2, -(Mi @ C) / gamma]])
    mu, VL, VR = sla.eig(A, left=True, right=True, check_finite=False)
    lam = gamma * mu
    return lam, VR[:n], Mi @ VL[n:]


def eigenpair_errors(qep, lam: np.ndarray, X: np.ndarray, Y: np.ndarray):
    r"""Backward errors and first-order eigenvalue error bounds of approximate eigentriplets.

    Parameters
    ----------
    qep : QEP
        Full matrices.
    lam : ndarray, shape (k,) ; X, Y : ndarray, shape (n, k)
        Approximate eigenvalues, right and left vectors (any scaling).

    Returns
    -------
    eta : ndarray (k,) [-]
        Relative backward errors (as :func:`oracle.cea.backward_errors`).
    bound : ndarray (k,) [1/s]
        :math:`\epsilon = \|P(\lambda)x\|\|y\|/(\|x\|\,|y^HP'(\lambda)x|)` (:mod:`oracle.rom.online`).
    """
    if lam.size == 0:
        z = np.zeros(0)
        return z, z
    MX, CX, KX = real_times_complex(qep.M, X), real_times_complex(qep.C, X), real_times_complex(qep.K, X)
    L = lam[None, :]
    R = L**2 * MX + L * CX + KX
    nM, nC, nK = (np.linalg.norm(A.data) for A in (qep.M, qep.C, qep.K))
    al = np.abs(lam)
    xn, yn = np.linalg.norm(X, axis=0), np.linalg.norm(Y, axis=0)
    rn = np.linalg.norm(R, axis=0)
    eta = rn / ((al**2 * nM + al * nC + nK) * xn)
    den = np.abs(np.einsum("ij,ij->j", np.conj(Y), 2 * L * MX + CX))
    bound = rn * yn / (xn * np.where(den > 0, den, np.finfo(float).tiny))
    return eta, bound


def second_order_measure(qep, lam: np.ndarray, X: np.ndarray, Y: np.ndarray, weights: np.ndarray) -> np.ndarray:
    r"""The error measure :math:`\|Dr\|\,\|Ds\|/|y^HP'(\lambda)x|` of approximate eigentriplets [1/s].

    :math:`r = P(\lambda)x`, :math:`s = P(\lambda)^Hy` (right and left residuals), :math:`D` the row
    scaling ``weights`` (:func:`oracle.rom.residual.jacobi_weights`); invariant to the scaling of ``x``
    and ``y`` (:mod:`oracle.rom.online`, "error estimate").

    Parameters
    ----------
    qep : QEP
    lam : ndarray, shape (k,) ; X, Y : ndarray, shape (n, k)
    weights : ndarray, shape (n,)

    Returns
    -------
    ndarray, shape (k,) [1/s]
    """
    if lam.size == 0:
        return np.zeros(0)
    L = lam[None, :]
    rc = real_times_complex
    R = L**2 * rc(qep.M, X) + L * rc(qep.C, X) + rc(qep.K, X)
    Lc = np.conj(L)
    S = Lc**2 * rc(qep.M.T.tocsr(), Y) + Lc * rc(qep.C.T.tocsr(), Y) + rc(qep.K.T.tocsr(), Y)
    d = np.asarray(weights, float)[:, None]
    den = np.abs(np.einsum("ij,ij->j", np.conj(Y), 2 * L * rc(qep.M, X) + rc(qep.C, X)))
    return np.linalg.norm(d * R, axis=0) * np.linalg.norm(d * S, axis=0) / np.where(den > 0, den, np.finfo(float).tiny)
