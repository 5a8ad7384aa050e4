"""Surrogate of a coupling pair through its smooth invariants (remedy for the square-root kink).

Where two modes couple, each real part behaves like :math:`\\sqrt{\\mu - \\mu_c}` at onset: a kink
that polynomials and stationary GPs resolve poorly. The pair's eigenvalues
:math:`\\lambda_1, \\lambda_2` (positive-frequency halves) are the roots of

.. math:: \\lambda^2 - t\\lambda + d = 0, \\qquad t = \\lambda_1 + \\lambda_2, \\quad d = \\lambda_1\\lambda_2,

the characteristic polynomial of the pair's 2x2 reduced block; ``t`` and ``d`` are symmetric
functions of the pair and stay smooth through the coalescence, the kink only enters through the
square root of the discriminant :math:`t^2 - 4d`. For Hoffmann's undamped model,
:math:`t^2 = s_1 + s_2 - 2\\sqrt{s_1 s_2}` and :math:`d = -\\sqrt{s_1 s_2}` in terms of the
roots :math:`s = \\lambda^2` of the quartic, both analytic across the onset.

:class:`PairInvariantSurrogate` fits any regressor (PCE or GP, cloned) to the four real numbers
``(Re t, Im t, Re d, Im d)`` and recovers :math:`\\max \\operatorname{Re}\\lambda` of the roots.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, clone

__all__ = ["pair_invariants", "pair_roots", "PairInvariantSurrogate"]


def pair_invariants(pair) -> np.ndarray:
    """``(Re t, Im t, Re d, Im d)`` of eigenvalue pairs.

    Parameters
    ----------
    pair : array_like of complex, shape (n, 2) [rad/s]

    Returns
    -------
    ndarray of float, shape (n, 4)
    """
    lam = np.asarray(pair, dtype=complex)
    if lam.ndim != 2 or lam.shape[1] != 2:
        raise ValueError(f"eigenvalue pairs must have shape (n, 2), got {lam.shape}")
    t = lam[:, 0] + lam[:, 1]
    d = lam[:, 0] * lam[:, 1]
    return np.column_stack([t.real, t.imag, d.real, d.imag])


def pair_roots(invariants) -> np.ndarray:
    """Roots of :math:`\\lambda^2 - t\\lambda + d` from invariants of shape (..., 4), shape (..., 2),
    ordered by increasing real part."""
    v = np.asarray(invariants, dtype=float)
    if v.shape[-1] != 4:
        raise ValueError(f"invariants need a last axis of length 4 (Re t, Im t, Re d, Im d), got {v.shape}")
    t = v[..., 0] + 1j * v[..., 1]
    d = v[..., 2] + 1j * v[..., 3]
    root = np.sqrt(t * t / 4.0 - d)
    r = np.stack([t / 2.0 - root, t / 2.0 + root], axis=-1)
    swap = r[..., 0].real > r[..., 1].real
    r[swap] = r[swap][..., ::-1]
    return r


class PairInvariantSurrogate(RegressorMixin, BaseEstimator):
    """Growth rate :math:`\\max\\operatorname{Re}\\lambda` of a coupling pair from surrogates of ``t`` and ``d``.

    Parameters
    ----------
    estimator : regressor
        Any multi-output regressor (e.g. :class:`~surrogates.pce.PCERegressor`, the GPs); cloned.

    Attributes
    ----------
    estimator_ : fitted clone of ``estimator`` (4 outputs)
    """

    def __init__(self, estimator):
        self.estimator = estimator

    def fit(self, X, pair):
        """Fit at inputs ``X`` (shape (n, d)) to eigenvalue pairs ``pair`` (complex, shape (n, 2))."""
        self.estimator_ = clone(self.estimator).fit(X, pair_invariants(pair))
        self.n_features_in_ = np.asarray(X).shape[1]
        return self

    def predict_eigenvalues(self, X) -> np.ndarray:
        """Recovered pair, complex, shape (n, 2), increasing real part."""
        return pair_roots(self.estimator_.predict(X))

    def predict(self, X):
        """:math:`\\max\\operatorname{Re}\\lambda` of the pair, shape (n,) [1/s]."""
        return self.predict_eigenvalues(X)[:, 1].real

    def predict_draws(self, X, n_draws=100, seed=None) -> np.ndarray:
        """Draws of the growth rate, shape (n_draws, n, 1), from the estimator's draws of the invariants."""
        inv = self.estimator_.predict_draws(X, n_draws, seed)
        return pair_roots(inv)[..., 1].real[..., None]
