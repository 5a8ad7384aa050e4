r"""Gaussian-process classifiers in torch: the Laplace approximation, every output fitted at once.

The same model as scikit-learn's binary ``GaussianProcessClassifier`` with the kernel
:class:`~surrogates.classified.ClassifiedGrowthSurrogate` uses (logistic link :math:`\varsigma`,
Laplace approximation, anisotropic Matérn kernel :math:`c\,\kappa_\nu(r)` on inputs scaled to the
training box, :math:`c \in [10^{-2}, 25]`, :math:`\ell_k \in [10^{-3}, 10^2]`, one start at
:math:`c = 1, \ell = 0.3`), with three differences that make it fast:

* the ``m`` outputs (the tracked families of one study share the realisations) form one batch:
  kernels (m, n, n), batched Cholesky factors, one L-BFGS per output (:func:`~surrogates.gp_torch.batched_lbfgs`);
* the Newton iteration for the posterior mode :math:`\hat f` (Rasmussen & Williams 2006, Algorithm
  3.1) runs to convergence without gradients and then two steps more with them: at the mode the
  Newton map's derivative in :math:`f` vanishes, so the first step carries :math:`d\hat f/d\theta`
  and the second the dependence of :math:`W(\hat f)` in :math:`\log|B|` on it (one step misses
  that implicit term and stops L-BFGS short); together they give the total derivative of the approximate log
  marginal likelihood :math:`-\tfrac12 a^T\hat f + \sum_i \log\varsigma(\pm\hat f_i) - \sum_i \log L_{ii}`
  (implicit term included) by automatic differentiation;
* the hyperparameters are learned on at most ``max_hyper`` points per output (a random subset
  that keeps each label's share, every point of a rare label up to half the subset); the mode and
  the predictions then use every point. Below ``max_hyper`` points the fit is scikit-learn's model
  exactly (the likelihoods agree to 1e-8, ``tests/test_gpc_torch.py``).

Predictions: latent mean :math:`k_*^T(t - \hat\pi)` and variance :math:`k_{**} - v^Tv`,
:math:`v = L^{-1}W^{1/2}k_*`; :math:`P[\text{unstable} \mid x] = E[\varsigma(f_*)]` by 32-point
Gauss-Hermite quadrature (scikit-learn uses an erf-series approximation of the same integral).
"""

from __future__ import annotations

import math

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from surrogates.gp_torch import batched_lbfgs, matern_kernel

__all__ = ["LaplaceGPClassifier", "OutputClassifier", "AMPLITUDE_BOUNDS", "LENGTH_BOUNDS"]

#: Bounds of the kernel's amplitude :math:`c` (latent variance) and length scales (training-box units).
AMPLITUDE_BOUNDS = (1e-2, 25.0)
LENGTH_BOUNDS = (1e-3, 1e2)

# Weight of the quadratic penalty on log-parameters outside their bounds (as gp_torch).
_PENALTY = 100.0
# Newton iterations for the mode: stop when max |f_new - f| < _NEWTON_TOL, at most _NEWTON_MAX.
_NEWTON_TOL = 1e-10
_NEWTON_MAX = 200
# Elements of a (batch, n, n) tensor built at once (the final fits and predictions go in chunks).
_CHUNK_ELEMENTS = 2**25


def _torch():
    import torch

    return torch


def _newton(torch, K, t, f, steps=None):
    """Newton iterations of the Laplace mode from ``f`` (B, n); ``steps=None``: to convergence.

    Returns f, a (with f = K a), L (Cholesky of I + W^1/2 K W^1/2), sqrt(W), the iterations run.
    """
    n = K.shape[-1]
    eye = torch.eye(n, dtype=K.dtype, device=K.device)
    it = 0
    while True:
        pi = torch.sigmoid(f)
        W = pi * (1.0 - pi)
        sw = torch.sqrt(W)
        L = torch.linalg.cholesky(eye + sw[:, :, None] * K * sw[:, None, :])
        b = W * f + (t - pi)
        c = sw * (K @ b[:, :, None])[:, :, 0]
        a = b - sw * torch.cholesky_solve(c[:, :, None], L)[:, :, 0]
        f_new = (K @ a[:, :, None])[:, :, 0]
        it += 1
        step = (f_new - f).abs().amax() if steps is None else None
        f = f_new
        if (steps is not None and it >= steps) or (steps is None and (step < _NEWTON_TOL or it >= _NEWTON_MAX)):
            return f, a, L, sw, it


def _log_evidence(torch, t, f, a, L):
    """Laplace approximation of log p(t | theta) per batch member."""
    loglik = (t * f - torch.nn.functional.softplus(f)).sum(-1)
    return -0.5 * (a * f).sum(-1) + loglik - torch.log(torch.diagonal(L, dim1=-2, dim2=-1)).sum(-1)


