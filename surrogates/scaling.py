"""Input and output scaling shared by the Gaussian-process regressors (:mod:`.gp`, :mod:`.gp_torch`).

Inputs are mapped to the training box :math:`[0, 1]^d`, :math:`(x - \\min x) / (\\max x - \\min x)`
per column (a constant column keeps a span of 1), and outputs standardised to zero mean and unit
variance per column. The fitted scaling is stored on the estimator with trailing underscores, as
scikit-learn's learned state.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BoxScaling"]


class BoxScaling:
    """Mixin of the GP estimators: scale inputs to the training box, standardise the outputs.

    Attributes (set by ``_fit_scaling``)
    ----------
    x_offset_, x_scale_ : ndarray, shape (d,)
        Column minimum and span of the training inputs (span 1 for a constant column).
    y_mean_, y_scale_ : ndarray, shape (m,)
        Column mean and standard deviation of the training outputs. A constant output keeps
        ``y_scale_ = 0``: its predictions are the constant with zero std and its draws do not
        scatter (a GP of all-zero data would otherwise draw at the prior).
    n_features_in_ : int
    """

    def _fit_scaling(self, X, y):
        """Validate ``X`` (n, d) and ``y`` (n,) or (n, m), store the scaling, return both scaled."""
        X = np.asarray(X, dtype=float)
        if X.ndim != 2:
            raise ValueError(f"X must have shape (n, d), got {X.shape}")
        Y = np.asarray(y, dtype=float)
        self._y_1d = Y.ndim == 1
        Y = Y.reshape(len(Y), -1)
        if Y.shape[0] != X.shape[0]:
            raise ValueError(f"X has {X.shape[0]} rows but y has {Y.shape[0]}")
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
            raise ValueError("X and y must be finite")
        self.x_offset_ = X.min(axis=0)
        span = X.max(axis=0) - self.x_offset_
        self.x_scale_ = np.where(span > 0, span, 1.0)
        self.y_mean_ = Y.mean(axis=0)
        self.y_scale_ = Y.std(axis=0)
        self.n_features_in_ = X.shape[1]
        divisor = np.where(self.y_scale_ > 0, self.y_scale_, 1.0)
        return (X - self.x_offset_) / self.x_scale_, (Y - self.y_mean_) / divisor

    def _scale_x(self, X):
        """Inputs (n, d) in training-box units."""
        X = np.asarray(X, dtype=float).reshape(-1, self.n_features_in_)
        return (X - self.x_offset_) / self.x_scale_

    def _out(self, V):
        """Drop the output axis again when ``y`` was 1-d at fit time."""
        return V[..., 0] if self._y_1d else V
