"""Orthonormal polynomial bases on the germ and truncated multi-index sets.

A polynomial chaos expansion writes an output as :math:`y(\\xi) = \\sum_\\alpha c_\\alpha \\Psi_\\alpha(\\xi)`
with :math:`\\Psi_\\alpha(\\xi) = \\prod_j \\psi^{(j)}_{\\alpha_j}(\\xi_j)` orthonormal for the germ's density:

* ``"legendre"``: :math:`\\xi \\sim U(-1, 1)`, :math:`\\psi_k = \\sqrt{2k+1}\\,P_k`, from
  :math:`(k+1)P_{k+1} = (2k+1)\\xi P_k - kP_{k-1}`;
* ``"hermite"``: :math:`\\xi \\sim N(0, 1)`, :math:`\\psi_k = He_k/\\sqrt{k!}`, from
  :math:`He_{k+1} = \\xi He_k - k He_{k-1}`.

Truncation (Blatman & Sudret 2011, doi:10.1016/j.jcp.2010.12.021): the hyperbolic set
:math:`\\{\\alpha : (\\sum_j \\alpha_j^q)^{1/q} \\le p\\}`, ``q = 1`` being the total-degree set.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["FAMILIES", "univariate_table", "multi_indices", "q_norm", "design_matrix"]

#: Orthonormal families by germ: Legendre for U(-1, 1), Hermite for N(0, 1).
FAMILIES = ("legendre", "hermite")


def univariate_table(z, degree: int, family: str) -> np.ndarray:
    """Orthonormal polynomials of degrees ``0..degree`` at ``z``.

    Parameters
    ----------
    z : array_like of float, shape (n,)
        Germ values (in [-1, 1] for Legendre).
    degree : int
        Highest degree, >= 0.
    family : {"legendre", "hermite"} or Recurrence
        A :class:`surrogates.recurrence.Recurrence` gives the polynomials orthonormal to an
        input's own distribution (``z`` then is the standardised input).

    Returns
    -------
    ndarray of float, shape (n, degree + 1)
        Column ``k`` holds :math:`\\psi_k(z)`, with :math:`E[\\psi_k \\psi_l] = \\delta_{kl}`.
    """
    if callable(getattr(family, "table", None)):
        return family.table(z, degree)
    z = np.asarray(z, dtype=float).ravel()
    degree = int(degree)
    if degree < 0:
        raise ValueError(f"degree must be >= 0, got {degree}")
    if family not in FAMILIES:
        raise ValueError(f"unknown polynomial family {family!r}; expected one of {FAMILIES}")
    T = np.empty((z.size, degree + 1))
    T[:, 0] = 1.0
    if degree >= 1:
        T[:, 1] = z
    for k in range(1, degree):
        if family == "legendre":
            T[:, k + 1] = ((2 * k + 1) * z * T[:, k] - k * T[:, k - 1]) / (k + 1)
        else:
            T[:, k + 1] = z * T[:, k] - k * T[:, k - 1]
    ks = np.arange(degree + 1)
    if family == "legendre":
        T *= np.sqrt(2 * ks + 1.0)
    else:
        T /= np.sqrt([float(math.factorial(k)) for k in ks])
    return T


def q_norm(alpha, q: float) -> np.ndarray:
    """Quasi-norm :math:`(\\sum_j \\alpha_j^q)^{1/q}` of each row of ``alpha`` (shape (P, d))."""
    a = np.asarray(alpha, dtype=float)
    if not 0.0 < q <= 1.0:
        raise ValueError(f"q-norm must lie in (0, 1], got {q}")
    return np.sum(a**q, axis=-1) ** (1.0 / q)


def _total_degree(d: int, p: int) -> np.ndarray:
    rows: list[tuple[int, ...]] = []

    def rec(prefix: tuple[int, ...], left: int, slots: int):
        if slots == 1:
            rows.append(prefix + (left,))
            return
        for k in range(left, -1, -1):
            rec(prefix + (k,), left - k, slots - 1)

    for total in range(p + 1):
        rec((), total, d)
    return np.array(rows, dtype=np.int64).reshape(-1, d)


def multi_indices(d: int, degree: int, q: float = 1.0) -> np.ndarray:
    """Hyperbolic (q-norm) truncated multi-index set.

    Parameters
    ----------
    d : int
        Number of variables, >= 1.
    degree : int
        Largest q-norm, >= 0.
    q : float in (0, 1]
        ``1`` gives the total-degree set of size ``C(d + degree, degree)``.

    Returns
    -------
    ndarray of int, shape (P, d)
        Rows ordered by total degree; row 0 is the constant term.
    """
    d, degree = int(d), int(degree)
    if d < 1 or degree < 0:
        raise ValueError(f"need d >= 1 and degree >= 0, got d = {d}, degree = {degree}")
    A = _total_degree(d, degree)
    if q < 1.0:
        A = A[q_norm(A, q) <= degree + 1e-10]
    return A


def design_matrix(Z, alpha, families) -> np.ndarray:
    """Matrix :math:`\\Psi_{i\\alpha} = \\Psi_\\alpha(\\xi_i)` of the expansion terms at germ points.

    Parameters
    ----------
    Z : array_like of float, shape (n, d)
        Germ points.
    alpha : array_like of int, shape (P, d)
        Multi-indices.
    families : sequence of str, length d
        Polynomial family of each variable (see :data:`FAMILIES`), or its
        :class:`~surrogates.recurrence.Recurrence`.

    Returns
    -------
    ndarray of float, shape (n, P)
    """
    Z = np.atleast_2d(np.asarray(Z, dtype=float))
    alpha = np.asarray(alpha, dtype=np.int64)
    n, d = Z.shape
    if alpha.ndim != 2 or alpha.shape[1] != d or len(families) != d:
        raise ValueError(
            f"shapes disagree: Z has d = {d}, alpha has shape {alpha.shape}, {len(families)} families"
        )
    Psi = np.ones((n, alpha.shape[0]))
    for j in range(d):
        pj = int(alpha[:, j].max()) if alpha.size else 0
        if pj == 0:
            continue
        Psi *= univariate_table(Z[:, j], pj, families[j])[:, alpha[:, j]]
    return Psi
