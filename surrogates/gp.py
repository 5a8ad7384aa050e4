"""Gaussian-process regression with an anisotropic Matérn kernel and a noise term (scikit-learn).

For each output column, on inputs scaled to the training box :math:`[0, 1]^d` and outputs
standardised to zero mean and unit variance,

.. math::

    k(x, x') = s^2\\, \\kappa_\\nu(r) + \\tau^2 \\delta_{xx'}, \\qquad
    r^2 = \\sum_j (x_j - x'_j)^2 / \\ell_j^2, \\qquad
    \\kappa_{5/2}(r) = (1 + \\sqrt5 r + \\tfrac53 r^2)\\, e^{-\\sqrt5 r},

with :math:`\\kappa_{3/2}(r) = (1 + \\sqrt3 r) e^{-\\sqrt3 r}`; every output has its own
:math:`(\\ell, s^2, \\tau^2)`, fitted by maximum marginal likelihood (scikit-learn's L-BFGS-B with
restarts). Predictions are of the latent function: ``return_std`` and :meth:`GPRegressor.predict_draws`
exclude the noise :math:`\\tau^2`, which is the right spread for a surrogate of a deterministic
oracle. :class:`surrogates.gp_torch.BatchedGPRegressor` fits the same model to all outputs at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg
from sklearn.base import BaseEstimator, RegressorMixin

from surrogates.draws import gaussian_draws
from surrogates.scaling import BoxScaling

__all__ = ["GPHyperparameters", "GPRegressor", "JITTER", "matern"]

#: Added to the covariance diagonal of the training points (scikit-learn's ``alpha`` default).
JITTER = 1e-10

# Elements of one (rows, n_train) cross-covariance block evaluated at once in predict.
_CHUNK_ELEMENTS = 2**22


@dataclass(frozen=True)
class GPHyperparameters:
    """Kernel hyperparameters of ``m`` outputs (scaled inputs, standardised outputs).

    Attributes
    ----------
    length_scale : ndarray, shape (m, d)
        :math:`\\ell` per output and input, in units of the training box.
    signal_variance : ndarray, shape (m,)
        :math:`s^2`.
    noise_variance : ndarray, shape (m,)
        :math:`\\tau^2`.
    """

    length_scale: np.ndarray
    signal_variance: np.ndarray
    noise_variance: np.ndarray

    def __post_init__(self):
        ls = np.atleast_2d(np.asarray(self.length_scale, dtype=float))
        s2 = np.atleast_1d(np.asarray(self.signal_variance, dtype=float))
        t2 = np.atleast_1d(np.asarray(self.noise_variance, dtype=float))
        if not (ls.shape[0] == s2.shape[0] == t2.shape[0]) or s2.ndim != 1 or t2.ndim != 1:
            raise ValueError(
                f"shapes disagree: length_scale {ls.shape}, signal_variance {s2.shape}, noise_variance {t2.shape}"
            )
        if np.any(ls <= 0) or np.any(s2 <= 0) or np.any(t2 < 0):
            raise ValueError("length scales and signal variances must be > 0, noise variances >= 0")
        object.__setattr__(self, "length_scale", ls)
        object.__setattr__(self, "signal_variance", s2)
        object.__setattr__(self, "noise_variance", t2)

    @property
    def m(self) -> int:
        """Number of outputs."""
        return self.signal_variance.shape[0]


def matern(X1, X2, length_scale, nu: float = 2.5) -> np.ndarray:
    """Unit-variance Matérn correlation :math:`\\kappa_\\nu(r)` between rows of X1 (n1, d) and X2 (n2, d)."""
    ls = np.asarray(length_scale, dtype=float)
    A, B = np.asarray(X1, dtype=float) / ls, np.asarray(X2, dtype=float) / ls
    r2 = np.sum(A * A, 1)[:, None] + np.sum(B * B, 1)[None, :] - 2.0 * A @ B.T
    r = np.sqrt(np.maximum(r2, 0.0))
    if nu == 2.5:
        return (1.0 + np.sqrt(5.0) * r + 5.0 / 3.0 * r * r) * np.exp(-np.sqrt(5.0) * r)
    if nu == 1.5:
        return (1.0 + np.sqrt(3.0) * r) * np.exp(-np.sqrt(3.0) * r)
    raise ValueError(f"nu must be 1.5 or 2.5, got {nu}")


class GPRegressor(BoxScaling, RegressorMixin, BaseEstimator):
    """Independent scikit-learn GPs (Matérn ARD + white noise), one per output column.

    Parameters
    ----------
    nu : {1.5, 2.5}
        Matérn smoothness.
    length_scale_bounds, signal_variance_bounds, noise_variance_bounds : (float, float)
        Optimisation bounds (scaled units).
    noise_variance : float
        Initial noise variance.
    n_restarts_optimizer : int
        Extra random starts of the likelihood optimiser.
    random_state : int, Generator or None

    Attributes
    ----------
    estimators_ : list of sklearn GaussianProcessRegressor, length m
    hyperparameters_ : GPHyperparameters
    log_marginal_likelihood_ : ndarray, shape (m,)
        At the optimum, for the standardised outputs.
    """

    def __init__(self, *, nu=2.5, length_scale_bounds=(1e-2, 1e2), signal_variance_bounds=(1e-3, 1e3),
                 noise_variance=1e-4, noise_variance_bounds=(1e-10, 1e-1), n_restarts_optimizer=2,
                 random_state=None):
        self.nu = nu
        self.length_scale_bounds = length_scale_bounds
        self.signal_variance_bounds = signal_variance_bounds
        self.noise_variance = noise_variance
        self.noise_variance_bounds = noise_variance_bounds
        self.n_restarts_optimizer = n_restarts_optimizer
        self.random_state = random_state

    def fit(self, X, y):
        """Fit one GP per column of ``y`` (shape (n,) or (n, m)) at ``X`` (shape (n, d))."""
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

        Xs, Ys = self._fit_scaling(X, y)
        d = Xs.shape[1]
        seeds = np.random.default_rng(self.random_state).integers(0, 2**31 - 1, Ys.shape[1])
        self.estimators_ = []
        for j in range(Ys.shape[1]):
            kernel = ConstantKernel(1.0, self.signal_variance_bounds) * Matern(
                np.full(d, 0.5), self.length_scale_bounds, nu=self.nu
            ) + WhiteKernel(self.noise_variance, self.noise_variance_bounds)
            gpr = GaussianProcessRegressor(kernel, alpha=JITTER, normalize_y=False,
                                           n_restarts_optimizer=self.n_restarts_optimizer,
                                           random_state=int(seeds[j]))
            self.estimators_.append(gpr.fit(Xs, Ys[:, j]))
        k = [e.kernel_ for e in self.estimators_]
        self.hyperparameters_ = GPHyperparameters(
            length_scale=np.array([np.broadcast_to(kk.k1.k2.length_scale, (d,)) for kk in k]),
            signal_variance=np.array([kk.k1.k1.constant_value for kk in k]),
            noise_variance=np.array([kk.k2.noise_level for kk in k]),
        )
        self.log_marginal_likelihood_ = np.array([e.log_marginal_likelihood_value_ for e in self.estimators_])
        return self

    def _latent(self, j, Xs, full_cov=False, mean_only=False):
        e = self.estimators_[j]
        k1 = e.kernel_.k1
        Ks = k1(Xs, e.X_train_)
        mean = Ks @ e.alpha_
        if mean_only:
            return mean, None
        V = linalg.solve_triangular(e.L_, Ks.T, lower=True)
        if full_cov:
            return mean, k1(Xs) - V.T @ V
        return mean, np.maximum(k1.diag(Xs) - np.sum(V * V, axis=0), 0.0)

    def predict(self, X, return_std=False, return_cov=False):
        """Posterior mean, shape (n,) or (n, m); optionally the latent std (same shape) or covariance
        (shape (n, n) or (m, n, n))."""
        Xs = self._scale_x(X)
        m = len(self.estimators_)
        if return_cov:
            parts = [self._latent(j, Xs, full_cov=True) for j in range(m)]
            mean = np.column_stack([p[0] for p in parts]) * self.y_scale_ + self.y_mean_
            cov = np.stack([p[1] for p in parts]) * (self.y_scale_**2)[:, None, None]
            return self._out(mean), (cov[0] if self._y_1d else cov)
        q = Xs.shape[0]
        chunk = max(1, _CHUNK_ELEMENTS // self.estimators_[0].X_train_.shape[0])
        mean = np.empty((q, m))
        var = np.empty((q, m)) if return_std else None
        for s in range(0, q, chunk):
            for j in range(m):
                mu, v = self._latent(j, Xs[s:s + chunk], mean_only=not return_std)
                mean[s:s + chunk, j] = mu
                if return_std:
                    var[s:s + chunk, j] = v
        mean = mean * self.y_scale_ + self.y_mean_
        if return_std:
            return self._out(mean), self._out(np.sqrt(var) * self.y_scale_)
        return self._out(mean)

    def loo_residuals(self) -> np.ndarray:
        """Leave-one-out residuals :math:`y_i - \\hat y_{-i}(x_i)` at the training points, shape (n,) or (n, m).

        Analytic for fixed hyperparameters (Rasmussen & Williams 2006, eq. 5.12):
        :math:`r_i = [K^{-1} y]_i / [K^{-1}]_{ii}` with :math:`K` the training covariance including
        the noise term, in the units of ``y``.
        """
        cols = []
        for e in self.estimators_:
            Kinv = linalg.cho_solve((e.L_, True), np.eye(e.L_.shape[0]))
            cols.append(np.ravel(e.alpha_) / np.diag(Kinv))
        return self._out(np.column_stack(cols) * self.y_scale_)

    def predict_draws(self, X, n_draws=100, seed=None) -> np.ndarray:
        """Joint posterior draws of the latent function, shape (n_draws, n, m)."""
        Xs = self._scale_x(X)
        rng = np.random.default_rng(seed)
        out = np.empty((int(n_draws), Xs.shape[0], len(self.estimators_)))
        for j in range(len(self.estimators_)):
            mean, cov = self._latent(j, Xs, full_cov=True)
            out[:, :, j] = gaussian_draws(mean, cov, int(n_draws), rng) * self.y_scale_[j] + self.y_mean_[j]
        return out
