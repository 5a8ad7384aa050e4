"""Projection CEA, as commercial codes do it, and its convergence check on real parts.

The QEP is projected on a basis :math:`V` (real modes of the symmetrised problem, optionally
enriched) and the small dense problem is solved:

.. math::

    (\\lambda^2 V^TMV + \\lambda V^TCV + V^TKV)\\,q = 0, \\qquad x = Vq .

Frequencies converge fast with the basis size; real parts do not (on the TU Berlin brake,
``../shared/data/tub-brake-4669dof``, a 1000-mode basis left real parts 4-62 % off), because the
non-symmetric friction stiffness and the friction/gyroscopic damping bend the complex modes out of
the span of the real ones. So the convergence check (:func:`projection_convergence`) judges
**real parts**: the error of mode :math:`j` at basis size :math:`m` against a reference is

.. math::

    e_j(m) = \\frac{|\\sigma_j(m) - \\sigma_j^{ref}|}{\\max(|\\sigma_j^{ref}|,\\ \\epsilon\\,|\\lambda_j^{ref}|)}

(:math:`\\epsilon` = ``floor``, default 1e-4, so that a near-zero real part is judged against a
growth rate that matters) and the projection is called converged at :math:`m` when
:math:`\\max_j e_j(m) \\le` ``rtol`` (default 0.05) together with a frequency error
:math:`\\max_j |\\omega_j(m) - \\omega_j^{ref}|/\\omega_j^{ref} \\le` ``ftol`` (default 1e-3).
The reference is the full-space solution (:func:`oracle.cea.solve_full`) or, lacking it, the
largest basis. Reference and projected modes are paired one-to-one by the Hungarian method on
:math:`|\\lambda - \\lambda^{ref}|`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from oracle.factorize import NotPositiveDefiniteError, lu_factor, spd_factor
from oracle.cea.dense import dense_eigenpairs, finish_result
from oracle.cea.qep import QEP, as_qep
from oracle.cea.realmodes import ModalBasis, real_modes, symmetric_part
from oracle.cea.result import UNSTABLE_TOL, CEAResult

__all__ = ["solve_projection", "enrich_basis", "projection_convergence", "ConvergenceRow",
           "match_eigenvalues"]


def _m_orthonormalize(W: np.ndarray, M, rtol: float = 1e-10) -> np.ndarray:
    """M-orthonormal basis of span(W), dropping directions with relative Gram eigenvalue < rtol."""
    G = W.T @ (M @ W)
    G = 0.5 * (G + G.T)
    ev, Q = np.linalg.eigh(G)
    keep = ev > rtol * ev.max()
    return W @ (Q[:, keep] / np.sqrt(ev[keep])[None, :])


def enrich_basis(basis: ModalBasis, qep: QEP, extra="static", *, shift_hz: float = 50.0,
                 backend: str = "auto") -> np.ndarray:
    """Add vectors to a real-mode basis and M-orthonormalise.

    Parameters
    ----------
    basis : ModalBasis
        Real modes :math:`\\Phi`, shape (n, m).
    qep : QEP
    extra : "static" or ndarray, shape (n, p)
        ``"static"``: the static response of the shifted symmetric stiffness to the non-symmetric
        and damping loads of each mode, :math:`(K_s - sM)^{-1}[(K - K_s)\\Phi,\\ C\\Phi]`
        (first-order correction of the modes by the friction terms); an array: user vectors, e.g.
        real and imaginary parts of complex modes from a full-space solve (a POD-type basis).

    Returns
    -------
    ndarray of float, shape (n, r)
        M-orthonormal basis; ``r <= m + p`` after dropping dependent directions.
    """
    Phi = basis.vectors
    if isinstance(extra, str):
        if extra != "static":
            raise ValueError(f"enrich must be 'static' or an array of vectors, got {extra!r}")
        Ks = symmetric_part(qep.K)
        s = -((2 * np.pi * shift_hz) ** 2)
        A = (Ks - s * qep.M).tocsc()
        try:
            F = spd_factor(A, backend=backend)
        except NotPositiveDefiniteError:
            F = lu_factor(A)
        loads = np.hstack([(qep.K - Ks) @ Phi, qep.C @ Phi])
        Y = F.solve(loads)
        Y = np.asarray(Y).reshape(Phi.shape[0], -1)
    else:
        Y = np.asarray(extra)
        if np.iscomplexobj(Y):
            Y = np.hstack([Y.real, Y.imag])
        if Y.ndim != 2 or Y.shape[0] != Phi.shape[0]:
            raise ValueError(f"enrichment vectors must have shape ({Phi.shape[0]}, p), got {Y.shape}")
    # deflate the part already in span(Phi) before orthonormalising, for a well-conditioned Gram
    Y = Y - Phi @ (Phi.T @ (qep.M @ Y))
    return _m_orthonormalize(np.hstack([Phi, Y]), qep.M)


def solve_projection(
    M,
    C,
    K,
    *,
    n_modes: int | None = None,
    basis: ModalBasis | np.ndarray | None = None,
    fmin: float = 0.0,
    fmax: float | None = None,
    enrich=None,
    shift_hz: float = 50.0,
    backend: str = "auto",
    observation_dofs=None,
    unstable_tol: float = UNSTABLE_TOL,
) -> CEAResult:
    """CEA by projection on real modes of the symmetrised problem.

    Parameters
    ----------
    M, C, K : sparse or array_like, shape (n, n)
    n_modes : int, optional
        Number of real modes (cut-off) when no ``basis`` is given. Take it well above the band:
        at least twice the number of modes below ``fmax``.
    basis : ModalBasis or ndarray (n, r), optional
        A precomputed basis (e.g. reused across realisations whose symmetric part is unchanged).
        An array is used as is (it should be M-orthonormal for a well-conditioned reduced problem).
    fmin, fmax : float [Hz]
        Band of returned eigenvalues.
    enrich : None, "static" or ndarray (n, p)
        Basis enrichment, see :func:`enrich_basis`.
    shift_hz, backend
        Passed to :func:`oracle.cea.realmodes.real_modes`.

    Returns
    -------
    CEAResult
        ``residuals`` are full-space backward errors, so they show the projection error;
        ``diagnostics['basis_size']`` is the reduced dimension.
    """
    t0 = time.perf_counter()
    qep = M if isinstance(M, QEP) else as_qep(M, C, K)
    if basis is None:
        if n_modes is None:
            raise ValueError("solve_projection needs n_modes (the real-mode cut-off) or a basis")
        basis = real_modes(qep.K, qep.M, n_modes, shift_hz=shift_hz, backend=backend)
    t_basis = time.perf_counter() - t0
    if isinstance(basis, ModalBasis):
        V = basis.vectors if enrich is None else enrich_basis(basis, qep, enrich, shift_hz=shift_hz,
                                                              backend=backend)
        basis_diag = dict(basis.diagnostics)
    else:
        V = np.asarray(basis, float)
        if V.ndim != 2 or V.shape[0] != qep.n:
            raise ValueError(f"basis array must have shape ({qep.n}, r), got {V.shape}")
        if enrich is not None:
            raise ValueError("enrich needs a ModalBasis (or n_modes), not a raw basis array")
        basis_diag = {}
    t1 = time.perf_counter()
    MV, CV, KV = qep.M @ V, qep.C @ V, qep.K @ V
    Mr, Cr, Kr = V.T @ MV, V.T @ CV, V.T @ KV
    lam, Q = dense_eigenpairs(Mr, Cr, Kr)
    X = V @ Q
    diag = {
        "basis_size": int(V.shape[1]),
        "n_real_modes": basis.n_modes if isinstance(basis, ModalBasis) else None,
        "enrichment": None if enrich is None else ("static" if isinstance(enrich, str) else "vectors"),
        "basis": basis_diag,
        "t_basis_s": t_basis,
        "t_reduced_s": time.perf_counter() - t1,
    }
    res = finish_result(qep, lam, X, fmin, fmax, "projection", observation_dofs, unstable_tol, diag)
    res.diagnostics["t_solve_s"] = time.perf_counter() - t0
    return res


def match_eigenvalues(ref: np.ndarray, other: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One-to-one pairing of two eigenvalue sets by the Hungarian method on :math:`|\\Delta\\lambda|`.

    Returns index arrays ``(i_ref, i_other)`` of equal length ``min(len(ref), len(other))``.
    """
    ref, other = np.asarray(ref, complex), np.asarray(other, complex)
    if ref.size == 0 or other.size == 0:
        return np.zeros(0, int), np.zeros(0, int)
    cost = np.abs(ref[:, None] - other[None, :])
    return linear_sum_assignment(cost)


