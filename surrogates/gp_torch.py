"""Batched Gaussian processes in torch: every output (tracked mode) fitted at once.

Same model as :class:`surrogates.gp.GPRegressor` (anisotropic Matérn, signal and noise variance
per output, inputs scaled to the training box, outputs standardised), but the ``m`` outputs ×
``n_restarts`` starts form one batch: kernels of shape (B, n, n), one batched Cholesky, and the
summed negative log marginal likelihood

.. math::

    -\\log p(y \\mid \\theta) = \\tfrac12 y^T K_\\theta^{-1} y + \\sum_i \\log L_{ii} + \\tfrac n2 \\log 2\\pi

minimised with analytic gradients in float64, by one L-BFGS per batch member (own history, own
backtracking line search, own stopping test; see :func:`batched_lbfgs`) or by Adam. The
parameters are :math:`u = \\log\\theta`; the bounds :math:`[a, b]` are kept by the penalty
:math:`w\\,(\\max(0, \\log a - u)^2 + \\max(0, u - \\log b)^2)` and a clip of the kernel's values (a
sigmoid map into the bounds was tried first: it flattens the likelihood near a bound and stopped
L-BFGS 0.35 nats short of scikit-learn's optimum on a test case). The best start of each output
(largest likelihood) is kept. On the project's 2-core CPU this fits 20 outputs 1.5-2x faster than
a loop of scikit-learn fits (``benchmarks/gp_batched.py``).
"""

from __future__ import annotations

import math

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin

from surrogates.draws import gaussian_draws
from surrogates.gp import JITTER, GPHyperparameters
from surrogates.scaling import BoxScaling

__all__ = ["BatchedGPRegressor", "OPTIMIZERS", "matern_kernel", "batched_lbfgs"]

#: Optimisers of the marginal likelihood; ``None`` keeps the given hyperparameters.
OPTIMIZERS = ("lbfgs", "adam", None)

# Elements of a (batch, rows, n) cross-covariance evaluated at once in predict.
_CHUNK_ELEMENTS = 2**22


def _torch():
    import torch

    return torch


def matern_kernel(torch, A, B, ls, s2, nu):
    """Matérn kernels ``s2[b] * kappa_nu(r_b)``, shape (Bt, n1, n2), between A and B for a batch of
    length scales ``ls`` (Bt, d) and variances ``s2`` (Bt,); A (n1, d) and B (n2, d) are shared by
    the batch, or given per member as (Bt, n1, d) and (Bt, n2, d)."""
    a = (A if A.dim() == 3 else A[None, :, :]) / ls[:, None, :]
    b = (B if B.dim() == 3 else B[None, :, :]) / ls[:, None, :]
    r2 = (a * a).sum(-1)[:, :, None] + (b * b).sum(-1)[:, None, :] - 2.0 * a @ b.transpose(1, 2)
    r = torch.sqrt(torch.clamp(r2, min=1e-30))
    if nu == 2.5:
        k = (1.0 + math.sqrt(5.0) * r + 5.0 / 3.0 * r2.clamp(min=0.0)) * torch.exp(-math.sqrt(5.0) * r)
    elif nu == 1.5:
        k = (1.0 + math.sqrt(3.0) * r) * torch.exp(-math.sqrt(3.0) * r)
    else:
        raise ValueError(f"nu must be 1.5 or 2.5, got {nu}")
    return s2[:, None, None] * k


# Weight of the quadratic penalty on log-parameters outside their bounds.
_PENALTY = 100.0


