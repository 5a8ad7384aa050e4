"""Second remedy for the kink at onset: classify stable/unstable, regress the growth rate per side.

The growth rate :math:`\\sigma(x)` of a mode that couples is smooth on each side of the onset
surface but has a square-root kink across it. :class:`ClassifiedGrowthSurrogate`

1. fits a classifier of :math:`1[\\sigma > \\text{threshold}]`;
2. on the unstable samples fits a regressor of :math:`\\sigma^2` (which grows linearly, not like a
   square root, away from the onset) and predicts :math:`\\sqrt{\\max(\\hat{\\sigma^2}, 0)}`;
3. on the stable samples fits a regressor of :math:`\\sigma` (zero for undamped models, negative
   and smooth with damping);

and predicts with the side the classifier picks. Unlike :mod:`.coupling`, it needs no pairing of
the two coupling eigenvalues, only the growth rate of the family.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, clone

from surrogates.draws import gaussian_draws

__all__ = ["ClassifiedGrowthSurrogate"]

# Fewer samples than this on one side: that side is predicted by the constant mean of its samples.
_MIN_SIDE = 5
# Upper bound of the default classifier's latent variance (see _default_classifier).
_MAX_AMPLITUDE = 25.0
#: Above this many training points the default classifier is the torch Laplace classifier
#: (:class:`surrogates.gpc_torch.LaplaceGPClassifier`: the same model, hyperparameters learned on a
#: subset; scikit-learn's took 213 s for 2000 points), at or below it scikit-learn's (faster for one
#: small fit, and exactly the same model).
TORCH_CLASSIFIER_ABOVE = 500


class ClassifiedGrowthSurrogate(RegressorMixin, BaseEstimator):
    """Growth rate from a stable/unstable classifier and one regressor per side.

    Parameters
    ----------
    regressor : regressor
        Cloned for each side (e.g. :class:`~surrogates.gp.GPRegressor`).
    classifier : classifier or None
        Any scikit-learn classifier; ``None`` uses a Gaussian-process classifier with an
        anisotropic Matérn-5/2 kernel on inputs scaled to the training box: scikit-learn's up to
        :data:`TORCH_CLASSIFIER_ABOVE` training points, :class:`~surrogates.gpc_torch.LaplaceGPClassifier`
        above.
    threshold : float
        :math:`\\sigma > \\text{threshold}` is unstable [1/s].
    prefit : bool
        ``classifier`` is already fitted to these labels (e.g. one column of a batch fitted for every
        family of a study, :class:`~surrogates.gpc_torch.OutputClassifier`) and is used as given;
        its ``labels_``, when it has them, must equal the labels ``fit`` gets.

    Attributes
    ----------
    classifier_, unstable_regressor_, stable_regressor_ : fitted estimators (``None`` for a side
        with fewer than 5 samples; then ``unstable_constant_`` / ``stable_constant_`` is used).
    """

    def __init__(self, regressor, classifier=None, threshold=0.0, prefit=False):
        self.regressor = regressor
        self.classifier = classifier
        self.threshold = threshold
        self.prefit = prefit

    def _default_classifier(self, d, n=0):
        if n > TORCH_CLASSIFIER_ABOVE:
            from surrogates.gpc_torch import LaplaceGPClassifier

            return LaplaceGPClassifier(random_state=0)
        from sklearn.gaussian_process import GaussianProcessClassifier
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import MinMaxScaler

        # latent amplitude at most 5^2: a std of 5 already spans probabilities from 0.7 % to 99.3 %
        # within one std; larger amplitudes only arise on separable data, where the Laplace
        # posterior variance does not shrink at saturated points and E[sigmoid(f)] drifts back to
        # 1/2 away from the boundary (label 1[x0 > 0.3] on U(0, 1)^2, 100 points: mean
        # probability 0.54 with the bound 1e4, 0.68 with 25; exact 0.70)
        kernel = ConstantKernel(1.0, (1e-2, _MAX_AMPLITUDE)) * Matern(np.full(d, 0.3), (1e-3, 1e2), nu=2.5)
        return make_pipeline(MinMaxScaler(), GaussianProcessClassifier(kernel, random_state=0))

    def fit(self, X, sigma, unstable=None):
        """Fit at inputs ``X`` (shape (n, d)) to growth rates ``sigma`` (shape (n,)) [1/s].

        ``unstable`` (bool, shape (n,)), when given, are the labels the classifier learns (e.g. the
        CEA's own flag :math:`\\sigma > 10^{-8}|\\lambda|`, which matters for undamped models whose
        stable side is :math:`\\sigma = 0` up to round-off); default ``sigma > threshold``.
        A ``nan`` growth rate marks a sample the classifier learns but no regressor sees (e.g. a
        tracked mode absent from that realisation, labelled stable); it must not be labelled unstable.
        """
        X = np.asarray(X, dtype=float)
        s = np.asarray(sigma, dtype=float).ravel()
        if X.ndim != 2 or X.shape[0] != s.shape[0]:
            raise ValueError(f"X must have shape (n, d) with n = len(sigma) = {s.shape[0]}, got {X.shape}")
        if unstable is None:
            unstable = s > self.threshold
        else:
            unstable = np.asarray(unstable, dtype=bool).ravel()
            if unstable.shape != s.shape:
                raise ValueError(f"unstable must have shape {s.shape}, got {unstable.shape}")
        known = np.isfinite(s)
        if np.any(unstable & ~known):
            raise ValueError(f"{int(np.sum(unstable & ~known))} samples are labelled unstable but have no finite "
                             f"growth rate")
        if not np.all(np.isfinite(X)):
            raise ValueError("X must be finite")
        self.n_features_in_ = X.shape[1]
        self.n_labels_, self.n_unstable_ = int(unstable.size), int(unstable.sum())
        self.classifier_ = None
        self.constant_label_ = None
        if unstable.all() or not unstable.any():
            self.constant_label_ = bool(unstable[0])
        elif self.prefit:
            if self.classifier is None:
                raise ValueError("prefit=True needs a fitted classifier")
            given = getattr(self.classifier, "labels_", None)
            if given is not None and not np.array_equal(np.asarray(given, bool), unstable):
                raise ValueError(f"the prefit classifier was fitted to other labels ({int(np.sum(given))} unstable of "
                                 f"{np.size(given)}) than these ({int(unstable.sum())} of {unstable.size})")
            self.classifier_ = self.classifier
        else:
            clf = self.classifier if self.classifier is not None else self._default_classifier(X.shape[1], X.shape[0])
            self.classifier_ = clone(clf).fit(X, unstable)
        self.unstable_regressor_ = self.stable_regressor_ = None
        stable = ~unstable & known
        self.unstable_constant_ = float(np.mean(s[unstable] ** 2)) if unstable.any() else 0.0
        self.stable_constant_ = float(np.mean(s[stable])) if stable.any() else 0.0
        if unstable.sum() >= _MIN_SIDE:
            self.unstable_regressor_ = clone(self.regressor).fit(X[unstable], s[unstable] ** 2)
        if stable.sum() >= _MIN_SIDE:
            self.stable_regressor_ = clone(self.regressor).fit(X[stable], s[stable])
        return self

    def predict_unstable(self, X) -> np.ndarray:
        """Classifier's stable/unstable decision, bool, shape (n,)."""
        X = np.asarray(X, dtype=float).reshape(-1, self.n_features_in_)
        if self.classifier_ is None:
            return np.full(X.shape[0], self.constant_label_)
        return np.asarray(self.classifier_.predict(X), dtype=bool)

    def predict(self, X):
        """Growth rate, shape (n,) [1/s]: above ``threshold`` exactly where the classifier says unstable."""
        X = np.asarray(X, dtype=float).reshape(-1, self.n_features_in_)
        return self._growth(X, self.predict_unstable(X))

    def latent_draws(self, X, n_draws=100, seed=None) -> np.ndarray:
        """Joint posterior draws of the Gaussian-process classifier's latent function, shape (n_draws, n).

        Positive means unstable (the classifier's ``predict`` is the sign of the latent mean).
        From the Laplace approximation scikit-learn's binary ``GaussianProcessClassifier`` fits
        (Rasmussen & Williams 2006, Algorithm 3.2): mean :math:`K_*^T(t - \\pi)`, covariance
        :math:`K_{**} - V^T V` with :math:`V = L^{-1} W^{1/2} K_*`. Works for the default classifiers
        (a pipeline ending in a binary ``GaussianProcessClassifier``, or a classifier with
        ``latent_posterior(X, full_cov=True)`` such as :class:`~surrogates.gpc_torch.LaplaceGPClassifier`);
        with one label in training the draws are that label's sign without spread.

        Raises
        ------
        TypeError
            The classifier is not a (pipeline ending in a) binary Gaussian-process classifier.
        """
        from scipy import linalg

        X = np.asarray(X, dtype=float).reshape(-1, self.n_features_in_)
        if self.classifier_ is None:
            return np.full((int(n_draws), X.shape[0]), 1.0 if self.constant_label_ else -1.0)
        clf, Xt = self.classifier_, X
        if hasattr(clf, "latent_posterior"):
            mean, cov = clf.latent_posterior(X, full_cov=True)
            sign = 1.0 if bool(clf.classes_[1]) else -1.0
            return sign * gaussian_draws(mean, cov, int(n_draws), np.random.default_rng(seed))
        if hasattr(clf, "steps"):
            Xt = clf[:-1].transform(X) if len(clf.steps) > 1 else X
            clf = clf[-1]
        base = getattr(clf, "base_estimator_", None)
        if base is None or not hasattr(base, "W_sr_"):
            raise TypeError(f"latent draws need a binary GaussianProcessClassifier, got {type(clf).__name__}")
        sign = 1.0 if bool(clf.classes_[1]) else -1.0
        Ks = base.kernel_(base.X_train_, Xt)
        mean = Ks.T @ (base.y_train_ - base.pi_)
        V = linalg.solve_triangular(base.L_, base.W_sr_[:, None] * Ks, lower=True)
        cov = base.kernel_(Xt) - V.T @ V
        return sign * gaussian_draws(mean, cov, int(n_draws), np.random.default_rng(seed))

    def probability(self, X) -> np.ndarray:
        """Probability of instability :math:`P[\\text{unstable} \\mid x]` from the classifier, shape (n,).

        The classifier's ``predict_proba`` of the unstable class; for the default Gaussian-process
        classifier that is the posterior mean :math:`E[\\varsigma(f(x))]` of the logistic link of
        the latent function (scikit-learn's probit approximation of the integral). Unlike
        :meth:`predict_unstable` (the sign of the latent mean) it does not round a label that stays
        random given ``x`` (e.g. i.i.d. roughness that is not an input) to 0 or 1. With one label in
        training it is that label, 0.0 or 1.0.
        """
        X = np.asarray(X, dtype=float).reshape(-1, self.n_features_in_)
        if self.classifier_ is None:
            return np.full(X.shape[0], 1.0 if self.constant_label_ else 0.0)
        classes = [bool(c) for c in self.classifier_.classes_]
        return np.asarray(self.classifier_.predict_proba(X), dtype=float)[:, classes.index(True)]

    def probability_draws(self, X, n_draws=100, seed=None) -> np.ndarray:
        """Posterior draws of :math:`P[\\text{unstable} \\mid x]`, shape (n_draws, n): each
        :meth:`latent_draws` draw pushed through the logistic link the classifier was fitted with.

        Their mean over draws tends to the exact posterior mean :math:`E[\\varsigma(f)]`, of which
        :meth:`probability` is scikit-learn's probit approximation (within 0.01 in
        ``tests/test_classified_probability.py``). Raises ``TypeError`` like :meth:`latent_draws`.

        With one label in training (:math:`k = 0` or :math:`k = n` of :math:`n` unstable) there is
        no classifier; each draw is then a rate constant in ``x`` from the Jeffreys posterior
        :math:`\\mathrm{Beta}(k + 1/2, n - k + 1/2)`: ``n`` labels alike bound the rate, they do not
        make it 0 or 1 (while :meth:`probability` stays the label, :math:`k/n`).
        """
        from scipy.special import expit

        if self.classifier_ is None:
            X = np.asarray(X, dtype=float).reshape(-1, self.n_features_in_)
            k, n = self.n_unstable_, self.n_labels_
            rate = np.random.default_rng(seed).beta(k + 0.5, n - k + 0.5, size=int(n_draws))
            return np.repeat(rate[:, None], X.shape[0], axis=1)
        return expit(self.latent_draws(X, n_draws, seed))

    def predict_draws(self, X, n_draws=100, seed=None) -> np.ndarray:
        """Draws of the growth rate, shape (n_draws, n, 1) [1/s].

        Draw ``b`` at ``x`` is unstable with probability :math:`\\varsigma(f_b(x))`, a Bernoulli
        draw of the label given the ``b``-th :meth:`probability_draws` draw (uniforms from the same
        generator, after the latent draws), and takes its value from that side's mean regression.
        So the fraction of unstable draws at ``x`` tends to the probability of instability,
        not to 0 or 1 as the sign of the latent function would give where the label stays random.
        """
        X = np.asarray(X, dtype=float).reshape(-1, self.n_features_in_)
        rng = np.random.default_rng(seed)
        p = self.probability_draws(X, n_draws, rng)
        up = rng.random(p.shape) < p
        up_all = np.ones(X.shape[0], bool)
        sq = self._growth(X, up_all)
        st = self._growth(X, ~up_all)
        return np.where(up, sq[None, :], st[None, :])[..., None]

    def _growth(self, X, up):
        out = np.empty(X.shape[0])
        if up.any():
            sq = (self.unstable_regressor_.predict(X[up]) if self.unstable_regressor_ is not None
                  else np.full(up.sum(), self.unstable_constant_))
            # keep the side's sign: an unstable point never drops to the threshold or below
            out[up] = np.maximum(np.sqrt(np.maximum(np.ravel(sq), 0.0)), np.nextafter(self.threshold, np.inf))
        if (~up).any():
            st = (self.stable_regressor_.predict(X[~up]) if self.stable_regressor_ is not None
                  else np.full((~up).sum(), self.stable_constant_))
            out[~up] = np.minimum(np.ravel(st), self.threshold)
        return out
