"""Weighted least squares calibration of model parameters against measured frequencies.

The objective is the chi-square of the paired frequencies,

.. math::

    \\chi^2(\\theta) = \\sum_i \\left(\\frac{f_i(\\theta) - \\tilde f_i}{\\sigma_i}\\right)^2,

with :math:`\\sigma_i` the stated measurement noise. Parameters live in optimiser coordinates
``u`` (log or scaled linear, :func:`uqbrake.calibration.model.to_unit`) with box bounds. Two
solvers: ``"trf"`` (``scipy.optimize.least_squares``) and ``"gauss-newton"``, the regularised
Gauss-Newton iteration of the sensitivity method (Mottershead, Link & Friswell 2011,
doi:10.1016/j.ymssp.2010.10.012) minimising :math:`\\chi^2 + \\mu\\,\\lVert u - u_0\\rVert^2`.
The parameter covariance is the linearised :math:`(J^T W J)^{-1}` at the optimum, in parameter units.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
import scipy.optimize
import scipy.stats

from uqbrake.calibration.measured import MeasuredModes
from uqbrake.calibration.model import (
    dtheta_du, from_unit, full_theta, parameter_specs, to_unit,
)
from uqbrake.calibration.pairing import Pairing, ShapeMap, pair_modes

__all__ = ["CalibrationProblem", "FitResult", "fit", "chi2_pvalue"]


def chi2_pvalue(chi2: float, dof: int) -> float:
    """Upper-tail probability of ``chi2`` with ``dof`` degrees of freedom (nan if ``dof < 1``)."""
    return float(scipy.stats.chi2.sf(chi2, dof)) if dof >= 1 else float("nan")


@dataclass(frozen=True)
class CalibrationProblem:
    """A model, measured modes with stated noise, and how to pair them.

    Parameters
    ----------
    model : CalibrationModel
    measured : MeasuredModes
        Must carry ``sigma_hz`` (use :meth:`MeasuredModes.with_sigma`).
    smap : ShapeMap, optional
        Point map for MAC pairing; label pairing without it.
    min_mac : float
    max_rel_gap : float, optional
        Pairs further apart than this relative frequency gap at the nominal parameters are left
        unpaired (reported in ``reference_pairing.unpaired_measured``).
    """

    model: object
    measured: MeasuredModes
    smap: ShapeMap | None = None
    min_mac: float = 0.5
    max_rel_gap: float | None = None
    _reference: Pairing = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.measured.sigma_hz is None:
            raise ValueError("measured modes need sigma_hz (stated noise); use measured.with_sigma(rel=...)")
        ref = pair_modes(self.model(full_theta(self.model)), self.measured, smap=self.smap, min_mac=self.min_mac,
                         max_rel_gap=self.max_rel_gap)
        if ref.n_pairs == 0:
            raise ValueError(f"no measured mode pairs with a model mode; unpaired: {ref.unpaired_measured}")
        object.__setattr__(self, "_reference", ref)

    @property
    def reference_pairing(self) -> Pairing:
        """Pairing at the nominal parameters: fixes which measured modes enter the fit."""
        return self._reference

    def paired(self, theta: Mapping[str, float]):
        """(prediction, model index per reference-paired measured mode, pairing now)."""
        pred = self.model(full_theta(self.model, theta))
        now = pair_modes(pred, self.measured, smap=self.smap, min_mac=self.min_mac)
        where = dict(zip(now.measured.tolist(), now.model.tolist()))
        ref = self._reference
        idx = np.array([where.get(int(i), int(j)) for i, j in zip(ref.measured, ref.model)])
        idx = np.clip(idx, 0, pred.freq_hz.size - 1)
        return pred, idx, now


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit`.

    Attributes
    ----------
    names : tuple of str
        Fitted parameters.
    theta : dict
        All parameters at the optimum (fixed ones at their given values).
    std : dict
        Linearised standard deviation of each fitted parameter, in its unit.
    covariance : ndarray, shape (p, p)
        In parameter units, order of ``names``.
    measured_index : ndarray of int, shape (n,)
        Measured modes in the fit.
    freq_model_hz, freq_measured_hz, sigma_hz : ndarray, shape (n_all,)
        For every reference-paired measured mode (fitted and held-out).
    chi2 : float
        Over the fitted modes.
    dof : int
    p_value : float
    n_evaluations : int
    success : bool
    message : str
    method : str
    mac : ndarray, optional
        MAC of each reference pair at the optimum (MAC pairing only).
    """

    names: tuple
    theta: dict
    std: dict
    covariance: np.ndarray
    measured_index: np.ndarray
    all_measured_index: np.ndarray
    freq_model_hz: np.ndarray
    freq_measured_hz: np.ndarray
    sigma_hz: np.ndarray
    chi2: float
    dof: int
    p_value: float
    n_evaluations: int
    success: bool
    message: str
    method: str
    mac: np.ndarray | None = None

    @property
    def error_hz(self) -> np.ndarray:
        """Model minus measured [Hz], every reference-paired mode."""
        return self.freq_model_hz - self.freq_measured_hz

    @property
    def error_pct(self) -> np.ndarray:
        return 100.0 * self.error_hz / self.freq_measured_hz

    def interval(self, name: str, z: float = 1.959964) -> tuple[float, float]:
        """Linearised interval ``value -/+ z std`` (95 % by default)."""
        v, s = self.theta[name], self.std[name]
        return v - z * s, v + z * s


