"""First-order sensitivities of complex eigenvalues: growth rate and frequency per parameter.

For a simple eigenvalue :math:`\\lambda` of :math:`P(\\lambda) = \\lambda^2 M + \\lambda C + K` with
right eigenvector :math:`x` (:math:`P(\\lambda)x = 0`) and left eigenvector :math:`y`
(:math:`y^H P(\\lambda) = 0`), differentiating :math:`y^H P(\\lambda(p), p)\\, x(p) = 0` gives

.. math::

    \\frac{d\\lambda}{dp} = -\\frac{y^H\\,(\\lambda^2 M' + \\lambda C' + K')\\,x}
                              {y^H\\,(2\\lambda M + C)\\,x},

with :math:`M' = dM/dp` etc. The growth rate is :math:`\\sigma = \\mathrm{Re}\\,\\lambda` [1/s]
and the frequency :math:`f = \\mathrm{Im}\\,\\lambda / 2\\pi` [Hz], so
:math:`d\\sigma/dp = \\mathrm{Re}\\,d\\lambda/dp` and :math:`df/dp = \\mathrm{Im}\\,d\\lambda/dp / 2\\pi`.
The formula needs no normalisation of :math:`x` or :math:`y` and fails (denominator near zero)
exactly where :math:`\\lambda` is defective, at a merging point of two modes (the flutter onset
of an undamped mode-coupling system): there the growth rate grows like a square root and has no
derivative; :func:`eigenvalue_derivatives` reports the denominator's relative size so a caller can
tell.

Left eigenvectors come from the bordered system

.. math::

    \\begin{bmatrix} P(\\lambda)^H & b \\\\ x^H & 0 \\end{bmatrix}
    \\begin{bmatrix} y \\\\ s \\end{bmatrix} = \\begin{bmatrix} 0 \\\\ 1 \\end{bmatrix},

nonsingular for a simple eigenvalue and a generic ``b`` (its solution has ``s = 0`` and ``y`` in the
null space of :math:`P(\\lambda)^H`); one sparse LU per eigenvalue.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["left_eigenvector", "right_eigenvector", "eigenvalue_derivatives", "EigenvalueSensitivity"]

_TWO_PI = 2.0 * np.pi


def _dense_or_sparse(A):
    return A if sp.issparse(A) else np.asarray(A)


def _bordered_null_vector(P, border: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """``v`` with ``P v = 0`` and ``normal^H v = 1`` from the bordered system (module docstring), unit norm."""
    n = border.size
    rhs = np.zeros(n + 1, complex)
    rhs[-1] = 1.0
    if sp.issparse(P):
        A = sp.bmat([[P, sp.csr_matrix(border[:, None])], [sp.csr_matrix(np.conj(normal)[None, :]), None]],
                    format="csc")
        sol = spla.splu(A.astype(complex)).solve(rhs)
    else:
        A = np.zeros((n + 1, n + 1), complex)
        A[:n, :n], A[:n, n], A[n, :n] = P, border, np.conj(normal)
        sol = scipy.linalg.solve(A, rhs)
    v = sol[:n]
    return v / np.linalg.norm(v)


def _pencil(M, C, K, lam):
    if any(sp.issparse(A) for A in (M, C, K) if A is not None):
        out = lam**2 * sp.csr_matrix(M) + sp.csr_matrix(K)
        return out + lam * sp.csr_matrix(C) if C is not None else out
    out = lam**2 * np.asarray(M) + np.asarray(K)
    return out + lam * np.asarray(C) if C is not None else out


def right_eigenvector(M, C, K, lam: complex, rng: np.random.Generator | None = None) -> np.ndarray:
    """Right eigenvector ``x`` of :math:`P(\\lambda)` at a computed eigenvalue ``lam`` (bordered system).

    Useful where a solver kept the shapes at observation DOFs only: ``lam`` from it and one sparse LU
    give the whole vector (its accuracy follows the eigenvalue's).

    Parameters
    ----------
    M, C, K : array_like or sparse, shape (n, n)
        ``C`` may be ``None``.
    lam : complex [1/s + i rad/s]
    rng : numpy.random.Generator, optional
        Draws the bordering vectors (default: a fixed seed).

    Returns
    -------
    ndarray of complex, shape (n,), unit norm
    """
    rng = np.random.default_rng(1) if rng is None else rng
    n = M.shape[0]
    b = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    c = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    return _bordered_null_vector(_pencil(M, C, K, lam), b, c)


def left_eigenvector(M, C, K, lam: complex, x: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
    """Left eigenvector ``y`` of :math:`P(\\lambda)` for the eigenpair ``(lam, x)`` (module docstring).

    Parameters
    ----------
    M, C, K : array_like or sparse, shape (n, n)
        ``C`` may be ``None``.
    lam : complex [1/s + i rad/s]
    x : ndarray of complex, shape (n,)
        Right eigenvector.
    rng : numpy.random.Generator, optional
        Draws the bordering vector (default: a fixed seed, so results are reproducible).

    Returns
    -------
    ndarray of complex, shape (n,)
        ``y`` with ``||y|| = 1``.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    n = x.size
    b = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    P = _pencil(M, C, K, lam)
    return _bordered_null_vector(P.conj().T, b, x)


@dataclass(frozen=True)
class EigenvalueSensitivity:
    """Derivatives of eigenvalues with respect to named parameters.

    Attributes
    ----------
    lam : ndarray of complex, shape (k,)
        The eigenvalues [1/s + i rad/s].
    dlam : dict of str to ndarray of complex, shape (k,)
        :math:`d\\lambda/dp` per parameter [(1/s) per unit of p].
    conditioning : ndarray of float, shape (k,)
        :math:`|y^H (2\\lambda M + C) x| / (\\|(2\\lambda M + C)x\\|)` with unit ``x``, ``y``: near zero
        the eigenvalue is close to defective (a merging point) and its derivative is not to be trusted.
    """

    lam: np.ndarray
    dlam: dict
    conditioning: np.ndarray

    def dsigma(self, name: str) -> np.ndarray:
        """Growth-rate derivative :math:`d\\sigma/dp` [(1/s) per unit of p], shape (k,)."""
        return self.dlam[name].real

    def dfreq_hz(self, name: str) -> np.ndarray:
        """Frequency derivative :math:`df/dp` [Hz per unit of p], shape (k,)."""
        return self.dlam[name].imag / _TWO_PI


def eigenvalue_derivatives(M, C, K, lam, X, derivatives: Mapping[str, tuple], *,
                           rng: np.random.Generator | None = None) -> EigenvalueSensitivity:
    """:math:`d\\lambda/dp` of each eigenpair for each parameter (module docstring).

    Parameters
    ----------
    M, C, K : array_like or sparse, shape (n, n)
        The QEP at the parameters' current values.
    lam : array_like of complex, shape (k,)
    X : ndarray of complex, shape (n, k), optional
        Right eigenvectors (``None``: from :func:`right_eigenvector` at each ``lam``).
    derivatives : mapping of str to (dM, dC, dK)
        Each parameter's matrix derivatives (``None`` for a zero matrix), same shapes as ``M``.
    rng : numpy.random.Generator, optional
        For the bordering vectors of :func:`left_eigenvector`.

    Returns
    -------
    EigenvalueSensitivity
    """
    lam = np.atleast_1d(np.asarray(lam, complex))
    rng = np.random.default_rng(0) if rng is None else rng
    if X is None:
        cols = [right_eigenvector(M, C, K, lk, rng) for lk in lam]
        X = np.column_stack(cols) if cols else np.zeros((M.shape[0], 0))
    X = np.asarray(X, complex).reshape(-1, lam.size)
    n = X.shape[0]
    for name, mats in derivatives.items():
        if len(mats) != 3:
            raise ValueError(f"derivatives[{name!r}] must be (dM, dC, dK), got {len(mats)} entries")
        for what, A in zip(("dM", "dC", "dK"), mats, strict=True):
            if A is not None and A.shape != (n, n):
                raise ValueError(f"derivatives[{name!r}] {what} has shape {A.shape}, expected ({n}, {n})")
    Md = _dense_or_sparse(M)
    Cd = None if C is None else _dense_or_sparse(C)
    out = {name: np.zeros(lam.size, complex) for name in derivatives}
    cond = np.zeros(lam.size)
    for k, (lk, xk) in enumerate(zip(lam, X.T, strict=True)):
        x = xk / np.linalg.norm(xk)
        y = left_eigenvector(M, C, K, lk, x, rng)
        Dx = 2.0 * lk * (Md @ x) + (Cd @ x if Cd is not None else 0.0)
        den = np.vdot(y, Dx)
        cond[k] = abs(den) / max(np.linalg.norm(Dx), np.finfo(float).tiny)
        for name, (dM, dC, dK) in derivatives.items():
            v = np.zeros(n, complex)
            if dM is not None:
                v += lk**2 * (dM @ x)
            if dC is not None:
                v += lk * (dC @ x)
            if dK is not None:
                v += dK @ x
            out[name][k] = -np.vdot(y, v) / den
    return EigenvalueSensitivity(lam, out, cond)