def batched_lbfgs(torch, fun, x0, max_iter, history=10, gtol=1e-6, ftol=1e-12, c1=1e-4):
    """Independent L-BFGS minimisations of B problems stacked as rows of ``x0`` (B, p).

    ``fun(x, idx)`` returns the values (k,) and gradients (k, p) of problems ``idx`` at their rows
    ``x`` (k, p). Each problem has its own two-loop recursion (``history`` pairs), its own
    backtracking (Armijo) line search and its own stopping test (``|g|_inf < gtol`` or relative
    decrease below ``ftol``); only the problems still running are evaluated. torch's LBFGS on
    the summed objective couples the problems through one line search and one stopping rule, and
    took about 3x more kernel evaluations on the benchmark. Returns the minimisers and the
    number of iterations of the slowest problem.
    """
    B, p = x0.shape
    x = x0.clone()
    all_idx = torch.arange(B, device=x.device)
    f, g = fun(x, all_idx)
    S = torch.zeros((B, history, p), dtype=x.dtype, device=x.device)
    Yh = torch.zeros_like(S)
    rho = torch.zeros((B, history), dtype=x.dtype, device=x.device)
    active = torch.isfinite(f)
    it = 0
    for it in range(1, max_iter + 1):
        idx = all_idx[active]
        if idx.numel() == 0:
            it -= 1
            break
        q = g[idx].clone()
        Sa, Ya, ra = S[idx], Yh[idx], rho[idx]
        alpha = torch.zeros_like(ra)
        for j in range(history - 1, -1, -1):
            alpha[:, j] = ra[:, j] * (Sa[:, j] * q).sum(1)
            q = q - alpha[:, j, None] * Ya[:, j]
        yy = (Ya[:, -1] * Ya[:, -1]).sum(1)
        gamma = torch.where((ra[:, -1] > 0) & (yy > 0), (Sa[:, -1] * Ya[:, -1]).sum(1) / yy.clamp(min=1e-300),
                            1.0 / torch.clamp(g[idx].abs().amax(1), min=1.0))
        r = gamma[:, None] * q
        for j in range(history):
            beta = ra[:, j] * (Ya[:, j] * r).sum(1)
            r = r + Sa[:, j] * (alpha[:, j] - beta)[:, None]
        dvec = -r
        slope = (dvec * g[idx]).sum(1)
        bad = ~(slope < 0)
        dvec[bad] = -g[idx][bad]
        slope = torch.where(bad, -(g[idx] ** 2).sum(1), slope)
        t = torch.ones(idx.numel(), dtype=x.dtype, device=x.device)
        pending = torch.ones(idx.numel(), dtype=torch.bool, device=x.device)
        x_new, f_new, g_new = x[idx].clone(), f[idx].clone(), g[idx].clone()
        for _ in range(30):
            sub = pending.nonzero()[:, 0]
            xt = x[idx[sub]] + t[sub, None] * dvec[sub]
            ft, gt = fun(xt, idx[sub])
            ok = torch.isfinite(ft) & (ft <= f[idx[sub]] + c1 * t[sub] * slope[sub])
            acc = sub[ok]
            x_new[acc], f_new[acc], g_new[acc] = xt[ok], ft[ok], gt[ok]
            pending[acc] = False
            if not bool(pending.any()):
                break
            t = torch.where(pending, 0.5 * t, t)
        s_vec, y_vec = x_new - x[idx], g_new - g[idx]
        sy = (s_vec * y_vec).sum(1)
        upd = sy > 1e-12
        ui = idx[upd]
        S[ui] = torch.roll(S[ui], -1, dims=1)
        Yh[ui] = torch.roll(Yh[ui], -1, dims=1)
        rho[ui] = torch.roll(rho[ui], -1, dims=1)
        S[ui, -1], Yh[ui, -1], rho[ui, -1] = s_vec[upd], y_vec[upd], 1.0 / sy[upd]
        decrease = f[idx] - f_new
        x[idx], f[idx], g[idx] = x_new, f_new, g_new
        done = pending | (g_new.abs().amax(1) < gtol) | (decrease <= ftol * torch.clamp(f_new.abs(), min=1.0))
        active[idx[done]] = False
    return x, it


