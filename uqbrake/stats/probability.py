"""Probabilities of instability :math:`P[\\sigma > 0]` with confidence intervals.

The one place where uqbrake computes a probability of instability or its interval: the direct
Monte Carlo occurrence of a tracked family (:func:`count_probability`, used by
:func:`uqbrake.stats.mc.family_statistics`, :mod:`uqbrake.analysis.occurrence` and
:mod:`uqbrake.analysis.validation`), the probability of a surrogate over fresh inputs
(:func:`surrogate_probability`) and its scaling by a family's presence fraction
(:func:`presence_scaled`, used by :mod:`uqbrake.analysis.family_pce` and
:mod:`uqbrake.analysis.family_fit`). Other modules call these functions; none repeats a formula.

Direct Monte Carlo (``k`` of ``n`` realisations unstable, :math:`\\hat p = k/n`) gets a binomial interval:

* Wilson score interval (Wilson 1927, doi:10.1080/01621459.1927.10502953), with
  :math:`z = \\Phi^{-1}(1 - \\alpha/2)`, :math:`\\hat p = k/n`:

  .. math:: \\frac{\\hat p + z^2/2n}{1 + z^2/n}
     \\pm \\frac{z}{1 + z^2/n}\\sqrt{\\frac{\\hat p(1-\\hat p)}{n} + \\frac{z^2}{4n^2}};

* Clopper–Pearson (exact) interval (Clopper & Pearson 1934, doi:10.1093/biomet/26.4.404): the Beta quantiles
  :math:`B(\\alpha/2; k, n-k+1)` and :math:`B(1-\\alpha/2; k+1, n-k)`.

On a surrogate (:func:`surrogate_probability`), ``n_samples`` (>= 10^6 by default) i.i.d. inputs
are pushed through the mean prediction in chunks, giving :math:`\\hat p` and its sampling interval;
the surrogate's own error comes from ``n_draws`` draws of the surrogate (GP posterior or PCE
bootstrap, ``model.predict_draws``) at ``n_draw_points`` of those inputs: draw ``b`` gives the shift
:math:`\\delta_b = \\hat p_b - \\hat p_{\\text{mean}}` on the same points, and the interval of
:math:`\\delta` (its ``alpha/2`` quantiles) is added to the sampling interval in quadrature
(independent errors): :math:`\\text{half}^2 = \\text{half}_{\\text{sampling}}^2 + \\text{half}_{\\text{surrogate}}^2`
on each side.

A model with a ``probability(X)`` method (a classifier of the label, e.g.
:class:`surrogates.ClassifiedGrowthSurrogate`) gives :math:`p(x) = P[\\text{unstable} \\mid x]`
instead: :math:`\\hat p = \\frac1n \\sum_i p(x_i)`, the mean of the classifier's probabilities over
the inputs, not the fraction of inputs where the most likely label is "unstable" (which is 0 for a
label that stays random given the inputs and is unstable with probability below 1/2 everywhere).
Its sampling interval treats each input as a Bernoulli(:math:`p(x_i)`) label: the mixture has
variance :math:`\\hat p(1-\\hat p)`, so the binomial interval is taken at :math:`k = n\\hat p`
(a whole number only by chance; both interval formulas extend to real ``k``). Its surrogate error
comes from ``model.probability_draws(X, n_draws, seed)`` (posterior draws of :math:`p(x)`, shape
(n_draws, n) or (n_draws, n, m)): :math:`\\delta_b = \\overline{p_b} - \\overline{p}` over the
draw points, combined as above.

Instability means ``value > threshold`` (``threshold = 0`` by default; the CEA itself uses
:math:`\\sigma > 10^{-8}|\\lambda|`, see ``oracle.cea.UNSTABLE_TOL``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import special, stats

__all__ = [
    "ProbabilityEstimate",
    "wilson_interval",
    "clopper_pearson_interval",
    "binomial_interval",
    "count_probability",
    "mc_probability",
    "surrogate_probability",
    "presence_scaled",
    "INTERVAL_METHODS",
]

#: Binomial interval methods.
INTERVAL_METHODS = ("wilson", "clopper-pearson")


def _z(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    return float(special.ndtri(0.5 + confidence / 2.0))


def _kn(k, n, whole=True):
    k = np.asarray(k, dtype=float)
    n = np.asarray(n, dtype=float)
    if np.any(n < 1) or np.any(k < 0) or np.any(k > n):
        raise ValueError(f"need 0 <= k <= n and n >= 1, got k = {k}, n = {n}")
    if whole and (np.any(k != np.round(k)) or np.any(n != np.round(n))):
        raise ValueError(f"k and n must be whole numbers, got k = {k}, n = {n}")
    return k, n


def wilson_interval(k, n, confidence: float = 0.95, *, whole: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a binomial proportion; ``k``, ``n`` array_like (broadcast).

    ``whole=False`` accepts a real ``k`` (an expected count, :math:`n\\hat p`)."""
    k, n = _kn(k, n, whole)
    z = _z(confidence)
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z / den * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return np.clip(centre - half, 0.0, 1.0), np.clip(centre + half, 0.0, 1.0)


