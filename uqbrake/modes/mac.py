"""Modal assurance criterion (MAC) of complex mode shapes.

For two complex shapes :math:`a, b` on the same DOF set,

.. math::

    \\mathrm{MAC}(a, b) = \\frac{|a^H b|^2}{(a^H a)\\,(b^H b)} \\in [0, 1],

which is 1 exactly when :math:`b = c\\,a` for some complex :math:`c \\ne 0` (so the arbitrary phase
and scale of a complex eigenvector do not matter) and 0 when the shapes are orthogonal
(Allemang & Brown 1982; Allemang 2003, doi:10.1080/00207179.2003.10530060, for the complex form).
The subspace form :func:`subspace_mac` is the squared cosine of the angle between a shape and the
span of several shapes: it is what remains large when two modes coalesce (mode coupling) or mix
(veering) inside a pair of reference shapes.
"""

from __future__ import annotations

import numpy as np

__all__ = ["mac_matrix", "auto_mac", "mac_pairs", "subspace_mac"]


def _as_shapes(a, name: str) -> np.ndarray:
    arr = np.asarray(a)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"{name} must have shape (n_dof,) or (n_dof, n_modes), got {arr.shape}")
    arr = arr.astype(complex, copy=False)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} holds non-finite entries")
    return arr


def _norms2(a: np.ndarray, name: str) -> np.ndarray:
    n2 = np.einsum("ij,ij->j", a.conj(), a).real
    bad = np.flatnonzero(~(n2 > np.finfo(float).tiny))
    if bad.size:
        raise ValueError(f"{name} has zero shapes (columns {bad.tolist()}); MAC is undefined for them")
    return n2


def mac_matrix(a, b) -> np.ndarray:
    """MAC of every shape of ``a`` with every shape of ``b``.

    Parameters
    ----------
    a : array_like of complex, shape (n_dof, n_a) or (n_dof,)
    b : array_like of complex, shape (n_dof, n_b) or (n_dof,)
        Shapes on the *same* DOFs in the same order.

    Returns
    -------
    ndarray of float, shape (n_a, n_b) [-]
        ``mac[i, j] = |a_i^H b_j|^2 / ((a_i^H a_i)(b_j^H b_j))``, clipped to [0, 1].

    Raises
    ------
    ValueError
        Different DOF counts, non-finite entries or a zero shape.
    """
    A = _as_shapes(a, "a")
    B = _as_shapes(b, "b")
    if A.shape[0] != B.shape[0]:
        raise ValueError(f"shapes must share the DOF set: a has {A.shape[0]} DOFs, b has {B.shape[0]}")
    na = _norms2(A, "a")
    nb = _norms2(B, "b")
    cross = A.conj().T @ B
    mac = (cross.real**2 + cross.imag**2) / np.outer(na, nb)
    return np.clip(mac, 0.0, 1.0)


def auto_mac(a) -> np.ndarray:
    """MAC of a shape set with itself, shape (n_modes, n_modes), unit diagonal."""
    m = mac_matrix(a, a)
    np.fill_diagonal(m, 1.0)
    return m


def mac_pairs(a, b) -> np.ndarray:
    """MAC of column ``j`` of ``a`` with column ``j`` of ``b``, shape (n_modes,)."""
    A = _as_shapes(a, "a")
    B = _as_shapes(b, "b")
    if A.shape != B.shape:
        raise ValueError(f"a and b must have the same shape for pairwise MAC, got {A.shape} and {B.shape}")
    cross = np.einsum("ij,ij->j", A.conj(), B)
    return np.clip(np.abs(cross) ** 2 / (_norms2(A, "a") * _norms2(B, "b")), 0.0, 1.0)


def subspace_mac(a, basis) -> np.ndarray:
    """Squared cosine of the angle between each shape of ``a`` and the span of ``basis``.

    .. math:: \\mathrm{MAC}(a, \\mathcal{B}) = \\frac{\\|Q^H a\\|^2}{a^H a}, \\qquad
              Q \\text{ an orthonormal basis of } \\operatorname{span}(\\text{basis}),

    which equals :func:`mac_matrix` for a one-column basis.

    Parameters
    ----------
    a : array_like of complex, shape (n_dof, n_a) or (n_dof,)
    basis : array_like of complex, shape (n_dof, k) or (n_dof,)

    Returns
    -------
    ndarray of float, shape (n_a,) [-]
    """
    A = _as_shapes(a, "a")
    B = _as_shapes(basis, "basis")
    if A.shape[0] != B.shape[0]:
        raise ValueError(f"shapes must share the DOF set: a has {A.shape[0]} DOFs, basis has {B.shape[0]}")
    _norms2(B, "basis")
    # orthonormal basis by SVD, dropping directions below 1e-10 of the largest singular value, so
    # that a nearly rank-deficient basis (two coalescing shapes) is not padded with noise
    U, s, _ = np.linalg.svd(B, full_matrices=False)
    Q = U[:, s > 1e-10 * s[0]]
    proj = Q.conj().T @ A
    return np.clip(np.einsum("ij,ij->j", proj.conj(), proj).real / _norms2(A, "a"), 0.0, 1.0)