@dataclass(frozen=True)
class ConvergenceRow:
    """Projection error at one basis size against the reference (see module docstring).

    Attributes
    ----------
    n_modes, basis_size : int
        Real modes requested and reduced dimension (after enrichment).
    n_ref, n_matched : int
        Reference eigenvalues in the band, and those paired within ``match_tol`` relative distance.
    max_freq_rel_err, median_freq_rel_err : float [-]
    max_real_rel_err, median_real_rel_err : float [-]
        :math:`e_j(m)` as defined above.
    max_real_abs_err : float [1/s]
    unstable_ref, unstable_found : int
        Unstable modes of the reference, and how many of them the projection also calls unstable.
    converged : bool
    t_solve_s : float [s]
    """

    n_modes: int
    basis_size: int
    n_ref: int
    n_matched: int
    max_freq_rel_err: float
    median_freq_rel_err: float
    max_real_rel_err: float
    median_real_rel_err: float
    max_real_abs_err: float
    unstable_ref: int
    unstable_found: int
    converged: bool
    t_solve_s: float


def projection_convergence(
    M,
    C,
    K,
    n_modes_list,
    *,
    reference: CEAResult | None = None,
    fmin: float = 0.0,
    fmax: float,
    enrich=None,
    rtol: float = 0.05,
    ftol: float = 1e-3,
    floor: float = 1e-4,
    match_tol: float = 0.02,
    shift_hz: float = 50.0,
    backend: str = "auto",
) -> list[ConvergenceRow]:
    """Errors of projection CEA against a reference as the basis grows, judged on real parts.

    One real-mode solve with ``max(n_modes_list)`` modes is sliced for the smaller bases. Without
    a ``reference`` the largest basis is the reference (then its own row has zero error).

    Parameters
    ----------
    n_modes_list : sequence of int
        Basis sizes (real modes) to test.
    reference : CEAResult, optional
        Full-space solution in the same band (``solve_full``).
    rtol, ftol, floor : float
        Convergence thresholds and real-part floor, see the module docstring.
    match_tol : float
        Pairs with :math:`|\\Delta\\lambda| > ` ``match_tol`` :math:`|\\lambda^{ref}|` are unmatched
        (a mode the basis misses) and make the row not converged.

    Returns
    -------
    list of ConvergenceRow
    """
    qep = M if isinstance(M, QEP) else as_qep(M, C, K)
    sizes = sorted(int(m) for m in n_modes_list)
    big = real_modes(qep.K, qep.M, sizes[-1], shift_hz=shift_hz, backend=backend)
    results = {}
    for m in sizes:
        sub = ModalBasis(big.vectors[:, :m], big.omega2[:m], big.diagnostics)
        results[m] = solve_projection(qep, None, None, basis=sub, fmin=fmin, fmax=fmax, enrich=enrich,
                                      shift_hz=shift_hz, backend=backend)
    ref = reference if reference is not None else results[sizes[-1]]
    lam_ref = ref.eigenvalues
    rows = []
    for m in sizes:
        r = results[m]
        i, j = match_eigenvalues(lam_ref, r.eigenvalues)
        dl = np.abs(r.eigenvalues[j] - lam_ref[i])
        good = dl <= match_tol * np.abs(lam_ref[i])
        i, j = i[good], j[good]
        lr, lp = lam_ref[i], r.eigenvalues[j]
        ferr = np.abs(lp.imag - lr.imag) / lr.imag if i.size else np.array([np.inf])
        rabs = np.abs(lp.real - lr.real) if i.size else np.array([np.inf])
        rrel = rabs / np.maximum(np.abs(lr.real), floor * np.abs(lr)) if i.size else np.array([np.inf])
        unst_ref = ref.unstable
        found = np.zeros(lam_ref.size, bool)
        found[i] = r.unstable[j]
        rows.append(ConvergenceRow(
            n_modes=m,
            basis_size=int(r.diagnostics["basis_size"]),
            n_ref=int(lam_ref.size),
            n_matched=int(i.size),
            max_freq_rel_err=float(ferr.max()),
            median_freq_rel_err=float(np.median(ferr)),
            max_real_rel_err=float(rrel.max()),
            median_real_rel_err=float(np.median(rrel)),
            max_real_abs_err=float(rabs.max()),
            unstable_ref=int(unst_ref.sum()),
            unstable_found=int((found & unst_ref).sum()),
            converged=bool(i.size == lam_ref.size and ferr.max() <= ftol and rrel.max() <= rtol),
            t_solve_s=float(r.diagnostics["t_reduced_s"]),
        ))
    return rows
