"""LuGre friction in the FE CEA: the bristle states eliminated exactly, one Newton solve per mode.

Linearised about steady sliding at the pair's speed :math:`v_i` (:class:`oracle.friction.LuGreLinearization`),
pair :math:`i`'s friction coefficient responds to its sliding-speed perturbation
:math:`\\delta v_i = -g_i^T\\dot u` (:mod:`oracle.fe.coupling`) through one bristle state,

.. math:: \\delta\\dot z_i = a_i\\,\\delta v_i - b_i\\,\\delta z_i, \\qquad
          \\delta\\mu_i = \\sigma_0\\,\\delta z_i + \\sigma_1\\,\\delta\\dot z_i + \\sigma_2\\,\\delta v_i .

Eliminating :math:`\\delta z_i = a_i\\,\\delta v_i / (\\lambda + b_i)` is exact for every solution
:math:`\\propto e^{\\lambda t}`: the friction damping of a slope law, :math:`\\sum_i \\mu'_i N_i g_i g_i^T`,
becomes :math:`C_f(\\lambda) = \\sum_i H_i(\\lambda) N_i g_i g_i^T` with the transfer function
:math:`H_i(\\lambda) = a_i(\\sigma_0 + \\sigma_1\\lambda)/(\\lambda + b_i) + \\sigma_2` [s/m]. So the
eigenvalues of the linear system augmented with one bristle state per active pair are, apart from
the bristle-relaxation eigenvalues (real, near :math:`-b_i`, far below the band), exactly the
solutions of the *nonlinear* eigenproblem

.. math:: T(\\lambda)x = [\\lambda^2 M + \\lambda(C + C_f(\\lambda)) + K + K_f]\\,x = 0 .

Treatment here. :math:`C_f(0)` is the slope law of the steady characteristic,
:math:`H_i(0) = \\mu_{ss}'(v_i)`; the ordinary quadratic CEA with it gives a start
:math:`(\\lambda^{(0)}, x^{(0)})` for every mode, and nonlinear inverse iteration (Ruhe 1973,
doi:10.1137/0710059),

.. math:: y = T(\\lambda_k)^{-1} T'(\\lambda_k) x_k, \\qquad
          \\lambda_{k+1} = \\lambda_k - \\frac{u^H x_k}{u^H y}, \\qquad x_{k+1} = \\frac{y}{u^H y},

(:math:`u = x^{(0)}`, :math:`u^H x_k = 1`) converges quadratically to the mode's own eigenvalue of
:math:`T` — the per-mode fixed point of a frequency-dependent friction damping, with :math:`H`
taken at the mode's own complex eigenvalue rather than at :math:`i\\,\\mathrm{Im}\\lambda`, so
nothing is approximated beyond the linearisation and the projection basis. In a projection CEA the
same is done on the reduced matrices :math:`V^T(\\cdot)V`, i.e. exactly for the augmented system
restricted to the basis. Pairs are grouped by sliding speed (one :math:`H` per node radius), so
:math:`C_f(\\lambda) = C_f(0) + \\sum_g (H_g(\\lambda) - H_g(0))\\,C_g` with a few fixed matrices
:math:`C_g = \\sum_{i \\in g} N_i g_i g_i^T` [N].

Limits: :math:`\\sigma_0 \\to \\infty` gives :math:`b_i \\to \\infty` and :math:`H_i \\to H_i(0)`, the
slope law (error :math:`O(|\\lambda|/b_i)`); a flat Stribeck curve (:math:`\\mu_s = \\mu_c`) gives
:math:`a_i = 0`, :math:`H_i \\equiv \\sigma_2`, so with :math:`\\sigma_2 = 0` LuGre is Coulomb friction.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from oracle.friction import LuGreFriction

from oracle.fe.contact import ContactState
from oracle.fe.coupling import friction_damping
from oracle.fe.model import BrakeModel

__all__ = ["LuGreTerms", "LuGreModes", "lugre_terms", "refine_modes"]


@dataclass(frozen=True)
class LuGreTerms:
    """Frequency-dependent part of the LuGre friction damping of one contact state.

    Attributes
    ----------
    speeds : ndarray, shape (n_groups,) [m/s]
        Sliding speed of each group of pairs.
    linearizations : tuple of LuGreLinearization
        LuGre linearised at each group's speed.
    matrices : tuple of (n, n) sparse or ndarray [N]
        :math:`C_g = \\sum_{i \\in g} N_i g_i g_i^T` (free DOFs, or reduced by :meth:`reduce`).
    """

    speeds: np.ndarray
    linearizations: tuple
    matrices: tuple

    @property
    def n_groups(self) -> int:
        return len(self.linearizations)

    def delta_slope(self, lam: complex) -> np.ndarray:
        """:math:`H_g(\\lambda) - H_g(0)` per group, complex, shape (n_groups,) [s/m]."""
        return np.array([complex(lin.transfer(lam)) - lin.dc_gain for lin in self.linearizations])

    def slope_derivative(self, lam: complex) -> np.ndarray:
        """:math:`H_g'(\\lambda) = a(\\sigma_1 b - \\sigma_0)/(\\lambda + b)^2` per group [s^2/m]."""
        return np.array([lin.a * (lin.sigma1 * lin.b - lin.sigma0) / (lam + lin.b) ** 2
                         for lin in self.linearizations], dtype=complex)

    def damping(self, lam: complex):
        """:math:`C_f(\\lambda) - C_f(0) = \\sum_g (H_g(\\lambda) - H_g(0)) C_g` [N s/m]."""
        return _combine(self.matrices, self.delta_slope(lam))

    def reduce(self, V: np.ndarray) -> "LuGreTerms":
        """The same terms in the coordinates of a basis ``V`` (n, m): :math:`V^T C_g V`."""
        out = []
        for Cg in self.matrices:
            Cg = sp.csr_matrix(Cg)
            P = np.flatnonzero(np.diff(Cg.indptr))  # C_g is symmetric: its rows are its columns
            VP = V[P]
            out.append(VP.T @ (Cg[P][:, P] @ VP))
        return replace(self, matrices=tuple(out))

    def norms(self) -> np.ndarray:
        """Frobenius norm of each :math:`C_g` [N]; the groups have disjoint DOFs, so
        :math:`\\|\\sum_g w_g C_g\\|_F^2 = \\sum_g |w_g|^2 \\|C_g\\|_F^2`."""
        return np.array([float(sp.linalg.norm(Cg)) if sp.issparse(Cg) else float(np.linalg.norm(Cg))
                         for Cg in self.matrices])


@dataclass(frozen=True)
class LuGreModes:
    """Eigenpairs of the LuGre nonlinear eigenproblem refined from the slope-law ones.

    Attributes
    ----------
    eigenvalues : ndarray of complex, shape (k,) [1/s]
    vectors : ndarray of complex, shape (n, k)
        Unit 2-norm eigenvectors in the coordinates of the matrices given.
    iterations : ndarray of int, shape (k,)
        Newton steps per mode (0: the start already solved :math:`T`).
    start : ndarray of complex, shape (k,)
        The slope-law eigenvalues the iterations started from.
    """

    eigenvalues: np.ndarray
    vectors: np.ndarray
    iterations: np.ndarray
    start: np.ndarray


def _combine(mats, w):
    out = None
    for wg, Cg in zip(w, mats, strict=True):
        if wg == 0:
            continue
        out = Cg * wg if out is None else out + Cg * wg
    return out


def lugre_terms(model: BrakeModel, state: ContactState, law: LuGreFriction, speed) -> LuGreTerms:
    """Group the active pairs by sliding speed and linearise LuGre at each.

    Parameters
    ----------
    model : BrakeModel
    state : ContactState
    law : LuGreFriction
    speed : ndarray, shape (n_pairs,) [m/s]
        Sliding speed of every pair (:func:`oracle.fe.coupling.sliding_speed`), ``> 0``.

    Returns
    -------
    LuGreTerms
        Sparse :math:`C_g` on the free DOFs.
    """
    v = np.asarray(speed, float)
    if v.shape != (model.pairs.n,):
        raise ValueError(f"speed must have one entry per pair, shape ({model.pairs.n},), got {v.shape}")
    active = np.asarray(state.active, bool)
    if not np.any(active):
        return LuGreTerms(speeds=np.zeros(0), linearizations=(), matrices=())
    # pairs on one node radius share their speed to round-off: group on 1e-12 relative
    key = np.round(v / np.max(v[active]), 12)
    speeds, lins, mats = [], [], []
    for k in np.unique(key[active]):
        sel = active & (key == k)
        v0 = float(np.mean(v[sel]))
        lins.append(law.linearize(v0))
        speeds.append(v0)
        mats.append(friction_damping(model, state, sel.astype(float)))
    return LuGreTerms(speeds=np.asarray(speeds), linearizations=tuple(lins), matrices=tuple(mats))


def _solver(A):
    if sp.issparse(A):
        return spla.splu(A.tocsc()).solve
    lu = sla.lu_factor(A, check_finite=False)
    return lambda b: sla.lu_solve(lu, b, check_finite=False)


def refine_modes(M, C, K, terms: LuGreTerms, lam0, X0, *, rtol: float = 1e-11, max_iter: int = 30) -> LuGreModes:
    """Refine slope-law eigenpairs to eigenpairs of :math:`T(\\lambda)` (see the module docstring).

    Parameters
    ----------
    M, C, K : (n, n) sparse or ndarray
        Mass [kg], damping with the slope-law friction damping :math:`C_f(0)` [N s/m], stiffness
        with :math:`K_f` [N/m]; all dense or all sparse (``terms`` in the same coordinates).
    terms : LuGreTerms
    lam0 : array_like of complex, shape (k,) [1/s]
        Eigenvalues of the slope-law problem :math:`\\lambda^2 M + \\lambda C + K`.
    X0 : ndarray, shape (n, k)
        Their eigenvectors.
    rtol : float
        Stop when a Newton step changes :math:`\\lambda` by at most ``rtol * |lambda|``.
    max_iter : int

    Returns
    -------
    LuGreModes

    Raises
    ------
    RuntimeError
        A mode that does not converge in ``max_iter`` steps, or two modes that converge to one
        eigenvalue (a start too far from its own eigenvalue).
    """
    lam0 = np.asarray(lam0, complex).reshape(-1)
    X0 = np.asarray(X0, complex)
    if X0.shape != (M.shape[0], lam0.size):
        raise ValueError(f"X0 must have shape ({M.shape[0]}, {lam0.size}), got {X0.shape}")
    lam_out = lam0.copy()
    X_out = X0 / np.linalg.norm(X0, axis=0, keepdims=True) if lam0.size else X0.copy()
    its = np.zeros(lam0.size, dtype=np.int64)
    if terms.n_groups == 0:
        return LuGreModes(eigenvalues=lam_out, vectors=X_out, iterations=its, start=lam0)

    def T_and_dT(lam):
        dC = terms.damping(lam)
        dH = terms.slope_derivative(lam)
        # d/dlam [lam (H(lam) - H(0))] = (H(lam) - H(0)) + lam H'(lam)
        dC1 = _combine(terms.matrices, terms.delta_slope(lam) + lam * dH)
        T = lam * lam * M + lam * C + K
        dT = 2 * lam * M + C
        if dC is not None:
            T = T + lam * dC
        if dC1 is not None:
            dT = dT + dC1
        return T, dT

    for j, (lam, x) in enumerate(zip(lam0, X_out.T, strict=True)):
        if not np.any(terms.delta_slope(lam)):
            continue  # H is constant (flat Stribeck curve): the slope-law pair is exact
        u = x.conj() / np.vdot(x, x).real  # fixed normalisation: sum(u * x) = x^H x / |x|^2 = 1
        x = x.copy()
        for k in range(1, max_iter + 1):
            T, dT = T_and_dT(lam)
            y = _solver(T)(dT @ x)
            uy = np.sum(u * y)
            step = np.sum(u * x) / uy
            lam_new = lam - step
            x = y / uy
            if abs(lam_new - lam) <= rtol * abs(lam_new):
                lam = lam_new
                its[j] = k
                break
            lam = lam_new
        else:
            raise RuntimeError(f"LuGre mode {j} (start {lam0[j]:.6g} 1/s) did not converge in {max_iter} Newton "
                               f"steps; last step {abs(step):.3g} 1/s, expected <= {rtol:.1e} x |lambda|")
        lam_out[j], X_out[:, j] = lam, x / np.linalg.norm(x)
    # distinct starts must stay distinct
    if lam_out.size > 1:
        d = np.abs(lam_out[:, None] - lam_out[None, :]) + np.diag(np.full(lam_out.size, np.inf))
        i, j = np.unravel_index(np.argmin(d), d.shape)
        if d[i, j] <= 1e-9 * abs(lam_out[i]) and abs(lam0[i] - lam0[j]) > 1e-9 * abs(lam0[i]):
            raise RuntimeError(f"LuGre modes {i} and {j} (starts {lam0[i]:.6g}, {lam0[j]:.6g} 1/s) converged to "
                               f"one eigenvalue {lam_out[i]:.6g} 1/s; expected distinct eigenvalues")
    return LuGreModes(eigenvalues=lam_out, vectors=X_out, iterations=its, start=lam0)
