r"""Online stage: reduced solve per realisation, full-space error control, fallback and enrichment.

Per realisation :math:`p`: reduced matrices :math:`\sum_i\theta_i(p)V^TA_iV` (+ the directly
projected remainder), a dense solve of the :math:`r\times r` QEP giving eigenvalues
:math:`\tilde\lambda`, right and left reduced vectors :math:`q, w`, lifted to
:math:`x = Vq,\ y = Vw` (:math:`\|x\|_2 = 1`). Three numbers per eigenpair in the band, all from
full-space residuals:

* the **indicator**, the relative backward error
  :math:`\eta = \|P(\tilde\lambda)x\| / ((|\tilde\lambda|^2\|M\|_F + |\tilde\lambda|\|C\|_F + \|K\|_F)\|x\|)`
  (as :func:`oracle.cea.backward_errors`);
* the **eigenvalue error bound**

  .. math:: \epsilon = \frac{\|P(\tilde\lambda)x\|_2\,\|y\|_2}{|y^H P'(\tilde\lambda) x|},
            \qquad P'(\lambda) = 2\lambda M + C .

  :math:`x` is an exact eigenvector of :math:`P(\tilde\lambda) - r x^H` (:math:`r = P(\tilde\lambda)x`),
  a perturbation of 2-norm :math:`\|r\|`; first-order perturbation theory of a simple eigenvalue
  bounds the distance to the nearest exact eigenvalue by :math:`\|r\|` times the condition number
  :math:`\|y\|\|x\|/|y^HP'x|`, here evaluated with the Ritz vectors. It is not rigorous (first order,
  approximate left vector) but pessimistic: for a Galerkin projection (:math:`V^Tr = 0`) the actual
  error is of second order. Measured on the coarse FE brake (``tests/test_rom.py``,
  ``benchmarks/rom_speed.py``, 10 held-out samples): :math:`\epsilon` exceeds the true error by
  factors of 2300 to 6e6, so it bounds it, but is far too loose to decide acceptance on real parts.

* the **error estimate** of the eigenvalue, second order in the residuals,

  .. math:: \hat\epsilon = \mu / \kappa ,\qquad
            \mu = \frac{\|Dr\|_2\,\|Ds\|_2}{|y^H P'(\tilde\lambda) x|},\qquad
            D = \mathrm{diag}(K)^{-1/2},

  with the left residual :math:`s = P(\tilde\lambda)^Hy` (``estimator="scaled"``, default;
  :func:`~oracle.rom.measures.second_order_measure`), and the *effectivity* :math:`\kappa` calibrated offline by
  leave-one-out over the training points (:func:`~oracle.rom.effectivity.loo_effectivity`: the smallest ratio
  :math:`\mu/|\tilde\lambda-\lambda|` over the band modes of each point's ROM built without that
  point), divided by a safety factor (2). Why: the basis holds right *and* left vectors, and the
  error of such a Galerkin Ritz value is :math:`\approx |s^HP(\lambda)^{-1}_\perp r|/|y^HP'x|`
  (:math:`P^{-1}_\perp` the inverse on the part of the spectrum the basis does not hold). Measured
  in the scaled norm, :math:`\|D^{-1}P^{-1}_\perp D^{-1}\|` is of order one when that part lies
  well away from the band (:math:`D^{-2}` stands in for :math:`K^{-1}`, under which it is
  :math:`\max_j \omega_j^2/|\omega_j^2 - \omega^2|` over the modes not held), so :math:`\mu` is of
  the size of the error without calibration. Measured against the full solver (held-out points):
  coarse FE brake, 1-3 kHz, 120 band modes: :math:`\mu` = 0.57 to 154 times the error (the
  :math:`K^{-1}` norm: 0.90 to 187); default mesh, 7-8 kHz, 6 samples: 0.26 to 15.5 (the
  :math:`K^{-1}` norm on 4 of them: 1.1 to 46); chain model 0.74 to 53 (``tests/test_rom.py``).
  ``estimator="product"`` uses :math:`\mu = \epsilon\eta` (the right residual squared in the plain
  2-norm, normalised by the matrices' Frobenius norms) instead: its ratio to the error is a
  model-dependent constant (1.7e-5 to 3.4e-3 coarse, 1.2e-6 to 5.0e-5 default), which only the
  leave-one-out can supply.

**Why pairs at round-off distance are left out of the leave-one-out.** Taken over every paired
mode, the minimum includes modes the basis holds exactly (default mesh with the homogenised ring:
7695 Hz, a mode of a component the friction does not couple, backward error 1e-14, measure 1e-19).
Their "error" against the full solver, 4e-10 (1e-14 relative), is the full solver's own round-off
(its eigenvalues are within 2.3e-12 relative of Rayleigh-quotient-refined ones on the coarse
brake), so their ratio (1.9e-11 instead of the 1e-6 or more of every other mode) would set
:math:`\kappa` 1e4 times too small: the estimate came out 1e3-1e5 times too large on lightly damped
stable modes, and the control accepted 0 of 6 realisations. So pairs closer than
:data:`~oracle.rom.effectivity.LOO_NOISE_FLOOR` (1e-11) :math:`|\lambda|` are left out (test: a
decoupled oscillator added to the chain model).

**Why the backward error alone missed a 9.7 % real-part error** (``benchmarks/rom_speed.py``, coarse
brake, held-out sample 2, the 2531 Hz pair): the mode was unstable by only 3.2 1/s (flutter pair
close to its coalescence: 17 1/s to the nearest other eigenvalue, its stable partner), so its
eigenvalue is ill-conditioned: a backward error of 3.6e-8, as small as at well-conditioned modes,
moved it by 0.32 1/s, 10 % of its real part. The backward error sees the residual but not the
condition number :math:`\|x\|\|y\|/|y^HP'x|`, nor the size of the real part the error is compared
with. :math:`\hat\epsilon` has both: 2.5 1/s there (the product estimator, safety 2), against a
tolerance of 0.18 1/s.

**Cost.** The residuals are full-space ones, but formed from offline reduced forms of the basis
(:mod:`oracle.rom.residual`: the triangular factor of the affine terms times ``V`` and the rows of
``V`` at the remainder's DOFs), and the shapes are lifted on the observation DOFs only
(:meth:`RomOracle.lift` on request): per realisation nothing of size ``n`` is assembled or
multiplied; ``residual="explicit"`` gives the same numbers (up to round-off) the direct way.

**Acceptance** (``control="indicator"``, default), per band mode:

1. :math:`\eta \le` ``indicator_tol`` (default ``indicator_factor`` (10) times the residual floor of
   the basis, the largest :math:`\eta` of the ROM at its own training points; it flags
   extrapolation: with a basis trained on mu_c and E_x only, :math:`\eta` was 4e-10 to 8e-9 at
   training points and 1.7e-7 to 2.7e-7 with E_z, G_xz outside the design);
2. a mode that may be unstable (:math:`\Re\tilde\lambda + \hat\epsilon > 0`) must have
   :math:`\hat\epsilon \le r_{tol}\max(|\Re\tilde\lambda|, \phi|\tilde\lambda|)` (``rtol_real``
   0.05, ``real_floor`` :math:`\phi` = 1e-4): its real part, hence its stability, is then known to
   the stated tolerance;

and at least ``min_modes`` modes are in the band. Measured (``benchmarks/rom_speed.py``, held-out
i.i.d. samples, right + left training vectors and the nominal modes below the band): coarse brake
(15,834 DOF, 3.0-3.8 kHz, 8 training points, 10 samples, ``rom_speed.json``): leave-one-out
effectivity of the scaled measure 0.64 (per point 0.64 to 1.42; of the product 2.1e-5), the
estimate at least 1.76 times every true error, 9 of 10 accepted (frequency error <= 6.0e-6,
unstable real parts within 1.6e-5); no sample had a real part beyond the tolerance, and the
rejected one had a 3373 Hz mode of growth rate 3.76 1/s estimated 4.21 1/s off. Default mesh
(80,922 DOF, 7-8 kHz holding the 7.74 kHz unstable pair, mu_c ~ U(0.15, 0.55), 6 training
points, 6 samples, ``rom_speed_default_unstable_scaled.json``): effectivity 0.22 (of the product,
with the round-off pairs left out, 1.2e-6; with them 1.9e-11 on the homogenised ring), the
estimate at least 1.90 times every true error above the reference's round-off, 6 of 6 accepted
(on the homogenised ring without the round-off floor 0 of 6; the product estimator with the floor
also 6 of 6), frequency error <= 5.6e-5, real-part error of the unstable mode 1.5e-4, ROM 0.14 s
against 48 s for the full solver. ``tests/test_rom.py`` checks coverage and
rejection on held-out points with a 6-point and deliberately weak 3- and 2-point bases (slow) and on the
chain model. With the lumped calliper and bracket as rigid bodies, a basis of band vectors alone
carries spurious Ritz values in the band (no exact eigenvalue near them), which the control
rejects as it should; the nominal modes below the band, also in the basis, remove them
(:func:`oracle.rom.basis.modes_below`).
With ``control="bound"`` a mode is accepted when :math:`\epsilon \le f_{tol}\Im\tilde\lambda` and,
if it may be unstable, :math:`\epsilon \le r_{tol}\max(|\Re\tilde\lambda|, \phi|\tilde\lambda|)`
(first order: falls back almost always). One rejected mode sends the realisation to the full
oracle, whose eigenvectors enrich the basis (M-orthonormally) when ``enrich`` is on. No number can
see an exact eigenvalue in the band with no Ritz value near it (a mode the basis misses entirely):
``min_modes`` guards the count.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from oracle.cea import CEAResult, as_qep, match_eigenvalues
from oracle.cea.qep import band_mask

from oracle.linalg import real_times_complex
from oracle.rom.basis import ReducedBasis, full_oracle, m_orthonormal_extend
from oracle.rom.measures import eigenpair_errors, reduced_eigentriplets, second_order_measure
from oracle.rom.parametric import ParametricQEP
from oracle.rom.residual import jacobi_weights, reduced_errors, residual_forms
from oracle.rom.settings import LOO_KEYS, RomSettings

__all__ = ["RomOracle", "RomRecord", "RomSolve"]


@dataclass(frozen=True)
class RomSolve:
    """One reduced solve and its error control, before any fallback (shapes (k,) unless noted).

    Attributes
    ----------
    eigenvalues : ndarray of complex [1/s + i rad/s]
    coordinates : ndarray of complex, shape (r, k)
        Reduced right vectors :math:`q`, scaled so that :math:`x = Vq` has unit 2-norm and its
        largest-modulus entry among the lifted rows is real and positive
        (:meth:`RomOracle.lift` gives ``x`` on any rows).
    shapes : ndarray of complex, shape (n_obs, k)
        :math:`x` at the oracle's ``observation_dofs`` (all DOFs when it has none).
    backward_error : ndarray [-]
        Indicator :math:`\\eta`.
    bound : ndarray [1/s]
        First-order eigenvalue error bound :math:`\\epsilon` (see :func:`~oracle.rom.measures.eigenpair_errors`).
    estimate : ndarray [1/s]
        Second-order error estimate: the estimator's measure over the effectivity :math:`\\kappa`
        (module docstring).
    accepted : ndarray of bool
    measure : ndarray [1/s] or None
        The scaled two-sided measure :math:`\\|Dr\\|\\|Ds\\|/|y^HP'x|`
        (:func:`~oracle.rom.measures.second_order_measure`), when formed.
    """

    eigenvalues: np.ndarray
    coordinates: np.ndarray
    shapes: np.ndarray
    backward_error: np.ndarray
    bound: np.ndarray
    estimate: np.ndarray
    accepted: np.ndarray
    measure: np.ndarray | None = None


@dataclass(frozen=True)
class RomRecord:
    """What happened in one online call.

    Attributes
    ----------
    index : int
        Call number of this oracle (0, 1, ...).
    fell_back : bool
        The full oracle answered (some mode failed the acceptance test).
    reason : str
        ``""`` when accepted, else why (mode, backward error, bound, tolerance).
    basis_size : int
        Reduced dimension used by the ROM solve.
    n_modes : int
        Modes in the band of the returned result.
    max_backward_error : float [-]
    max_rel_bound : float [-]
        :math:`\\max_j \\epsilon_j / |\\tilde\\lambda_j|` of the ROM solve.
    n_rejected : int
        ROM modes failing the test.
    n_added : int
        Basis vectors added by the enrichment (0 without fallback).
    t_rom_s, t_total_s : float [s]
    """

    index: int
    fell_back: bool
    reason: str
    basis_size: int
    n_modes: int
    max_backward_error: float
    max_rel_bound: float
    n_rejected: int
    n_added: int
    t_rom_s: float
    t_total_s: float

    def __post_init__(self):
        if self.index < 0 or self.basis_size < 1 or self.n_modes < 0 or self.n_added < 0:
            raise ValueError(f"invalid RomRecord counts: index={self.index}, basis_size={self.basis_size}, "
                             f"n_modes={self.n_modes}, n_added={self.n_added}")
        if self.fell_back != bool(self.reason):
            raise ValueError(f"fell_back={self.fell_back} but reason={self.reason!r}")


class RomOracle:
    """Parametric reduced-order CEA with error control (module docstring).

    Parameters
    ----------
    problem : ParametricQEP
    basis : ReducedBasis or ndarray (n, r)
        M-orthonormal basis (from :func:`oracle.rom.train_basis`).
    settings : RomSettings
        Band, acceptance test, tolerances and estimator (:class:`~oracle.rom.settings.RomSettings`).
    full_solver : callable, optional
        ``params -> CEAResult`` with shapes on all DOFs (default the full-space solver,
        :func:`oracle.rom.basis.full_oracle` with ``settings.seed``).
    observation_dofs : array_like of int, optional
        Rows kept in the returned mode shapes (default all).
    weights : ndarray, shape (n,), optional
        Row scaling of the ``"scaled"`` measure; default :func:`oracle.rom.residual.jacobi_weights` of
        the problem's stiffness at ``{}`` (its default parameters) or, if those are incomplete, at the
        basis' first training point.

    Attributes
    ----------
    settings : RomSettings
    residual : {"reduced", "explicit"}
        ``settings.residual``, or ``"explicit"`` for a problem with a remainder but no
        ``remainder_dofs``.
    indicator_tol : float [-]
        ``settings.indicator_tol``, or ``indicator_factor`` times :attr:`training_floor`.
    training_floor : float [-]
        Largest backward error of the ROM modes paired with the full solution at the basis' training
        points (NaN when ``settings.indicator_tol`` was given): the residual floor of the basis where it
        is exact up to the POD truncation.
    min_modes : int
        ``settings.min_modes``, or one less than the fewest band modes at the training points.
    effectivity : float
        :math:`\\kappa` after the safety factor: ``settings.effectivity`` (default the basis'
        leave-one-out value for the estimator, ``basis.diagnostics[LOO_KEYS[estimator]]``, or 1 when
        the basis has none: for ``"product"`` an estimate thousands of times too large on the FE
        brake; the ``"scaled"`` measure is of the size of the error) divided by ``settings.safety``.
    weights : ndarray, shape (n,) or None
        Row scaling of the scaled measure (``None`` for ``estimator="product"``).
    V : ndarray, shape (n, r)
        The current basis (read-only; replaced when an enrichment adds vectors).
    records : list of RomRecord
        One per :meth:`solve` call.
    """

    def __init__(self, problem: ParametricQEP, basis, settings: RomSettings, *,
                 full_solver: Callable[[Mapping[str, float]], CEAResult] | None = None, observation_dofs=None,
                 weights: np.ndarray | None = None):
        if not isinstance(settings, RomSettings):
            raise TypeError(f"settings must be a RomSettings, got {type(settings).__name__}")
        self.settings = settings
        residual = settings.residual
        if residual == "reduced" and problem.remainder is not None and problem.remainder_dofs is None:
            residual = "explicit"
        self.residual = residual
        effectivity = settings.effectivity
        if effectivity is None:
            effectivity = basis.diagnostics.get(LOO_KEYS[self.estimator]) if isinstance(basis, ReducedBasis) else None
            effectivity = 1.0 if effectivity is None else effectivity
        if not effectivity > 0:
            raise ValueError(f"need effectivity > 0 and safety >= 1, got {effectivity}, {settings.safety}")
        #: effectivity after the safety factor: estimate = measure / effectivity
        self.effectivity = float(effectivity) / float(settings.safety)
        self.problem = problem
        V = basis.V if isinstance(basis, ReducedBasis) else np.asarray(basis, float)
        if V.ndim != 2 or V.shape[0] != problem.n:
            raise ValueError(f"basis must have shape ({problem.n}, r), got {V.shape}")
        self.full_solver = full_solver or full_oracle(problem, fmin=settings.fmin, fmax=settings.fmax,
                                                      seed=settings.seed)
        self.observation_dofs = None if observation_dofs is None else np.asarray(observation_dofs, np.int64)
        self.records: list[RomRecord] = []
        self.weights = None
        if self.estimator == "scaled":
            if weights is None:
                try:
                    K = problem.matrices({}, remainder=None)[2]
                except (KeyError, ValueError, TypeError):
                    pts = basis.training_points if isinstance(basis, ReducedBasis) else ()
                    if not pts:
                        raise ValueError("the scaled estimator needs weights: the problem has no default "
                                         "parameters and the basis no training points") from None
                    K = problem.matrices(dict(pts[0]), remainder=None)[2]
                weights = jacobi_weights(K)
            weights = np.asarray(weights, float)
            if weights.shape != (problem.n,):
                raise ValueError(f"weights must have shape ({problem.n},), got {weights.shape}")
            self.weights = weights
        self._set_basis(V)
        train = basis.training_points if isinstance(basis, ReducedBasis) else ()
        self.training_floor = float("nan")
        indicator_tol = settings.indicator_tol
        if indicator_tol is None:
            if not train:
                raise ValueError("indicator_tol is needed when the basis carries no training points")
            self.indicator_tol = np.inf  # no fallback while the training floor itself is measured
            self.training_floor = max(self._floor_at(p, r) for p, r in zip(train, basis.training_results, strict=True))
            indicator_tol = settings.indicator_factor * self.training_floor
        self.indicator_tol = float(indicator_tol)
        min_modes = settings.min_modes
        if min_modes is None:
            counts = [int(np.sum((r.frequency_hz >= self.fmin) & (r.frequency_hz <= self.fmax)))
                      for r in basis.training_results] if isinstance(basis, ReducedBasis) else []
            min_modes = max(min(counts) - 1, 0) if counts else 0
        self.min_modes = int(min_modes)

    # the settings that are used as given
    @property
    def fmin(self) -> float:
        """Lower end of the band [Hz]."""
        return float(self.settings.fmin)

    @property
    def fmax(self) -> float:
        """Upper end of the band [Hz]."""
        return float(self.settings.fmax)

    @property
    def ftol(self) -> float:
        return self.settings.ftol

    @property
    def rtol_real(self) -> float:
        return self.settings.rtol_real

    @property
    def real_floor(self) -> float:
        return self.settings.real_floor

    @property
    def fallback(self) -> bool:
        return self.settings.fallback

    @property
    def enrich(self) -> bool:
        return self.settings.enrich

    @property
    def control(self) -> str:
        return self.settings.control

    @property
    def max_damping_ratio(self) -> float:
        return float(self.settings.max_damping_ratio)

    @property
    def estimator(self) -> str:
        return self.settings.estimator

    def _floor_at(self, params, reference: CEAResult) -> float:
        """Largest backward error of the ROM modes paired (within 1e-3 |lambda|) with a reference's."""
        rs = self.rom_solve(params)
        i, j = match_eigenvalues(reference.eigenvalues, rs.eigenvalues)
        ok = np.abs(rs.eigenvalues[j] - reference.eigenvalues[i]) <= 1e-3 * np.abs(reference.eigenvalues[i])
        return float(np.max(rs.backward_error[j[ok]], initial=0.0))

    def _set_basis(self, V):
        self.V = np.ascontiguousarray(V)
        self.V.setflags(write=False)
        self.projected = self.problem.project(self.V)
        self.forms = (residual_forms(self.problem, self.V, weights=self.weights) if self.residual == "reduced"
                      else None)

    def lift(self, rs: "RomSolve", dofs=None) -> np.ndarray:
        """Mode shapes :math:`Vq` of a :class:`RomSolve` on ``dofs`` (default all), shape (len(dofs), k)."""
        V = self.V if dofs is None else self.V[np.asarray(dofs, np.int64)]
        return real_times_complex(V, rs.coordinates)

    @property
    def basis_size(self) -> int:
        return int(self.V.shape[1])

    def rom_solve(self, params: Mapping[str, float]):
        """The ROM answer and its error control at ``params``, without fallback.

        Returns
        -------
        RomSolve
        """
        th = self.problem.theta(params)
        rem = self.problem.remainder(params) if self.problem.remainder is not None else None
        Mr, Cr, Kr = self.problem.reduced(self.projected, th, self.V, rem)
        lam_all, Q, W = reduced_eigentriplets(Mr, Cr, Kr)
        scale = max(1.0, float(np.max(np.abs(lam_all), initial=1.0)))
        keep = band_mask(lam_all, self.fmin, self.fmax, imag_tol=1e-10 * scale)
        # the search region of the full-space reference (oracle.cea.full): |zeta| <= max_damping_ratio
        keep &= np.abs(lam_all.real) <= self.max_damping_ratio * np.abs(lam_all)
        lam, Q, W = lam_all[keep], Q[:, keep], W[:, keep]
        order = np.argsort(lam.imag, kind="stable")
        lam, Q, W = lam[order], Q[:, order], W[:, order]
        obs = self.observation_dofs
        if self.forms is not None:
            eta, bound, xn, measure = reduced_errors(self.forms, self.problem, th, rem, lam, Q, W, Mr, Cr)
            Q = Q / np.where(xn > 0, xn, 1.0)[None, :]
            X = real_times_complex(self.V if obs is None else self.V[obs], Q)
        else:
            X, Y = real_times_complex(self.V, Q), real_times_complex(self.V, W)
            qep = as_qep(*self.problem.matrices(params, theta=th, remainder=rem))
            eta, bound = eigenpair_errors(qep, lam, X, Y)
            measure = (second_order_measure(qep, lam, X, Y, self.weights) if self.weights is not None
                       else np.full(lam.size, np.nan))
            xn = np.linalg.norm(X, axis=0)
            Q = Q / np.where(xn > 0, xn, 1.0)[None, :]
            X = X / np.where(xn > 0, xn, 1.0)[None, :]
            if obs is not None:
                X = X[obs]
        if X.size:  # deterministic phase: the largest-modulus lifted entry real and positive
            k = np.argmax(np.abs(X), axis=0)
            ph = X[k, np.arange(X.shape[1])]  # non-zero: x has unit norm and this is its largest entry
            u = np.abs(ph) / ph
            X, Q = X * u[None, :], Q * u[None, :]
        est = (measure if self.estimator == "scaled" else bound * eta) / self.effectivity
        real_tol = self.rtol_real * np.maximum(np.abs(lam.real), self.real_floor * np.abs(lam))
        if self.control == "indicator":
            accepted = (eta <= self.indicator_tol) & ((est <= real_tol) | (lam.real + est <= 0))
        else:
            ok_f = bound <= self.ftol * lam.imag
            accepted = ok_f & ((bound <= real_tol) | (lam.real + bound <= 0))
        return RomSolve(lam, Q, X, eta, bound, est, accepted, measure=measure if self.weights is not None else None)

    def rejection(self, rs: RomSolve) -> str:
        """Why a ROM solve is not accepted (``""`` when it is): rejected modes, or too few band modes."""
        lam, eta, accepted = rs.eigenvalues, rs.backward_error, rs.accepted
        n_bad = int(np.sum(~accepted))
        if n_bad:
            j = int(np.argmax(np.where(accepted, -np.inf, eta)))
            return (f"{n_bad} mode(s) rejected, e.g. {lam[j].imag / (2 * np.pi):.1f} Hz: backward error "
                    f"{eta[j]:.3g} (tolerance {self.indicator_tol:.3g}), error estimate {rs.estimate[j]:.3g} 1/s "
                    f"(Re = {lam[j].real:.3g} 1/s, real-part tolerance {self.rtol_real:g} x "
                    f"max(|Re|, {self.real_floor:g} |lambda|)), first-order bound {rs.bound[j]:.3g} 1/s")
        if lam.size < self.min_modes:
            return f"{lam.size} band mode(s) found, expected at least {self.min_modes}"
        return ""

    def solve(self, params: Mapping[str, float]) -> tuple[CEAResult, RomRecord]:
        """CEA at ``params`` by the ROM, or the full oracle when the error control rejects it.

        Returns
        -------
        result : CEAResult
            ``method="projection"`` (ROM; ``diagnostics["rom_error_bound"]``) or ``"full"``.
        record : RomRecord
            Also appended to :attr:`records`.
        """
        t0 = time.perf_counter()
        r_used = self.basis_size
        rs = self.rom_solve(params)
        lam, X, eta, accepted = rs.eigenvalues, rs.shapes, rs.backward_error, rs.accepted
        est = rs.bound
        t_rom = time.perf_counter() - t0
        rel = est / np.abs(lam) if lam.size else np.zeros(0)
        n_bad = int(np.sum(~accepted))
        n_added = 0
        obs = self.observation_dofs
        reason = self.rejection(rs) if self.fallback else ""
        if reason:
            full = self.full_solver(dict(params))
            if self.enrich and full.n_modes:
                if full.mode_shapes.shape[0] != self.problem.n:
                    raise ValueError("the full solver must return mode shapes on all DOFs for enrichment")
                M0 = self.problem.matrices(dict(params))[0]
                V = m_orthonormal_extend(self.V, full.mode_shapes, M0)
                n_added = V.shape[1] - self.basis_size
                if n_added:
                    self._set_basis(V)
            shapes = full.mode_shapes if obs is None else full.mode_shapes[obs]
            result = CEAResult(eigenvalues=full.eigenvalues, mode_shapes=shapes, residuals=full.residuals,
                               method=full.method, observation_dofs=obs,
                               diagnostics={**full.diagnostics, "rom_fell_back": True}, unstable_tol=full.unstable_tol)
        else:
            result = CEAResult(
                eigenvalues=lam, mode_shapes=X, residuals=eta, method="projection",
                observation_dofs=obs,
                diagnostics={"n_dof": self.problem.n, "fmin_hz": self.fmin, "fmax_hz": self.fmax,
                             "basis_size": r_used, "rom": True, "rom_fell_back": False,
                             "rom_error_bound": rs.bound.tolist(), "rom_error_estimate": rs.estimate.tolist(),
                             "rom_accepted": accepted.tolist(),
                             "t_solve_s": t_rom},
            )
        rec = RomRecord(index=len(self.records), fell_back=bool(reason), reason=reason, basis_size=r_used,
                        n_modes=result.n_modes, max_backward_error=float(np.max(eta, initial=0.0)),
                        max_rel_bound=float(np.max(rel, initial=0.0)), n_rejected=n_bad, n_added=n_added,
                        t_rom_s=t_rom, t_total_s=time.perf_counter() - t0)
        self.records.append(rec)
        return result, rec