def _subset_rows(t: np.ndarray, size: int, rng) -> np.ndarray:
    """Row indices (size,) of a stratified random subset of labels ``t`` (n,): each label's share kept,
    a rare label's points all taken up to half the subset."""
    pos, neg = np.flatnonzero(t > 0.5), np.flatnonzero(t <= 0.5)
    k_pos = min(pos.size, max(int(round(size * pos.size / t.size)), min(pos.size, size // 2)))
    k_neg = min(neg.size, size - k_pos)
    k_pos = size - k_neg
    rows = np.concatenate([rng.choice(pos, k_pos, replace=False), rng.choice(neg, k_neg, replace=False)])
    return np.sort(rows)


class LaplaceGPClassifier(ClassifierMixin, BaseEstimator):
    """Binary Gaussian-process classifier (Laplace approximation, logistic link) for one or many outputs.

    Parameters
    ----------
    nu : {1.5, 2.5}
        Matérn smoothness.
    max_hyper : int
        Points per output the hyperparameters are learned on (module docstring).
    max_iter : int
        L-BFGS iterations.
    hyperparameters : tuple (length_scale (m, d), amplitude (m,)) or None
        Given hyperparameters instead of learned ones (training-box units).
    random_state : int or None
        Seeds the hyperparameter subsets.
    device : str

    Attributes
    ----------
    classes_ : ndarray, shape (2,)
        The labels of a 1-d ``y``, sorted (the second is the positive class).
    length_scale_ : ndarray, shape (m, d)
    amplitude_ : ndarray, shape (m,)
    log_marginal_likelihood_ : ndarray, shape (m,)
        Laplace approximation on all training points at the learned hyperparameters.
    n_iter_ : int
    """

    def __init__(self, *, nu=2.5, max_hyper=400, max_iter=200, hyperparameters=None, random_state=0,
                 device="cpu"):
        self.nu = nu
        self.max_hyper = max_hyper
        self.max_iter = max_iter
        self.hyperparameters = hyperparameters
        self.random_state = random_state
        self.device = device

    # ------------------------------------------------------------------ fit
    def fit(self, X, y):
        """Fit at ``X`` (n, d) to labels ``y``: shape (n,) with two classes, or (n, m) of 0/1 (bool)
        with both labels in every column."""
        torch = _torch()
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or not np.all(np.isfinite(X)):
            raise ValueError(f"X must be a finite array of shape (n, d), got shape {X.shape}")
        y = np.asarray(y)
        self._y_1d = y.ndim == 1
        if self._y_1d:
            self.classes_ = np.unique(y)
            if self.classes_.size != 2:
                raise ValueError(f"y must hold two classes, got {self.classes_.size}: {self.classes_.tolist()}")
            T = (y == self.classes_[1]).astype(float)[:, None]
        else:
            T = np.asarray(y, dtype=float)
            if not np.all((T == 0) | (T == 1)):
                raise ValueError("a 2-d y must hold 0/1 labels")
            one = np.flatnonzero((T.min(axis=0) == T.max(axis=0)))
            if one.size:
                raise ValueError(f"outputs {one[:5].tolist()} hold one label only; a classifier needs both")
        if T.shape[0] != X.shape[0]:
            raise ValueError(f"X has {X.shape[0]} rows but y has {T.shape[0]}")
        n, d = X.shape
        m = T.shape[1]
        self.x_offset_ = X.min(axis=0)
        span = X.max(axis=0) - self.x_offset_
        self.x_scale_ = np.where(span > 0, span, 1.0)
        self.n_features_in_ = d
        Xs = (X - self.x_offset_) / self.x_scale_
        kw = dict(dtype=torch.float64, device=self.device)
        self.n_iter_ = 0
        if self.hyperparameters is not None:
            ls, amp = (np.asarray(v, float) for v in self.hyperparameters)
            if ls.shape != (m, d) or amp.shape != (m,):
                raise ValueError(f"hyperparameters have shapes {ls.shape}, {amp.shape}; expected {(m, d)}, {(m,)}")
        else:
            ls, amp = self._learn(torch, Xs, T, kw)
        self.length_scale_, self.amplitude_ = ls, amp
        self._X = torch.as_tensor(Xs, **kw)
        self._T = torch.as_tensor(T.T, **kw)
        self._fit_modes(torch, kw)
        return self

    def _kernels(self, torch, A, B, ls, amp):
        return matern_kernel(torch, A, B, ls, amp, self.nu)

    def _learn(self, torch, Xs, T, kw):
        """Hyperparameters per output by maximising the Laplace evidence on a subset of rows."""
        n, d = Xs.shape
        m = T.shape[1]
        size = min(n, int(self.max_hyper))
        rng = np.random.default_rng(self.random_state)
        rows = np.stack([np.arange(n) if size == n else _subset_rows(T[:, j], size, rng) for j in range(m)])
        Xb = torch.as_tensor(Xs[rows], **kw)  # (m, size, d)
        Tb = torch.as_tensor(np.take_along_axis(T.T, rows, axis=1), **kw)  # (m, size)
        bounds = [LENGTH_BOUNDS] * d + [AMPLITUDE_BOUNDS]
        lo = torch.tensor([math.log(b[0]) for b in bounds], **kw)
        hi = torch.tensor([math.log(b[1]) for b in bounds], **kw)
        x0 = torch.as_tensor(np.log(np.tile(np.r_[np.full(d, 0.3), 1.0], (m, 1))), **kw)

        def fun(x, idx):
            with torch.enable_grad():
                x = x.detach().requires_grad_(True)
                v = torch.exp(torch.minimum(torch.maximum(x, lo), hi))
                K = self._kernels(torch, Xb[idx], Xb[idx], v[:, :d], v[:, d])
                t = Tb[idx]
                with torch.no_grad():
                    f0, *_ = _newton(torch, K.detach(), t, torch.zeros_like(t))
                f, a, L, _, _ = _newton(torch, K, t, f0, steps=2)
                nll = -_log_evidence(torch, t, f, a, L)
                over, under = torch.relu(x - hi), torch.relu(lo - x)
                obj = nll + _PENALTY * (over**2 + under**2).sum(1)
                (g,) = torch.autograd.grad(obj.sum(), x)
            return obj.detach(), g.detach()

        with torch.no_grad():
            x, self.n_iter_ = batched_lbfgs(torch, fun, x0, int(self.max_iter))
            v = torch.exp(torch.minimum(torch.maximum(x, lo), hi)).cpu().numpy()
        return v[:, :d], v[:, d]

    def _chunks(self, m, n):
        step = max(1, _CHUNK_ELEMENTS // max(1, n * n))
        return [slice(a, min(m, a + step)) for a in range(0, m, step)]

    def _fit_modes(self, torch, kw):
        """The Laplace mode of every output on all training points, and its factors."""
        m, n = self._T.shape
        ls = torch.as_tensor(self.length_scale_, **kw)
        amp = torch.as_tensor(self.amplitude_, **kw)
        self._pi, self._sw, self._L, lml = [], [], [], []
        with torch.no_grad():
            for sl in self._chunks(m, n):
                K = self._kernels(torch, self._X, self._X, ls[sl], amp[sl])
                t = self._T[sl]
                f, a, L, sw, _ = _newton(torch, K, t, torch.zeros_like(t))
                lml.append(_log_evidence(torch, t, f, a, L))
                self._pi.append(torch.sigmoid(f))
                self._sw.append(sw)
                self._L.append(L)
        self._pi, self._sw, self._L = (torch.cat(v) for v in (self._pi, self._sw, self._L))
        self.log_marginal_likelihood_ = torch.cat(lml).cpu().numpy()

    def log_marginal_likelihood(self, length_scale, amplitude) -> np.ndarray:
        """Laplace approximation of the log evidence of every output on all training points at the
        given hyperparameters (length_scale (m, d), amplitude (m,), training-box units)."""
        torch = _torch()
        kw = dict(dtype=torch.float64, device=self._X.device)
        ls = torch.as_tensor(np.atleast_2d(length_scale), **kw)
        amp = torch.as_tensor(np.atleast_1d(amplitude), **kw)
        with torch.no_grad():
            K = self._kernels(torch, self._X, self._X, ls, amp)
            f, a, L, _, _ = _newton(torch, K, self._T, torch.zeros_like(self._T))
            return _log_evidence(torch, self._T, f, a, L).cpu().numpy()

    # -------------------------------------------------------------- predict
    def latent_posterior(self, X, full_cov: bool = False, outputs=None):
        """Laplace posterior of the latent functions at ``X`` (q, d).

        ``outputs`` (a sequence of output indices) restricts it to those outputs (a 2-d ``y``).

        Returns
        -------
        mean : ndarray, shape (q,) for a 1-d ``y``, else (q, m)
        var_or_cov : ndarray, shape (q,) / (q, m) of variances, or (q, q) / (m, q, q) with ``full_cov``
            Positive latent values mean the positive class (``classes_[1]``, or label 1).
        """
        torch = _torch()
        X = np.asarray(X, dtype=float).reshape(-1, self.n_features_in_)
        kw = dict(dtype=torch.float64, device=self._X.device)
        Xq = torch.as_tensor((X - self.x_offset_) / self.x_scale_, **kw)
        sel = slice(None) if outputs is None else torch.as_tensor(np.atleast_1d(np.asarray(outputs, dtype=np.int64)))
        ls = torch.as_tensor(self.length_scale_, **kw)[sel]
        amp = torch.as_tensor(self.amplitude_, **kw)[sel]
        T, pi, sw, Lf = self._T[sel], self._pi[sel], self._sw[sel], self._L[sel]
        m, n = T.shape
        means, covs = [], []
        with torch.no_grad():
            q = Xq.shape[0]
            rows = max(1, _CHUNK_ELEMENTS // max(1, m * n)) if not full_cov else q
            for a0 in range(0, q, rows):
                xq = Xq[a0:a0 + rows]
                Ks = self._kernels(torch, self._X, xq, ls, amp)  # (m, n, q)
                mean = torch.einsum("bnq,bn->bq", Ks, T - pi)
                V = torch.linalg.solve_triangular(Lf, sw[:, :, None] * Ks, upper=False)
                if full_cov:
                    covs.append(self._kernels(torch, xq, xq, ls, amp) - V.transpose(1, 2) @ V)
                else:
                    covs.append(torch.clamp(amp[:, None] - (V * V).sum(1), min=0.0))
                means.append(mean)
            mean = torch.cat(means, dim=1).T.cpu().numpy()
            cov = torch.cat(covs, dim=1 if not full_cov else 0).cpu().numpy()
        one = self._y_1d or outputs is not None and np.ndim(outputs) == 0
        if full_cov:
            return (mean[:, 0], cov[0]) if one else (mean, cov)
        cov = cov.T
        return (mean[:, 0], cov[:, 0]) if one else (mean, cov)

    def probability(self, X, outputs=None) -> np.ndarray:
        """:math:`E[\\varsigma(f(x))]` under the Laplace posterior, shape (q,) for a 1-d ``y`` or one
        output index in ``outputs``, else (q, m) (or (q, len(outputs)))."""
        mean, var = self.latent_posterior(X, outputs=outputs)
        z, w = np.polynomial.hermite_e.hermegauss(32)
        f = mean[..., None] + np.sqrt(var)[..., None] * z
        return (1.0 / (1.0 + np.exp(-f))) @ (w / w.sum())

    def predict_proba(self, X) -> np.ndarray:
        """Class probabilities, shape (q, 2) (1-d ``y`` only), columns in ``classes_`` order."""
        if not self._y_1d:
            raise ValueError("predict_proba is for a classifier of one output; use probability() for many")
        p = self.probability(X)
        return np.column_stack([1.0 - p, p])

    def predict(self, X) -> np.ndarray:
        """The sign of the latent mean as labels: ``classes_`` entries (1-d ``y``) or 0/1, shape (q,) / (q, m)."""
        mean, _ = self.latent_posterior(X)
        if self._y_1d:
            return self.classes_[(mean > 0).astype(int)]
        return (mean > 0).astype(int)


class OutputClassifier(ClassifierMixin, BaseEstimator):
    """One output of a fitted many-output :class:`LaplaceGPClassifier`, as a fitted binary classifier.

    The families of one study share their realisations, so their classifiers are fitted as one
    batch and each family's surrogate takes its column through this view
    (``ClassifiedGrowthSurrogate(..., classifier=view, prefit=True)``). Labels are ``False`` / ``True``.

    Parameters
    ----------
    batch : LaplaceGPClassifier
        Fitted on a 2-d ``y``.
    output : int
        The column.
    """

    def __init__(self, batch=None, output=0):
        self.batch = batch
        self.output = output

    @property
    def classes_(self):
        return np.array([False, True])

    @property
    def n_features_in_(self):
        return self.batch.n_features_in_

    @property
    def labels_(self) -> np.ndarray:
        """The training labels of this output, bool, shape (n,)."""
        return self.batch._T[int(self.output)].cpu().numpy() > 0.5

    def fit(self, X, y):
        """Refused: the view is fitted with its batch."""
        raise TypeError("an OutputClassifier is fitted with its batch (LaplaceGPClassifier.fit on all outputs)")

    def latent_posterior(self, X, full_cov: bool = False):
        return self.batch.latent_posterior(X, full_cov=full_cov, outputs=int(self.output))

    def probability(self, X) -> np.ndarray:
        return self.batch.probability(X, outputs=int(self.output))

    def predict_proba(self, X) -> np.ndarray:
        p = self.probability(X)
        return np.column_stack([1.0 - p, p])

    def predict(self, X) -> np.ndarray:
        mean, _ = self.latent_posterior(X)
        return mean > 0