class BatchedGPRegressor(BoxScaling, RegressorMixin, BaseEstimator):
    """All outputs' Matérn GPs fitted as one torch batch (float64).

    Parameters
    ----------
    nu : {1.5, 2.5}
    length_scale_bounds, signal_variance_bounds, noise_variance_bounds : (float, float)
    noise_variance : float
        Initial noise variance of the first start.
    n_restarts : int
        Extra random starts (log-uniform in the bounds), batched with the first.
    optimizer : {"lbfgs", "adam", None}
        ``None`` uses ``hyperparameters`` as given (no optimisation).
    max_iter : int
        L-BFGS iterations or Adam steps.
    lr : float
        Adam learning rate (on the unbounded parameters).
    hyperparameters : GPHyperparameters or None
        Starting point of the first start (or the fixed values with ``optimizer=None``).
    device : str
        Torch device, e.g. ``"cpu"`` or ``"cuda"``.
    random_state : int, Generator or None

    Attributes
    ----------
    hyperparameters_ : GPHyperparameters
    log_marginal_likelihood_ : ndarray, shape (m,)
    n_iter_ : int
    """

    def __init__(self, *, nu=2.5, length_scale_bounds=(1e-2, 1e2), signal_variance_bounds=(1e-3, 1e3),
                 noise_variance=1e-4, noise_variance_bounds=(1e-10, 1e-1), n_restarts=2, optimizer="lbfgs",
                 max_iter=200, lr=0.05, hyperparameters=None, device="cpu", random_state=None):
        self.nu = nu
        self.length_scale_bounds = length_scale_bounds
        self.signal_variance_bounds = signal_variance_bounds
        self.noise_variance = noise_variance
        self.noise_variance_bounds = noise_variance_bounds
        self.n_restarts = n_restarts
        self.optimizer = optimizer
        self.max_iter = max_iter
        self.lr = lr
        self.hyperparameters = hyperparameters
        self.device = device
        self.random_state = random_state

    # ------------------------------------------------------------ likelihood
    def _nlml(self, torch, X, Y, ls, s2, t2):
        """Negative log marginal likelihood per batch member; Y (Bt, n); returns (Bt,), L, alpha."""
        n = X.shape[0]
        K = matern_kernel(torch, X, X, ls, s2, self.nu)
        K = K + (t2 + JITTER)[:, None, None] * torch.eye(n, dtype=X.dtype, device=X.device)
        L, info = torch.linalg.cholesky_ex(K)
        if bool((info != 0).any()):
            bad = int((info != 0).sum())
            raise np.linalg.LinAlgError(
                f"{bad} of {K.shape[0]} kernel matrices are not positive definite; raise the lower "
                f"noise bound (now {self.noise_variance_bounds[0]:g}) or remove duplicate inputs"
            )
        alpha = torch.cholesky_solve(Y[:, :, None], L)[:, :, 0]
        nll = 0.5 * (Y * alpha).sum(-1) + torch.log(torch.diagonal(L, dim1=-2, dim2=-1)).sum(-1) \
            + 0.5 * n * math.log(2 * math.pi)
        return nll, L, alpha

    def _nlml_grad(self, torch, D, Y, ls, s2, t2, strict=True):
        """NLL per member and its analytic gradient with respect to the log-parameters.

        With :math:`W = \\alpha\\alpha^T - K^{-1}`, :math:`\\partial\\,\\mathrm{NLL}/\\partial\\theta =
        -\\tfrac12 \\sum_{ij} W_{ij}\\,\\partial K_{ij}/\\partial\\theta`, and for
        :math:`r^2 = \\sum_k D_k/\\ell_k^2`, :math:`\\partial\\kappa/\\partial\\log\\ell_k = g(r)\\,D_k/\\ell_k^2`
        with :math:`g = -\\kappa'(r)/r`: :math:`\\tfrac53(1+\\sqrt5 r)e^{-\\sqrt5 r}` for
        :math:`\\nu = 5/2`, :math:`3e^{-\\sqrt3 r}` for :math:`\\nu = 3/2`. ``D`` (n, n, d) holds the
        squared coordinate differences.
        """
        n = D.shape[0]
        r2 = torch.einsum("ijk,bk->bij", D, 1.0 / ls**2)
        r = torch.sqrt(r2)
        if self.nu == 2.5:
            e = torch.exp(-math.sqrt(5.0) * r)
            kap = (1.0 + math.sqrt(5.0) * r + 5.0 / 3.0 * r2) * e
            g = 5.0 / 3.0 * (1.0 + math.sqrt(5.0) * r) * e
        elif self.nu == 1.5:
            e = torch.exp(-math.sqrt(3.0) * r)
            kap = (1.0 + math.sqrt(3.0) * r) * e
            g = 3.0 * e
        else:
            raise ValueError(f"nu must be 1.5 or 2.5, got {self.nu}")
        eye = torch.eye(n, dtype=D.dtype, device=D.device)
        K = s2[:, None, None] * kap + (t2 + JITTER)[:, None, None] * eye
        L, info = torch.linalg.cholesky_ex(K)
        failed = info != 0
        if strict and bool(failed.any()):
            raise np.linalg.LinAlgError(
                f"{int(failed.sum())} of {K.shape[0]} kernel matrices are not positive definite; raise "
                f"the lower noise bound (now {self.noise_variance_bounds[0]:g}) or remove duplicate inputs"
            )
        if bool(failed.any()):  # trial points of a line search: such members get nll = inf
            eye_b = torch.eye(n, dtype=D.dtype, device=D.device).expand_as(L)
            L = torch.where(failed[:, None, None], eye_b, L)
        alpha = torch.cholesky_solve(Y[:, :, None], L)[:, :, 0]
        nll = 0.5 * (Y * alpha).sum(-1) + torch.log(torch.diagonal(L, dim1=-2, dim2=-1)).sum(-1) \
            + 0.5 * n * math.log(2 * math.pi)
        W = alpha[:, :, None] * alpha[:, None, :] - torch.cholesky_inverse(L)
        g_ls = -0.5 * s2[:, None] * torch.einsum("bij,ijk->bk", W * g, D) / ls**2
        g_s2 = -0.5 * s2 * (W * kap).sum((1, 2))
        g_t2 = -0.5 * t2 * torch.diagonal(W, dim1=-2, dim2=-1).sum(-1)
        nll = torch.where(failed, torch.full_like(nll, math.inf), nll)
        return nll, (g_ls, g_s2, g_t2)

    def fit(self, X, y):
        """Fit the GPs of all columns of ``y`` (shape (n,) or (n, m)) at ``X`` (shape (n, d))."""
        torch = _torch()
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {OPTIMIZERS}, got {self.optimizer!r}")
        Xs, Ys = self._fit_scaling(X, y)
        n, d = Xs.shape
        m = Ys.shape[1]
        R = 1 + (int(self.n_restarts) if self.optimizer is not None else 0)
        rng = np.random.default_rng(self.random_state)
        hp = self.hyperparameters
        if hp is None:
            ls0, s20, t20 = np.full((m, d), 0.5), np.ones(m), np.full(m, float(self.noise_variance))
        else:
            if hp.length_scale.shape != (m, d):
                raise ValueError(f"hyperparameters are for shape {hp.length_scale.shape}, data need {(m, d)}")
            ls0, s20, t20 = hp.length_scale, hp.signal_variance, hp.noise_variance

        def log_uniform(bounds, size):
            return np.exp(rng.uniform(math.log(bounds[0]), math.log(bounds[1]), size))

        ls_init = np.concatenate([ls0] + [log_uniform(self.length_scale_bounds, (m, d)) for _ in range(R - 1)])
        s2_init = np.concatenate([s20] + [log_uniform(self.signal_variance_bounds, m) for _ in range(R - 1)])
        t2_init = np.concatenate([t20] + [log_uniform(self.noise_variance_bounds, m) for _ in range(R - 1)])
        kw = dict(dtype=torch.float64, device=self.device)
        Xt = torch.as_tensor(Xs, **kw)
        Yt = torch.as_tensor(np.tile(Ys.T, (R, 1)), **kw)
        self.n_iter_ = 0
        if self.optimizer is None:
            ls, s2, t2 = (torch.as_tensor(v, **kw) for v in (ls_init, s2_init, t2_init))
        else:
            bounds = [self.length_scale_bounds] * d + [self.signal_variance_bounds, self.noise_variance_bounds]
            lo = torch.tensor([math.log(b[0]) for b in bounds], **kw)
            hi = torch.tensor([math.log(b[1]) for b in bounds], **kw)
            x0 = torch.as_tensor(np.log(np.column_stack([ls_init, s2_init, t2_init])), **kw)
            x0 = torch.minimum(torch.maximum(x0, lo), hi)
            Dt = (Xt[:, None, :] - Xt[None, :, :]) ** 2

            def fun(x, idx):
                """NLL + bound penalty of members ``idx`` at log-parameters x (k, d + 2), and gradient."""
                v = torch.exp(torch.minimum(torch.maximum(x, lo), hi))
                nll, (g_ls, g_s2, g_t2) = self._nlml_grad(torch, Dt, Yt[idx], v[:, :d], v[:, d], v[:, d + 1],
                                                          strict=False)
                g = torch.cat([g_ls, g_s2[:, None], g_t2[:, None]], dim=1)
                inside = (x >= lo) & (x <= hi)
                over, under = torch.relu(x - hi), torch.relu(lo - x)
                f = nll + _PENALTY * (over**2 + under**2).sum(1)
                return f, g * inside + 2 * _PENALTY * (over - under)

            with torch.no_grad():
                if self.optimizer == "lbfgs":
                    x, self.n_iter_ = batched_lbfgs(torch, fun, x0, int(self.max_iter))
                else:
                    x = x0.clone().requires_grad_(True)
                    opt = torch.optim.Adam([x], lr=float(self.lr))
                    idx = torch.arange(x.shape[0], device=x.device)
                    for _ in range(int(self.max_iter)):
                        _, x.grad = fun(x.detach(), idx)
                        opt.step()
                    x = x.detach()
                    self.n_iter_ = int(self.max_iter)
                v = torch.exp(torch.minimum(torch.maximum(x, lo), hi))
                ls, s2, t2 = v[:, :d], v[:, d], v[:, d + 1]
        with torch.no_grad():
            nll, _, _ = self._nlml(torch, Xt, Yt, ls, s2, t2)
            best = nll.reshape(R, m).argmin(dim=0)
            pick = best * m + torch.arange(m, device=Xt.device)
            ls, s2, t2 = ls[pick], s2[pick], t2[pick]
            nll, L, alpha = self._nlml(torch, Xt, Yt[pick], ls, s2, t2)
        self.hyperparameters_ = GPHyperparameters(ls.cpu().numpy(), s2.cpu().numpy(), t2.cpu().numpy())
        self.log_marginal_likelihood_ = -nll.cpu().numpy()
        self._X_train = Xt
        self._L = L
        self._alpha = alpha
        return self

    # ------------------------------------------------------------- predict
    def _params(self, torch):
        kw = dict(dtype=torch.float64, device=self._X_train.device)
        hp = self.hyperparameters_
        return (torch.as_tensor(hp.length_scale, **kw), torch.as_tensor(hp.signal_variance, **kw))

    def _latent(self, torch, Xs, full_cov=False, mean_only=False):
        ls, s2 = self._params(torch)
        Xq = torch.as_tensor(Xs, dtype=torch.float64, device=self._X_train.device)
        Ks = matern_kernel(torch, Xq, self._X_train, ls, s2, self.nu)  # (m, q, n)
        mean = (Ks @ self._alpha[:, :, None])[:, :, 0]
        if mean_only:
            return mean, None
        V = torch.linalg.solve_triangular(self._L, Ks.transpose(1, 2), upper=False)  # (m, n, q)
        if full_cov:
            return mean, matern_kernel(torch, Xq, Xq, ls, s2, self.nu) - V.transpose(1, 2) @ V
        return mean, torch.clamp(s2[:, None] - (V * V).sum(1), min=0.0)

    def predict(self, X, return_std=False, return_cov=False):
        """Posterior mean, shape (n,) or (n, m); optionally the latent std or covariance (m, n, n)."""
        torch = _torch()
        Xs = self._scale_x(X)
        q, m = Xs.shape[0], self.y_mean_.shape[0]
        if return_cov:
            with torch.no_grad():
                mean, cov = self._latent(torch, Xs, full_cov=True)
            mean = mean.cpu().numpy().T * self.y_scale_ + self.y_mean_
            cov = cov.cpu().numpy() * (self.y_scale_**2)[:, None, None]
            return self._out(mean), (cov[0] if self._y_1d else cov)
        chunk = max(1, _CHUNK_ELEMENTS // (m * self._X_train.shape[0]))
        mean = np.empty((q, m))
        var = np.empty((q, m)) if return_std else None
        with torch.no_grad():
            for s in range(0, q, chunk):
                mu, v = self._latent(torch, Xs[s:s + chunk], mean_only=not return_std)
                mean[s:s + chunk] = mu.cpu().numpy().T
                if return_std:
                    var[s:s + chunk] = v.cpu().numpy().T
        mean = mean * self.y_scale_ + self.y_mean_
        if return_std:
            return self._out(mean), self._out(np.sqrt(var) * self.y_scale_)
        return self._out(mean)

    def predict_draws(self, X, n_draws=100, seed=None) -> np.ndarray:
        """Joint posterior draws of the latent function, shape (n_draws, n, m)."""
        torch = _torch()
        Xs = self._scale_x(X)
        with torch.no_grad():
            mean, cov = self._latent(torch, Xs, full_cov=True)
        mean, cov = mean.cpu().numpy(), cov.cpu().numpy()
        rng = np.random.default_rng(seed)
        out = np.empty((int(n_draws), Xs.shape[0], mean.shape[0]))
        for j in range(mean.shape[0]):
            out[:, :, j] = gaussian_draws(mean[j], cov[j], int(n_draws), rng) * self.y_scale_[j] + self.y_mean_[j]
        return out
