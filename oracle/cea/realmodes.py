"""Real (undamped) modes of the symmetrised problem, the basis of projection CEA.

Solves :math:`K_s\\varphi = \\omega^2 M\\varphi` with :math:`K_s = (K + K^T)/2` by ARPACK ``eigsh``
in shift-invert mode around :math:`s = -(2\\pi f_s)^2` (default :math:`f_s` = 50 Hz), so that
:math:`K_s - sM` stays positive definite for free-free structures with rigid-body modes and can be
factorised by CHOLMOD (see :mod:`oracle.factorize`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from oracle.factorize import NotPositiveDefiniteError, lu_factor, spd_factor

__all__ = ["ModalBasis", "real_modes", "shifted_factor", "symmetric_part"]


def symmetric_part(A) -> sp.csr_matrix:
    """:math:`(A + A^T)/2` as CSR."""
    A = sp.csr_matrix(A)
    return ((A + A.T) * 0.5).tocsr()


@dataclass(frozen=True)
class ModalBasis:
    """Mass-normalised real modes.

    Attributes
    ----------
    vectors : ndarray of float, shape (n, m)
        :math:`\\Phi` with :math:`\\Phi^T M \\Phi = I`.
    omega2 : ndarray of float, shape (m,) [rad²/s²]
        :math:`\\omega^2` in increasing order (may be slightly negative for rigid-body modes).
    diagnostics : dict
        Backend, shift, timings [s].
    """

    vectors: np.ndarray
    omega2: np.ndarray
    diagnostics: dict = field(default_factory=dict)

    def __post_init__(self):
        V = np.asarray(self.vectors, float)
        w2 = np.asarray(self.omega2, float).reshape(-1)
        if V.ndim != 2 or V.shape[1] != w2.size:
            raise ValueError(f"vectors must have shape (n, {w2.size}), got {V.shape}")
        V.setflags(write=False)
        w2.setflags(write=False)
        object.__setattr__(self, "vectors", V)
        object.__setattr__(self, "omega2", w2)

    @property
    def n_modes(self) -> int:
        return int(self.omega2.size)

    @property
    def frequency_hz(self) -> np.ndarray:
        """Undamped natural frequencies, shape (m,) [Hz] (0 for rigid-body modes)."""
        return np.sqrt(np.clip(self.omega2, 0, None)) / (2 * np.pi)


def shifted_factor(K, M, shift_hz: float = 50.0, *, backend: str = "auto", symmetrize: bool = True):
    """Factor of :math:`K_s - sM`, :math:`s = -(2\\pi f_s)^2`, as :func:`real_modes` makes it.

    Parameters
    ----------
    K, M : sparse, shape (n, n)
        Stiffness (its symmetric part when ``symmetrize``) and mass.
    shift_hz : float [Hz]
        The shift :math:`f_s`.
    backend : {"auto", "cholmod", "superlu"}
        Factorisation; an indefinite shifted matrix falls back to LU.

    Returns
    -------
    oracle.factorize.Factor
        Pass it as ``real_modes(..., factor=F)`` to solve several times with one factorisation.
    """
    Ks = symmetric_part(K) if symmetrize else sp.csr_matrix(K)
    s = -((2 * np.pi * shift_hz) ** 2)
    A = (Ks - s * sp.csr_matrix(M)).tocsc()
    try:
        return spd_factor(A, backend=backend)
    except NotPositiveDefiniteError:
        return lu_factor(A)


def real_modes(K, M, n_modes: int, *, shift_hz: float = 50.0, backend: str = "auto",
               symmetrize: bool = True, tol: float = 0.0, factor=None) -> ModalBasis:
    """The ``n_modes`` lowest real modes of :math:`(K_s, M)`.

    Parameters
    ----------
    K, M : sparse, shape (n, n)
        Stiffness (its symmetric part is used when ``symmetrize``) and mass.
    n_modes : int
        Number of modes, ``1 <= n_modes < n``.
    shift_hz : float [Hz]
        Shift :math:`s = -(2\\pi f_s)^2` of the shift-invert iteration.
    backend : {"auto", "cholmod", "superlu"}
        Factorisation of :math:`K_s - sM`; an indefinite shifted matrix falls back to LU.
    tol : float
        ARPACK tolerance (0 = machine precision).
    factor : oracle.factorize.Factor, optional
        :func:`shifted_factor` of the same ``K``, ``M``, ``shift_hz`` (not checked beyond its size);
        saves the factorisation when the same problem is solved for a growing ``n_modes``.

    Returns
    -------
    ModalBasis
    """
    t0 = time.perf_counter()
    M = sp.csr_matrix(M)
    Ks = symmetric_part(K) if symmetrize else sp.csr_matrix(K)
    n = M.shape[0]
    if not (1 <= n_modes < n):
        raise ValueError(f"n_modes must satisfy 1 <= n_modes < n = {n}, got {n_modes}")
    s = -((2 * np.pi * shift_hz) ** 2)
    reused = factor is not None
    if factor is None:
        factor = shifted_factor(Ks, M, shift_hz, backend=backend, symmetrize=False)
    elif factor.n != n:
        raise ValueError(f"factor is of size {factor.n}, the problem of size {n}")
    t_fac = time.perf_counter() - t0
    op = spla.LinearOperator((n, n), matvec=factor.solve, dtype=float)
    if n <= 400 or (4 * n_modes >= n and n <= 20000):  # dense eigh beats ARPACK for k > n/4
        import scipy.linalg as sla

        w2, V = sla.eigh(Ks.toarray(), M.toarray(), subset_by_index=[0, n_modes - 1])
    else:
        rng = np.random.default_rng(0)
        w2, V = spla.eigsh(Ks, k=n_modes, M=M, sigma=s, OPinv=op, which="LM", tol=tol,
                           v0=rng.standard_normal(n), ncv=min(n, max(2 * n_modes + 1, 20)))
    order = np.argsort(w2)
    w2, V = w2[order], V[:, order]
    # re-normalise against M exactly (ARPACK's vectors are M-orthonormal to its tolerance)
    V = V / np.sqrt(np.einsum("ij,ij->j", V, M @ V))[None, :]
    return ModalBasis(
        vectors=V,
        omega2=w2,
        diagnostics={"backend": factor.backend, "shift_hz": shift_hz, "t_factor_s": t_fac, "factor_reused": reused,
                     "t_total_s": time.perf_counter() - t0},
    )
