"""A calibration model from a design of experiments: one sparse PCE per labelled mode.

Parameters that remesh the model (geometry) cannot enter a calibration as matrix modifications;
each point is a new FE model and one eigensolve, far too dear for the hundreds of evaluations a fit
with leave-modes-out folds asks for. Here the oracle is run once per point of a design over the
parameters' boxes, and the frequency of every *target* mode (a label and its rank among the modes of
that label, by frequency: the mode :func:`~uqbrake.calibration.pairing.pair_by_label` would pair)
becomes a sparse polynomial chaos expansion of :math:`\\log f` (:class:`surrogates.pce.PCERegressor`,
Legendre germ of the parameters' optimiser coordinates, uniform over the box). A point where the
target's label is missing (the mode moved past the frequency cut or changed its label) is left out
of that target's training set only.

The model answers like any calibration model (:mod:`uqbrake.calibration.model`): ``parameters``,
no candidates, ``__call__(theta)`` with the predicted target frequencies and their labels. Its own
error is stated: :attr:`SurrogateCalibrationModel.rel_error` is each target's leave-one-out RMS
error of :math:`\\log f` (about the relative frequency error), which a calibration should add to
the measurement noise (:meth:`SurrogateCalibrationModel.noise_with_surrogate`); total Sobol indices
(:meth:`SurrogateCalibrationModel.sobol_total`) say which parameters decide which mode.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import scipy.stats

from surrogates.pce import PCERegressor
from surrogates.sobol import sobol_from_coefficients
from uqbrake.calibration.model import ModalPrediction, full_theta, to_unit

__all__ = ["SurrogateCalibrationModel", "target_frequencies", "follow_target"]


def target_frequencies(labels: Sequence[str], freq_hz: Sequence[float], targets: Sequence[tuple]) -> np.ndarray:
    """Frequency of each target ``(label, rank)`` among one run's modes, nan where absent, shape (n_targets,).

    Parameters
    ----------
    labels : sequence of str
        Every mode's label (``"(m,n)"`` for rotor modes).
    freq_hz : sequence of float [Hz]
    targets : sequence of (str, int)
        Label and 0-based rank within that label, by frequency.
    """
    f = np.asarray(freq_hz, float)
    order = np.argsort(f, kind="stable")
    by_label: dict = {}
    for j in order:
        by_label.setdefault(str(labels[j]).replace(" ", ""), []).append(f[j])
    out = np.full(len(targets), np.nan)
    for k, (label, rank) in enumerate(targets):
        got = by_label.get(str(label).replace(" ", ""), [])
        if rank < len(got):
            out[k] = got[rank]
    return out


def follow_target(U, candidates, anchor: int, anchor_freq: float, *, max_rel_gap: float = 0.1,
                  n_iter: int = 20) -> np.ndarray:
    """One mode's frequency at every design point, followed through the parameter space by continuity.

    In an assembled brake a rotor label can belong to one, two or three modes at a point (the pads
    split a doublet and mix with its members), so "the k-th mode of the label" jumps between
    branches across a design. Here the branch is the one through ``anchor_freq`` at point
    ``anchor`` (the nominal pairing): at every point the candidate nearest (in log f) to a linear
    regression of log f on the parameters is taken, the regression refitted, and so on until the
    choice stops changing; a point whose nearest candidate is further than ``max_rel_gap`` from the
    regression is left out (nan).

    Parameters
    ----------
    U : array_like, shape (n, d)
        Design points in optimiser coordinates.
    candidates : sequence of array_like, length n
        Frequencies [Hz] of the modes carrying the label at each point (may be empty).
    anchor : int
        Point whose mode is fixed.
    anchor_freq : float [Hz]
        The fixed mode's frequency (one of ``candidates[anchor]``).
    max_rel_gap : float
    n_iter : int

    Returns
    -------
    ndarray, shape (n,) [Hz]
        The followed frequency, nan where none.
    """
    U = np.asarray(U, float)
    n = U.shape[0]
    cands = [np.log(np.asarray(c, float)) for c in candidates]
    if len(cands) != n:
        raise ValueError(f"{len(cands)} candidate lists for {n} design points")
    y0 = np.log(float(anchor_freq))
    X = np.column_stack([np.ones(n), U])
    y = np.array([c[np.argmin(np.abs(c - y0))] if c.size else np.nan for c in cands])
    for _ in range(n_iter):
        y[anchor] = y0
        ok = np.isfinite(y)
        beta = np.linalg.lstsq(X[ok], y[ok], rcond=None)[0]
        pred = X @ beta
        new = np.array([c[np.argmin(np.abs(c - pred[i]))] if c.size else np.nan for i, c in enumerate(cands)])
        new[np.abs(new - pred) > np.log1p(max_rel_gap)] = np.nan
        new[anchor] = y0
        if np.array_equal(np.isnan(new), np.isnan(y)) and np.allclose(np.nan_to_num(new), np.nan_to_num(y)):
            break
        y = new
    return np.exp(y)


class SurrogateCalibrationModel:
    """Calibration model on PCE surrogates of the target modes' frequencies (module docstring).

    Parameters
    ----------
    parameters : sequence of Parameter
        The declared parameters the design spans (its points must lie in their boxes).
    thetas : sequence of mapping
        The design's points, ``{name: value}`` in the parameters' units (all names present).
    frequencies : array_like, shape (n_points, n_targets) [Hz]
        Each target's frequency at each point, nan where absent (:func:`target_frequencies`).
    targets : sequence of (str, int)
        ``(label, rank)`` of each column.
    max_degree : int
        Largest total degree of the expansions.
    min_points : int
        A target with fewer training points is refused.

    Attributes
    ----------
    rel_error : ndarray, shape (n_targets,)
        Leave-one-out RMS error of each target's ``log f`` (about its relative frequency error).
    q2 : ndarray, shape (n_targets,)
        Leave-one-out coefficient of determination of each target.
    n_train : ndarray of int, shape (n_targets,)
    """

    candidates: tuple = ()

    def __init__(self, parameters, thetas, frequencies, targets, *, max_degree: int = 3, min_points: int = 10):
        self.parameters = tuple(parameters)
        self.targets = tuple((str(label), int(rank)) for label, rank in targets)
        F = np.asarray(frequencies, float)
        if F.ndim != 2 or F.shape != (len(thetas), len(self.targets)):
            raise ValueError(f"frequencies must have shape ({len(thetas)}, {len(self.targets)}) "
                             f"(points, targets), got {F.shape}")
        U = np.array([[self._unit(p, th, i) for p in self.parameters] for i, th in enumerate(thetas)])
        self._lo = np.array([to_unit(p, p.lower) for p in self.parameters])
        self._hi = np.array([to_unit(p, p.upper) for p in self.parameters])
        marginals = [scipy.stats.uniform(lo, hi - lo) for lo, hi in zip(self._lo, self._hi, strict=True)]
        self._pce, rel, q2, n_train = [], [], [], []
        for k, target in enumerate(self.targets):
            ok = np.isfinite(F[:, k]) & (F[:, k] > 0)
            if ok.sum() < min_points:
                raise ValueError(f"target {target[0]} (rank {target[1]}) is present at {int(ok.sum())} design "
                                 f"points, expected at least {min_points}")
            y = np.log(F[ok, k])
            pce = PCERegressor(marginals, max_degree=max_degree, min_degree=1, solver="lar", n_bootstrap=0)
            pce.fit(U[ok], y)
            self._pce.append(pce)
            rel.append(float(np.sqrt(max(pce.loo_error_[0], 0.0) * np.var(y))))
            q2.append(float(pce.q2_[0]))
            n_train.append(int(ok.sum()))
        self.rel_error = np.array(rel)
        self.q2 = np.array(q2)
        self.n_train = np.array(n_train)
        self._names = [p.name for p in self.parameters]

    @staticmethod
    def _unit(p, theta: Mapping[str, float], i: int) -> float:
        if p.name not in theta:
            raise KeyError(f"design point {i} has no value of {p.name!r}")
        v = float(theta[p.name])
        if not p.lower - 1e-12 * abs(p.lower) <= v <= p.upper + 1e-12 * abs(p.upper):
            raise ValueError(f"design point {i}: {p.name} = {v:.6g} lies outside [{p.lower:.6g}, {p.upper:.6g}]")
        return to_unit(p, v)

    def _u(self, theta: Mapping[str, float] | None) -> np.ndarray:
        t = full_theta(self, theta)
        return np.array([to_unit(p, t[p.name]) for p in self.parameters])

    def log_frequencies(self, theta: Mapping[str, float] | None = None) -> np.ndarray:
        """Predicted ``log f`` of every target at ``theta`` (others nominal), shape (n_targets,)."""
        return self._log_f_at(self._u(theta)[None])[0]

    def _log_f_at(self, U: np.ndarray) -> np.ndarray:
        """``log f`` of every target at the rows of ``U`` (optimiser coordinates), shape (n_rows, n_targets)."""
        U = np.clip(U, self._lo, self._hi)
        return np.column_stack([p.predict(U) for p in self._pce])

    def frequency_sensitivities(self, theta: Mapping[str, float], names) -> np.ndarray:
        """``d f / d theta`` [Hz per unit of each parameter], shape (n_targets, len(names)), rows in the
        frequency order of ``self(theta)``: the expansions' derivatives by central differences in the
        optimiser coordinates (a polynomial: exact to round-off), one batched evaluation. A parameter
        on (or within a step of) a bound of its box gets the one-sided three-point difference from
        inside the box, second order like the central one (the expansions are evaluated on the box
        only, so a central step across the bound would see a constant and halve the derivative)."""
        from uqbrake.calibration.model import dtheta_du

        t = full_theta(self, theta)
        u0 = self._u(t)
        specs = {p.name: p for p in self.parameters}
        pos = [self._names.index(n) if n in specs else -1 for n in names]
        h = 1e-5
        rows, stencils = [u0], []
        for k in pos:
            if k < 0:
                stencils.append(None)
                continue
            if u0[k] + h > self._hi[k]:
                steps, weights = (-1.0, -2.0), (-4.0 / 2.0, 1.0 / 2.0)  # (3 f0 - 4 f-1 + f-2) / 2h
                w0 = 3.0 / 2.0
            elif u0[k] - h < self._lo[k]:
                steps, weights = (1.0, 2.0), (4.0 / 2.0, -1.0 / 2.0)  # (-3 f0 + 4 f1 - f2) / 2h
                w0 = -3.0 / 2.0
            else:
                steps, weights, w0 = (1.0, -1.0), (0.5, -0.5), 0.0
            first = len(rows)
            for sgn in steps:
                u = u0.copy()
                u[k] += sgn * h
                rows.append(u)
            stencils.append((first, weights, w0))
        L = self._log_f_at(np.array(rows))
        f0 = np.exp(L[0])
        out = np.zeros((f0.size, len(names)))
        for j, (name, st) in enumerate(zip(names, stencils, strict=True)):
            if st is None:
                continue  # not a parameter of the surrogate: no influence
            first, weights, w0 = st
            dlogf_du = (w0 * L[0] + weights[0] * L[first] + weights[1] * L[first + 1]) / h
            out[:, j] = f0 * dlogf_du / dtheta_du(specs[name], t[name])
        return out[np.argsort(f0, kind="stable")]

    def __call__(self, theta: Mapping[str, float] | None = None) -> ModalPrediction:
        f = np.exp(self.log_frequencies(theta))
        order = np.argsort(f, kind="stable")
        return ModalPrediction(f[order], tuple(self.targets[k][0] for k in order))

    def noise_with_surrogate(self, freq_hz, sigma_hz, labels) -> np.ndarray:
        """Measurement noise with each paired target's surrogate error added in quadrature [Hz].

        Parameters
        ----------
        freq_hz, sigma_hz : array_like, shape (n,) [Hz]
            Measured frequencies and their stated noise.
        labels : sequence of str, length n
            Measured labels; the k-th measured mode of a label takes the surrogate error of the target
            of rank k (none where there is no such target).
        """
        f, s = np.asarray(freq_hz, float), np.asarray(sigma_hz, float)
        err = {t: e for t, e in zip(self.targets, self.rel_error, strict=True)}
        seen: dict = {}
        out = s.copy()
        for i in np.argsort(f, kind="stable"):
            lab = str(labels[i]).replace(" ", "")
            rank = seen.get(lab, 0)
            seen[lab] = rank + 1
            e = err.get((lab, rank))
            if e is not None:
                out[i] = float(np.hypot(s[i], e * f[i]))
        return out

    def sobol_total(self) -> np.ndarray:
        """Total Sobol index of every parameter for every target's ``log f`` (uniform over the boxes),
        shape (n_params, n_targets)."""
        cols = [sobol_from_coefficients(p.coef_[:, 0], p.multi_indices_)[1][:, 0] for p in self._pce]
        return np.column_stack(cols)