def _residual_builder(problem: CalibrationProblem, names, specs, base, rows):
    ref = problem.reference_pairing
    f_meas = problem.measured.freq_hz[ref.measured]
    sig = problem.measured.sigma_hz[ref.measured]
    counter = {"n": 0}

    def theta_of(u):
        t = dict(base)
        for k, name in enumerate(names):
            t[name] = from_unit(specs[name], float(u[k]))
        return t

    def resid(u):
        counter["n"] += 1
        pred, idx, _ = problem.paired(theta_of(u))
        return ((pred.freq_hz[idx] - f_meas) / sig)[rows]

    def jac(u):
        t = theta_of(u)
        scale = np.array([dtheta_du(specs[n], t[n]) for n in names])
        sens = getattr(problem.model, "frequency_sensitivities", None)
        if sens is not None:
            pred, idx, _ = problem.paired(t)
            S = np.asarray(sens(t, names))[idx]
            return (S * scale[None, :] / sig[:, None])[rows]
        # central differences in u, with the pairing of the base point
        cols = []
        _, idx, _ = problem.paired(t)
        for k in range(len(names)):
            h = 1e-6
            up, dn = u.copy(), u.copy()
            up[k] += h
            dn[k] -= h
            fu = problem.model(full_theta(problem.model, theta_of(up))).freq_hz[idx]
            fd = problem.model(full_theta(problem.model, theta_of(dn))).freq_hz[idx]
            cols.append((fu - fd) / (2 * h) / sig)
        return np.column_stack(cols)[rows]

    return resid, jac, theta_of, counter


