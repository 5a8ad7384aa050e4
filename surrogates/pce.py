"""Sparse polynomial chaos expansion with one design matrix for all outputs.

:class:`PCERegressor` maps physical inputs to the germ (:mod:`.germ`), builds the design matrix
of the largest candidate basis once, and for each output and each candidate truncation (degree
``p``, q-norm ``q``) orders the terms by least-angle regression (or orthogonal matching pursuit,
both from scikit-learn), re-fits by OLS on every leading subset of that order, and keeps the
subset with the smallest corrected leave-one-out error (:mod:`.loo`) — hybrid LAR, Blatman &
Sudret 2011, doi:10.1016/j.jcp.2010.12.021. Degrees are tried in increasing order and the search
for an output stops after ``early_stop`` degrees without improvement.

Surrogate error: ``n_bootstrap`` refits on resampled designs (rows drawn with replacement), on
each output's selected terms, give coefficient sets ``bootstrap_coef_``; :meth:`predict_draws`
evaluates them.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.linear_model import lars_path, orthogonal_mp

from surrogates.basis import design_matrix, multi_indices, q_norm
from surrogates.germ import InputMap, as_input_map, native_input_map
from surrogates.loo import nested_loo

__all__ = ["PCERegressor", "SOLVERS", "BASES"]

#: Term-ordering methods: least-angle regression, orthogonal matching pursuit, or all terms (OLS).
SOLVERS = ("lar", "omp", "ols")

#: polynomial bases: of the iso-probabilistic germ, or orthonormal to each input's own distribution
BASES = ("isoprobabilistic", "native")

# Rows of the design matrix evaluated at once in predict (memory ~ rows * P * 8 bytes); blocks
# that stay in cache were measured 1.7x faster than 2**15 rows.
_CHUNK = 2**12


def _entry_order(Psi: np.ndarray, y: np.ndarray, solver: str, kmax: int) -> np.ndarray:
    """Column order (constant column 0 first) of at most ``kmax`` columns of ``Psi``."""
    P = Psi.shape[1]
    if solver == "ols" or P == 1:
        return np.arange(min(P, kmax))
    A = Psi[:, 1:]
    yc = y - y.mean()
    steps = max(min(kmax, P) - 1, 0)
    if steps == 0 or not np.any(yc):
        return np.array([0])
    if solver == "lar":
        _, active, _ = lars_path(A, yc, method="lar", max_iter=steps)
        order = np.asarray(active, dtype=int)
    else:
        path = orthogonal_mp(A, yc, n_nonzero_coefs=steps, return_path=True)
        path = np.asarray(path).reshape(A.shape[1], -1)
        first = np.where(path != 0, np.arange(path.shape[1])[None, :], path.shape[1])
        entered = first.min(axis=1)
        cand = np.flatnonzero(entered < path.shape[1])
        order = cand[np.argsort(entered[cand], kind="stable")]
    return np.concatenate([[0], order[:steps] + 1])


class PCERegressor(RegressorMixin, BaseEstimator):
    """Sparse PCE of every output column on one shared, adaptively truncated basis.

    Parameters
    ----------
    marginals : sequence of marginals (``cdf``/``ppf``) or :class:`~surrogates.germ.InputMap`
        Input distributions, one per column of ``X``.
    max_degree : int
        Largest total degree tried.
    min_degree : int
        Smallest total degree tried.
    q_norms : sequence of float in (0, 1]
        Hyperbolic truncations tried at each degree.
    solver : {"lar", "omp", "ols"}
        How terms are ordered before the LOO-optimal OLS subset is chosen; ``"ols"`` fits all
        terms of each candidate basis (only bases with fewer terms than ``n - 1``).
    early_stop : int
        Stop raising the degree of an output after this many degrees without a smaller error.
    n_bootstrap : int
        Number of bootstrap refits for :meth:`predict_draws` and ``return_std`` (0: none).
    random_state : int, Generator or None
        Seed of the bootstrap.
    basis : {"isoprobabilistic", "native"}
        Legendre/Hermite polynomials of each input's iso-probabilistic germ, or polynomials
        orthonormal to each input's own distribution (:func:`surrogates.germ.native_input_map`;
        ignored when ``marginals`` is an :class:`InputMap`, which says it itself).

    Attributes
    ----------
    input_map_ : InputMap
    multi_indices_ : ndarray of int, shape (P, d)
        Terms used by at least one output (row 0 is the constant).
    coef_ : ndarray, shape (P, m)
        Coefficients (zero outside each output's selected terms).
    support_ : ndarray of bool, shape (P, m)
    degree_, q_norm_ : ndarray, shape (m,)
        Selected truncation per output.
    loo_error_ : ndarray, shape (m,)
        Corrected relative LOO error of the selected model; ``q2_ = 1 - loo_error_``.
    bootstrap_coef_ : ndarray, shape (n_bootstrap, P, m)
    """

    def __init__(self, marginals, *, max_degree=6, min_degree=1, q_norms=(0.5, 0.75, 1.0), solver="lar",
                 early_stop=2, n_bootstrap=100, random_state=None, basis="isoprobabilistic"):
        self.marginals = marginals
        self.max_degree = max_degree
        self.min_degree = min_degree
        self.q_norms = q_norms
        self.solver = solver
        self.early_stop = early_stop
        self.n_bootstrap = n_bootstrap
        self.random_state = random_state
        self.basis = basis

    # ------------------------------------------------------------------ fit
    def _validate(self):
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {self.solver!r}")
        if not 0 <= int(self.min_degree) <= int(self.max_degree):
            raise ValueError(f"need 0 <= min_degree <= max_degree, got {self.min_degree}, {self.max_degree}")
        qs = sorted(float(q) for q in self.q_norms)
        if not qs or qs[0] <= 0 or qs[-1] > 1:
            raise ValueError(f"q_norms must be non-empty values in (0, 1], got {self.q_norms!r}")
        return qs

    def fit(self, X, y):
        """Fit the expansion of ``y`` (shape (n,) or (n, m)) at inputs ``X`` (shape (n, d))."""
        qs = self._validate()
        if self.basis not in BASES:
            raise ValueError(f"basis must be one of {BASES}, got {self.basis!r}")
        if self.basis == "native" and not isinstance(self.marginals, InputMap):
            self.input_map_ = native_input_map(self.marginals, max(1, int(self.max_degree)))
        else:
            self.input_map_ = as_input_map(self.marginals)
        Z = self.input_map_.to_germ(X)
        Y = np.asarray(y, dtype=float)
        self._y_1d = Y.ndim == 1
        Y = Y.reshape(len(Y), -1)
        n, d = Z.shape
        if Y.shape[0] != n:
            raise ValueError(f"X has {n} rows but y has {Y.shape[0]}")
        if not np.all(np.isfinite(Y)):
            raise ValueError(f"y holds {int(np.sum(~np.isfinite(Y)))} non-finite values")
        m = Y.shape[1]
        pmax, qmax = int(self.max_degree), qs[-1]
        A = multi_indices(d, pmax, qmax)
        Psi = design_matrix(Z, A, self.input_map_.families)
        l1 = A.sum(axis=1)
        qn = {q: q_norm(A, q) for q in qs}

        best_err = np.full(m, np.inf)
        best = [None] * m  # (columns into A, coefficients)
        degree = np.zeros(m, dtype=int)
        qsel = np.zeros(m)
        stale = np.zeros(m, dtype=int)
        active = np.ones(m, dtype=bool)
        kmax = n - 2
        for p in range(int(self.min_degree), pmax + 1):
            if not active.any():
                break
            improved = np.zeros(m, dtype=bool)
            seen = set()
            for q in qs:
                cols = np.flatnonzero((l1 <= p) & (qn[q] <= p + 1e-10))
                if (self.solver == "ols" and cols.size > kmax) or cols.size in seen:
                    continue  # nested sets of equal size are equal: fit each basis once
                seen.add(cols.size)
                Pc = Psi[:, cols]
                for j in np.flatnonzero(active):
                    order = _entry_order(Pc, Y[:, j], self.solver, kmax)
                    errs, coef_fn = nested_loo(Pc[:, order], Y[:, j])
                    if self.solver == "ols":
                        errs[: len(order) - 1] = np.inf
                    k = int(np.argmin(errs)) + 1
                    if errs[k - 1] < best_err[j]:
                        best_err[j] = errs[k - 1]
                        best[j] = (cols[order[:k]], coef_fn(k))
                        degree[j], qsel[j] = p, q
                        improved[j] = True
            stale = np.where(improved, 0, stale + 1)
            active &= stale < int(self.early_stop)
        if any(b is None for b in best):
            raise ValueError(
                f"no candidate basis could be fitted with n = {n} points; lower min_degree "
                f"(got {self.min_degree}) or use solver='lar' instead of {self.solver!r}"
            )
        coef = np.zeros((A.shape[0], m))
        for j, (c, v) in enumerate(best):
            coef[c, j] = v
        support = np.zeros_like(coef, dtype=bool)
        for j, (c, _) in enumerate(best):
            support[c, j] = True
        keep = support.any(axis=1)
        keep[0] = True
        self.multi_indices_ = A[keep]
        self.coef_ = coef[keep]
        self.support_ = support[keep]
        self.degree_ = degree
        self.q_norm_ = qsel
        self.loo_error_ = best_err
        self.q2_ = 1.0 - best_err
        self.n_features_in_ = d
        self.bootstrap_coef_ = self._bootstrap(Psi[:, keep], Y)
        return self

    def _bootstrap(self, Psi, Y) -> np.ndarray:
        B = int(self.n_bootstrap)
        P, m = self.coef_.shape
        out = np.zeros((B, P, m))
        if B <= 0:
            return out
        rng = np.random.default_rng(self.random_state)
        n = Psi.shape[0]
        for b in range(B):
            idx = rng.integers(0, n, n)
            Pb, Yb = Psi[idx], Y[idx]
            for j in range(m):
                s = np.flatnonzero(self.support_[:, j])
                # QR with column pivoting (gelsy): minimum-norm-like when a resample has fewer
                # distinct rows than terms, and ~3x faster than the SVD driver here.
                out[b, s, j] = linalg.lstsq(Pb[:, s], Yb[:, j], lapack_driver="gelsy", check_finite=False)[0]
        return out

    # -------------------------------------------------------------- predict
    def design(self, X) -> np.ndarray:
        """Design matrix of the fitted terms at inputs ``X``, shape (n, P)."""
        return design_matrix(self.input_map_.to_germ(X), self.multi_indices_, self.input_map_.families)

    def _shape(self, V):
        return V[..., 0] if self._y_1d else V

    def predict(self, X, return_std=False):
        """Mean prediction, shape (n,) or (n, m); with ``return_std`` also the bootstrap std."""
        X = np.asarray(X, dtype=float)
        X = X.reshape(-1, self.n_features_in_)
        n = X.shape[0]
        mean = np.empty((n, self.coef_.shape[1]))
        std = np.empty_like(mean) if return_std else None
        if return_std and self.bootstrap_coef_.shape[0] < 2:
            raise ValueError(f"return_std needs n_bootstrap >= 2, got {self.n_bootstrap}")
        Z = self.input_map_.to_germ(X)
        fam = self.input_map_.families
        for s in range(0, n, _CHUNK):
            Psi = design_matrix(Z[s:s + _CHUNK], self.multi_indices_, fam)
            mean[s:s + _CHUNK] = Psi @ self.coef_
            if return_std:
                draws = np.einsum("np,bpm->bnm", Psi, self.bootstrap_coef_)
                std[s:s + _CHUNK] = draws.std(axis=0, ddof=1)
        if return_std:
            return self._shape(mean), self._shape(std)
        return self._shape(mean)

    def predict_draws(self, X, n_draws=None, seed=None) -> np.ndarray:
        """Bootstrap predictions, shape (n_draws, n, m) (``m`` kept even for 1-D ``y``).

        The first ``min(n_draws, n_bootstrap)`` bootstrap coefficient sets (all by default) are
        used, so fewer than ``n_draws`` come back when ``n_bootstrap`` is smaller; ``seed`` is
        accepted for interface symmetry with the GPs and unused (the draws are fixed at fit).
        """
        B = self.bootstrap_coef_.shape[0]
        k = B if n_draws is None else min(int(n_draws), B)
        if B < 1 or k < 1:
            raise ValueError(f"draws need n_bootstrap >= 1 and n_draws >= 1, got {B} and {n_draws}")
        Psi = self.design(X)
        return np.einsum("np,bpm->bnm", Psi, self.bootstrap_coef_[:k])

    # ------------------------------------------------------------- moments
    @property
    def mean_(self) -> np.ndarray:
        """Output mean, the constant coefficient, shape (m,)."""
        return self.coef_[0]

    @property
    def variance_(self) -> np.ndarray:
        """Output variance, sum of squared non-constant coefficients, shape (m,)."""
        return np.sum(self.coef_[1:] ** 2, axis=0)