def clopper_pearson_interval(k, n, confidence: float = 0.95, *, whole: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Clopper–Pearson (exact) interval of a binomial proportion (``whole=False``: real ``k``)."""
    k, n = _kn(k, n, whole)
    a = 1.0 - confidence
    _z(confidence)
    with np.errstate(invalid="ignore"):
        lo = np.where(k > 0, stats.beta.ppf(a / 2, k, n - k + 1), 0.0)
        hi = np.where(k < n, stats.beta.ppf(1 - a / 2, k + 1, n - k), 1.0)
    return lo, hi


def binomial_interval(k, n, confidence: float = 0.95, method: str = "wilson", *, whole: bool = True):
    """Interval by ``method`` (one of :data:`INTERVAL_METHODS`); ``whole=False`` accepts a real ``k``."""
    if method == "wilson":
        return wilson_interval(k, n, confidence, whole=whole)
    if method == "clopper-pearson":
        return clopper_pearson_interval(k, n, confidence, whole=whole)
    raise ValueError(f"interval method must be one of {INTERVAL_METHODS}, got {method!r}")


@dataclass(frozen=True)
class ProbabilityEstimate:
    """Estimated :math:`P[\\text{value} > \\text{threshold}]` per output, with intervals.

    Attributes
    ----------
    p : ndarray, shape (m,)
    low, high : ndarray, shape (m,)
        Total interval (sampling and, for surrogates, surrogate error).
    sampling_low, sampling_high : ndarray, shape (m,)
        Binomial interval of the ``n`` samples alone.
    surrogate_low, surrogate_high : ndarray, shape (m,)
        Quantiles of the draw shifts :math:`\\delta` (``nan`` for direct MC or without draws).
    n : int
        Number of samples behind ``p``.
    confidence : float
    method : str
        Binomial interval method.
    """

    p: np.ndarray
    low: np.ndarray
    high: np.ndarray
    sampling_low: np.ndarray
    sampling_high: np.ndarray
    surrogate_low: np.ndarray
    surrogate_high: np.ndarray
    n: int
    confidence: float
    method: str

    def __post_init__(self):
        arrays = ("p", "low", "high", "sampling_low", "sampling_high", "surrogate_low", "surrogate_high")
        for name in arrays:
            object.__setattr__(self, name, np.atleast_1d(np.asarray(getattr(self, name), dtype=float)))
        shapes = {name: getattr(self, name).shape for name in arrays}
        if len(set(shapes.values())) != 1:
            raise ValueError(f"all arrays must share one shape, got {shapes}")
        if np.any(self.low > self.p + 1e-12) or np.any(self.high < self.p - 1e-12):
            raise ValueError(f"interval [{self.low}, {self.high}] does not contain p = {self.p}")

    def to_dict(self) -> dict:
        """JSON-ready dict (lists of floats)."""
        out = {k: getattr(self, k).tolist() for k in ("p", "low", "high", "sampling_low", "sampling_high",
                                                      "surrogate_low", "surrogate_high")}
        out.update(n=int(self.n), confidence=float(self.confidence), method=self.method)
        return out


def count_probability(k, n: int, *, confidence: float = 0.95, method: str = "wilson") -> ProbabilityEstimate:
    """Direct Monte Carlo estimate :math:`\\hat p = k/n` from counts, with its binomial interval.

    Parameters
    ----------
    k : int or array_like of int, shape (m,)
        Unstable realisations (e.g. of each family; a family absent from a realisation counts as
        stable there).
    n : int
        Realisations, ``n >= 1``.
    confidence : float
    method : {"wilson", "clopper-pearson"}

    Returns
    -------
    ProbabilityEstimate
        ``p``, ``low``, ``high`` of shape (m,) (``(1,)`` for a scalar ``k``); the surrogate parts are ``nan``.
    """
    k = np.asarray(k)
    lo, hi = binomial_interval(k, n, confidence, method)
    nan = np.full(k.shape, np.nan)
    return ProbabilityEstimate(k / n, lo, hi, lo, hi, nan, nan, int(n), confidence, method)


def mc_probability(values, threshold: float = 0.0, *, confidence: float = 0.95,
                   method: str = "wilson") -> ProbabilityEstimate:
    """Direct Monte Carlo estimate of :math:`P[\\text{value} > \\text{threshold}]` per column.

    Parameters
    ----------
    values : array_like, shape (n,) or (n, m)
        E.g. growth rates :math:`\\sigma` [1/s] of ``n`` realisations, or booleans (then
        ``threshold`` must stay below 1).
    """
    v = np.asarray(values, dtype=float)
    v = v.reshape(len(v), -1)
    return count_probability(np.sum(v > threshold, axis=0), v.shape[0], confidence=confidence, method=method)


def presence_scaled(estimate: ProbabilityEstimate, n_present: int, n: int) -> ProbabilityEstimate:
    """A family's probability of instability from a surrogate fitted where the family is present.

    :math:`\\hat P = (n_\\text{present}/n)\\,P[\\hat\\sigma(X) > 0]`: presence is taken from the
    training store (a family absent from a realisation counts as stable there), instability from
    the surrogate; every part of ``estimate`` (its intervals and draw shifts) is scaled alike.

    Parameters
    ----------
    estimate : ProbabilityEstimate
        :func:`surrogate_probability` of the surrogate.
    n_present, n : int
        Realisations where the family is present, and all realisations (``0 < n_present <= n``).
    """
    if not (0 < n_present <= n):
        raise ValueError(f"need 0 < n_present <= n, got n_present = {n_present}, n = {n}")
    frac = n_present / n
    e = estimate
    return ProbabilityEstimate(frac * e.p, frac * e.low, frac * e.high, frac * e.sampling_low, frac * e.sampling_high,
                               frac * e.surrogate_low, frac * e.surrogate_high, e.n, e.confidence, e.method)


def surrogate_probability(model, marginals: Sequence, *, threshold: float = 0.0, n_samples: int = 10**6,
                          seed=None, chunk_size: int = 2**16, n_draws: int = 100, n_draw_points: int = 1000,
                          confidence: float = 0.95, method: str = "wilson") -> ProbabilityEstimate:
    """:math:`P[\\hat y(X) > \\text{threshold}]` per output of a fitted surrogate, with intervals.

    Parameters
    ----------
    model : fitted regressor
        ``predict(X)`` of shape (n,) or (n, m); ``predict_draws(X, n_draws, seed)`` of shape
        (n_draws, n, m) gives the surrogate-error part (skipped with ``n_draws = 0`` or when
        the model has no such method). A model with ``probability(X)`` (shape (n,) or (n, m),
        :math:`P[\\text{unstable} \\mid x]`) is averaged instead, with ``probability_draws`` for the
        surrogate error (see the module docstring); ``threshold`` must then equal the model's own
        ``threshold`` (the classifier learnt one labelling).
    marginals : sequence of marginals with ``ppf`` (length d), or a :class:`surrogates.InputMap`
        Input distributions (independent), sampled by inverse CDF.
    threshold : float
    n_samples : int
        Monte Carlo inputs pushed through the mean prediction, ``chunk_size`` at a time.
    seed : int, Generator or None
    n_draws, n_draw_points : int
        Surrogate draws, and the number of the (first) inputs they are evaluated at.
    confidence : float
    method : {"wilson", "clopper-pearson"}

    Returns
    -------
    ProbabilityEstimate
    """
    rng = np.random.default_rng(seed)
    marginals = tuple(getattr(marginals, "marginals", marginals))  # an InputMap or a sequence
    d = len(marginals)
    n_samples, chunk_size = int(n_samples), int(chunk_size)
    if n_samples < 1 or chunk_size < 1:
        raise ValueError(f"need n_samples >= 1 and chunk_size >= 1, got {n_samples}, {chunk_size}")
    probabilistic = callable(getattr(model, "probability", None))
    if probabilistic and getattr(model, "threshold", threshold) != threshold:
        raise ValueError(f"threshold {threshold} differs from the classifier's own threshold {model.threshold}: "
                         f"its probabilities are of the labels it was fitted on")

    def inputs(count):
        U = rng.random((count, d))
        return np.column_stack([np.asarray(m.ppf(U[:, j]), dtype=float) for j, m in enumerate(marginals)])

    def per_point(X):
        """Per-input instability, shape (len(X), m): p(x) or the 0/1 indicator of the mean prediction."""
        if probabilistic:
            return np.asarray(model.probability(X), dtype=float).reshape(len(X), -1)
        return (np.asarray(model.predict(X), dtype=float).reshape(len(X), -1) > threshold).astype(float)

    k = None
    X_draw = None
    done = 0
    while done < n_samples:
        c = min(chunk_size, n_samples - done)
        X = inputs(c)
        if X_draw is None:
            X_draw = X[: min(int(n_draw_points), c)]
        kc = np.sum(per_point(X), axis=0)
        k = kc if k is None else k + kc
        done += c
    if probabilistic:
        k = np.clip(k, 0.0, float(n_samples))  # round-off of a sum of probabilities
    p = k / n_samples
    s_lo, s_hi = binomial_interval(k, n_samples, confidence, method, whole=not probabilistic)
    d_lo = np.full(p.shape, np.nan)
    d_hi = np.full(p.shape, np.nan)
    lo, hi = s_lo, s_hi
    draw_name = "probability_draws" if probabilistic else "predict_draws"
    if int(n_draws) > 0 and hasattr(model, draw_name):
        draws = np.asarray(getattr(model, draw_name)(X_draw, int(n_draws), rng), dtype=float)
        draws = draws.reshape(draws.shape[0], X_draw.shape[0], -1)
        base = np.mean(per_point(X_draw), axis=0)
        delta = np.mean(draws if probabilistic else draws > threshold, axis=1) - base
        a = 1.0 - confidence
        d_lo, d_hi = np.quantile(delta, a / 2, axis=0), np.quantile(delta, 1 - a / 2, axis=0)
        lo = np.clip(p - np.hypot(p - s_lo, np.maximum(-d_lo, 0.0)), 0.0, 1.0)
        hi = np.clip(p + np.hypot(s_hi - p, np.maximum(d_hi, 0.0)), 0.0, 1.0)
    return ProbabilityEstimate(p, lo, hi, s_lo, s_hi, d_lo, d_hi, n_samples, confidence, method)
