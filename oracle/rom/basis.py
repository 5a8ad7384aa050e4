"""Reduced bases of the ROM: the M-orthonormal POD of snapshots and its extension.

The basis is the M-orthonormal POD of a snapshot set by the method of snapshots: with unit-M-norm
snapshots :math:`W` and the Gram matrix :math:`G = W^TMW = Q\\Sigma^2Q^T`,

.. math:: V = W Q_r \\Sigma_r^{-1},\\qquad V^TMV = I,

keeping the smallest rank ``r`` whose discarded energy :math:`\\sum_{j>r}\\sigma_j^2 / \\sum_j\\sigma_j^2`
is at most ``1 - energy`` (and at most ``max_rank``). A second M-orthonormalisation pass removes
the round-off of the squared Gram. :func:`m_orthonormal_extend` appends new directions (the online
enrichment), :func:`modes_below` gives real modes below the band to hold in the basis, and
:func:`full_oracle` is the full-space reference the ROM is trained on and falls back to.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from oracle.cea import CEAResult, solve_full
from oracle.cea.realmodes import real_modes, shifted_factor
from oracle.rom.parametric import ParametricQEP

__all__ = ["ReducedBasis", "pod_basis", "m_orthonormal_extend", "full_oracle", "modes_below"]


@dataclass(frozen=True)
class ReducedBasis:
    """An M-orthonormal reduced basis and how it was made.

    Attributes
    ----------
    V : ndarray of float, shape (n, r)
        :math:`V^TMV = I`.
    singular_values : ndarray, shape (n_snapshots,)
        POD singular values of the unit-norm snapshot set (descending).
    training_points : tuple of dict
    training_results : tuple of CEAResult
        Full-space solutions at the training points (mode shapes on all DOFs).
    diagnostics : dict
        Energy criterion, ranks, timings [s].
    """

    V: np.ndarray
    singular_values: np.ndarray
    training_points: tuple = ()
    training_results: tuple = ()
    diagnostics: dict = field(default_factory=dict)

    def __post_init__(self):
        V = np.array(self.V, float)
        if V.ndim != 2 or V.shape[1] == 0:
            raise ValueError(f"basis must have shape (n, r) with r >= 1, got {V.shape}")
        V.setflags(write=False)
        object.__setattr__(self, "V", V)

    @property
    def size(self) -> int:
        """Reduced dimension r."""
        return int(self.V.shape[1])


def _m_orth(W: np.ndarray, M, rtol: float) -> tuple[np.ndarray, np.ndarray]:
    G = W.T @ (M @ W)
    G = 0.5 * (G + G.T)
    ev, Q = np.linalg.eigh(G)
    order = np.argsort(ev)[::-1]
    ev, Q = ev[order], Q[:, order]
    return ev, Q


def pod_basis(snapshots: np.ndarray, M, *, energy: float = 1 - 1e-10, max_rank: int | None = None,
              rtol: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """M-orthonormal POD basis of real snapshots (module docstring).

    Parameters
    ----------
    snapshots : ndarray, shape (n, s)
        Real (complex ones are split into real and imaginary parts).
    M : sparse, shape (n, n)
        Symmetric positive (semi-)definite mass.
    energy : float in (0, 1]
        Kept fraction of the POD energy.
    max_rank : int, optional
    rtol : float
        Directions with :math:`\\sigma_j^2 < rtol\\,\\sigma_1^2` are dropped regardless (dependence).

    Returns
    -------
    V : ndarray, shape (n, r)
    sigma : ndarray, shape (s,)
        Singular values (descending, zero-clipped).
    """
    W = np.asarray(snapshots)
    if np.iscomplexobj(W):
        W = np.hstack([W.real, W.imag])
    if W.ndim != 2 or W.shape[1] == 0:
        raise ValueError(f"snapshots must have shape (n, s) with s >= 1, got {W.shape}")
    if not 0 < energy <= 1:
        raise ValueError(f"energy must lie in (0, 1], got {energy}")
    nrm = np.sqrt(np.maximum(np.einsum("ij,ij->j", W, M @ W), 0.0))
    W = W[:, nrm > 0] / nrm[nrm > 0][None, :]
    ev, Q = _m_orth(W, M, rtol)
    ev = np.clip(ev, 0.0, None)
    cum = np.cumsum(ev) / ev.sum()
    r = int(np.searchsorted(cum, energy - 1e-15) + 1)
    r = min(r, int(np.sum(ev > rtol * ev[0])))
    if max_rank is not None:
        r = min(r, int(max_rank))
    V = W @ (Q[:, :r] / np.sqrt(ev[:r])[None, :])
    # second pass against round-off of the squared Gram
    ev2, Q2 = _m_orth(V, M, rtol)
    V = V @ (Q2 / np.sqrt(ev2)[None, :])
    return V, np.sqrt(ev)


def m_orthonormal_extend(V: np.ndarray, Y: np.ndarray, M, *, rtol: float = 1e-10) -> np.ndarray:
    """Append the part of span(Y) M-orthogonal to span(V) to an M-orthonormal ``V``.

    The columns of ``Y`` are scaled to unit M-norm and deflated against ``V``; directions whose
    Gram eigenvalue (squared deflated M-norm) is below ``rtol`` (default: M-norm 1e-5) are dropped.

    Returns
    -------
    ndarray, shape (n, r + p')
    """
    Y = np.asarray(Y)
    if np.iscomplexobj(Y):
        Y = np.hstack([Y.real, Y.imag])
    nrm0 = np.sqrt(np.maximum(np.einsum("ij,ij->j", Y, M @ Y), 0.0))
    Y = Y[:, nrm0 > 0] / nrm0[nrm0 > 0][None, :]
    for _ in range(2):  # twice is enough (Kahan's "twice is enough" re-orthogonalisation)
        Y = Y - V @ (V.T @ (M @ Y))
    ev, Q = _m_orth(Y, M, rtol)
    keep = ev > rtol
    if not np.any(keep):
        return V
    Z = Y @ (Q[:, keep] / np.sqrt(ev[keep])[None, :])
    Z = Z - V @ (V.T @ (M @ Z))
    ev2, Q2 = _m_orth(Z, M, rtol)
    Z = Z @ (Q2 / np.sqrt(ev2)[None, :])
    return np.hstack([V, Z])


def full_oracle(problem: ParametricQEP, *, fmin: float, fmax: float, seed: int = 0, **options
                ) -> Callable[[Mapping[str, float]], CEAResult]:
    """The full-space reference ``params -> CEAResult`` (shapes on all DOFs) of a parametric QEP."""

    def solve(params):
        M, C, K = problem.matrices(params)
        return solve_full(M, C, K, fmin=fmin, fmax=fmax, seed=seed, **options)

    return solve


def modes_below(problem: ParametricQEP, params: Mapping[str, float], f_hz: float, *, n_start: int = 20,
                shift_hz: float = 1.0) -> np.ndarray:
    """Real modes of the symmetric part of ``(K, M)`` at ``params`` below ``f_hz``, for the basis.

    A Galerkin basis built from band eigenvectors only lacks the spectrum below the band, and the
    projected problem can then carry *spurious interior* Ritz values in the band: combinations of
    basis vectors whose Rayleigh quotient falls between true eigenvalues (measured on the coarse FE
    brake with the rigid-body calliper, whose modes at 370-750 Hz lie below a 1-3 kHz band: one
    spurious value near 2.9 kHz in 3 of 4 held-out realisations, backward error 4-5e-5, and none
    with these modes in the basis; ``benchmarks/rom_speed.py``). Pass the result as ``extra_vectors`` of
    :func:`oracle.rom.offline.train_basis`.

    Parameters
    ----------
    problem : ParametricQEP
    params : mapping
        Parameter point (e.g. nominal, friction off, so that the symmetric part is definite).
    f_hz : float [Hz]
        Modes strictly below are returned.
    n_start : int
        Modes requested first; doubled until the highest one reaches ``f_hz``.
    shift_hz : float [Hz]
        Shift of the shift-invert iteration (see :func:`oracle.cea.realmodes.real_modes`).

    Returns
    -------
    ndarray, shape (n, k)
        Mass-normalised real modes, ``k >= 0``.
    """
    if not f_hz > 0:
        raise ValueError(f"f_hz must be > 0 Hz, got {f_hz!r}")
    M, _, K = problem.matrices(dict(params))
    factor = shifted_factor(K, M, shift_hz)  # one factorisation for every request of the growth
    n = max(1, int(n_start))
    while True:
        n = min(n, problem.n - 2)
        basis = real_modes(K, M, n, shift_hz=shift_hz, factor=factor)
        if basis.frequency_hz[-1] >= f_hz or n >= problem.n - 2:
            break
        n *= 2
    return np.asarray(basis.vectors[:, basis.frequency_hz < f_hz])