def fit(problem: CalibrationProblem, names: Sequence[str], *, theta0: Mapping[str, float] | None = None,
        modes: Sequence[int] | None = None, method: str = "trf", regularisation: float = 0.0,
        max_iter: int = 50) -> FitResult:
    """Fit parameters ``names`` by weighted least squares.

    Parameters
    ----------
    problem : CalibrationProblem
    names : sequence of str
        Parameters (declared or candidate) to fit; the others stay at ``theta0`` (default nominal/off).
    theta0 : dict, optional
        Start (and, for ``"gauss-newton"``, prior) values.
    modes : sequence of int, optional
        Positions in ``problem.reference_pairing.measured`` to fit (default all); the others are
        predicted only (held out).
    method : {"trf", "gauss-newton"}
    regularisation : float
        Tikhonov weight :math:`\\mu` on ``||u - u0||^2`` (``"gauss-newton"`` only).
    max_iter : int

    Returns
    -------
    FitResult
    """
    if method not in ("trf", "gauss-newton"):
        raise ValueError(f"method must be 'trf' or 'gauss-newton', got {method!r}")
    if regularisation < 0:
        raise ValueError(f"regularisation must be >= 0, got {regularisation}")
    specs = parameter_specs(problem.model)
    unknown = [n for n in names if n not in specs]
    if unknown:
        raise KeyError(f"unknown parameters {unknown}; known: {sorted(specs)}")
    names = tuple(names)
    base = full_theta(problem.model, theta0)
    ref = problem.reference_pairing
    rows = np.arange(ref.n_pairs) if modes is None else np.asarray(modes, int)
    if rows.size < 1:
        raise ValueError("no modes to fit")
    resid, jac, theta_of, counter = _residual_builder(problem, names, specs, base, rows)
    u0 = np.array([to_unit(specs[n], base[n]) for n in names])
    lo = np.array([to_unit(specs[n], specs[n].lower) for n in names])
    hi = np.array([to_unit(specs[n], specs[n].upper) for n in names])
    u0 = np.clip(u0, lo, hi)
    if not names:
        u, success, message = u0, True, "nothing to fit"
    elif method == "trf":
        sol = scipy.optimize.least_squares(resid, u0, jac=jac, bounds=(lo, hi), method="trf",
                                           x_scale=1.0, ftol=1e-10, xtol=1e-10, gtol=1e-10, max_nfev=max_iter * 4)
        u, success, message = sol.x, bool(sol.success), str(sol.message)
    else:
        u, success, message = _gauss_newton(resid, jac, u0, lo, hi, regularisation, max_iter)
    theta = theta_of(u)
    pred, idx, now = problem.paired(theta)
    f_meas = problem.measured.freq_hz[ref.measured]
    sig = problem.measured.sigma_hz[ref.measured]
    r = ((pred.freq_hz[idx] - f_meas) / sig)[rows]
    chi2 = float(r @ r)
    p = len(names)
    if p:
        J = jac(u)
        A = J.T @ J + (regularisation * np.eye(p) if method == "gauss-newton" else 0.0)
        cov_u = np.linalg.pinv(A)
        d = np.array([dtheta_du(specs[n], theta[n]) for n in names])
        cov = cov_u * np.outer(d, d)
    else:
        cov = np.zeros((0, 0))
    std = {n: float(np.sqrt(max(cov[k, k], 0.0))) for k, n in enumerate(names)}
    mac = None
    if now.mac is not None:
        where = dict(zip(now.measured.tolist(), now.mac.tolist()))
        mac = np.array([where.get(int(i), np.nan) for i in ref.measured])
    dof = rows.size - p
    return FitResult(
        names=names, theta=theta, std=std, covariance=cov, measured_index=ref.measured[rows],
        all_measured_index=ref.measured.copy(), freq_model_hz=pred.freq_hz[idx], freq_measured_hz=f_meas,
        sigma_hz=sig, chi2=chi2, dof=dof, p_value=chi2_pvalue(chi2, dof), n_evaluations=counter["n"],
        success=success, message=message, method=method, mac=mac,
    )


def _gauss_newton(resid, jac, u0, lo, hi, mu, max_iter):
    """Regularised Gauss-Newton with an active set on the bounds and step halving.

    A parameter sitting on a bound whose step would leave the box is held there for that
    iteration (the step is recomputed for the others), so that a bound does not stall the descent.
    """
    u = u0.copy()
    sq = np.sqrt(mu)
    p = u.size

    def obj(v):
        r = resid(v)
        return float(r @ r + mu * (v - u0) @ (v - u0))

    f = obj(u)
    for it in range(max_iter):
        r, J = resid(u), jac(u)
        A = np.vstack([J, sq * np.eye(p)]) if mu > 0 else J
        b = np.concatenate([r, sq * (u - u0)]) if mu > 0 else r
        free = np.ones(p, bool)
        step = np.zeros(p)
        for _ in range(p + 1):
            step[:] = 0.0
            if free.any():
                step[free] = -np.linalg.lstsq(A[:, free], b, rcond=None)[0]
            out = free & (((u <= lo) & (step < 0)) | ((u >= hi) & (step > 0)))
            if not out.any():
                break
            free &= ~out
        t = 1.0
        while t > 1e-6:
            cand = np.clip(u + t * step, lo, hi)
            fc = obj(cand)
            if fc <= f:
                break
            t *= 0.5
        else:
            return u, True, f"no descent after step halving at iteration {it}"
        done = abs(f - fc) <= 1e-12 * max(f, 1.0) or np.max(np.abs(cand - u)) < 1e-10
        u, f = cand, fc
        if done:
            return u, True, f"converged in {it + 1} iterations"
    return u, False, f"max_iter={max_iter} reached"
