r"""A design-based check of a learned P: random runs held out of the fit.

The surrogate's bracket on P (:func:`uqbrake.learn.criteria.learned_probability`) is only as good
as the surrogate's own error model: a Gaussian process that has not seen part of the boundary, or
one fitted to a margin whose sign is not a smooth function of the inputs, can be confidently wrong
there, and its narrow bracket then misses the truth. An *audit* is a simple random sample of the
population's points not yet run, run by the oracle and never shown to the surrogate. The
population's unrun points fall into two strata by the surrogate's predicted sign; the audit's share
of unstable runs in each stratum estimates that stratum's unstable share (post-stratification), so

.. math::

    \hat P = \frac{1}{N}\Big(\sum_{\text{runs}} y + \sum_{s} \big(k_s + (N_s - n_s)\,k_s/n_s\big)\Big),

with ``N`` the population, ``N_s`` its unrun points predicted ``s``, ``n_s`` of them audited,
``k_s`` of those unstable. Where the surrogate is right, ``k_1 = n_1``, ``k_0 = 0`` and the estimate
is the surrogate's; where its prediction says nothing about the sign, both strata's shares are the
event's and the estimate is the audit's plain share; in between it is corrected by what the audit
saw. Its interval needs no surrogate error model: the normal interval of the post-stratified
estimator, each stratum's share taken as Agresti and Coull's :math:`(k_s + z^2/2)/(n_s + z^2)` in
its centre and its variance (so a stratum whose audit saw no error, or no audit run at all, still
counts), and the population's own sampling variance :math:`\hat P(1 - \hat P)/N` added. Its
coverage is checked by repetition in the tests for right, biased, blind and coin-toss surrogates.
With few audit runs that interval is wide (under +-0.2 on average there, for 20 runs at P = 0.3):
it is the price of not trusting the surrogate, and a surrogate bracket outside it is contradicted by the audit.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from scipy.special import ndtri

from uqbrake.stats.probability import wilson_interval

__all__ = ["AuditedProbability", "audited_probability", "audit_sample"]


@dataclass(frozen=True)
class AuditedProbability:
    """P on a population from a surrogate corrected by a random audit, with a design-based interval.

    Attributes
    ----------
    p : float
        The post-stratified estimate (module docstring).
    low, high : float
        Its interval at ``confidence`` (strata and population sampling; module docstring).
    n_audit : int
        Audit runs with a result.
    misclassified : int
        Audit runs whose sign the surrogate predicted wrong.
    majority_misclassified : int
        Audit runs a call of every run by the audit's majority sign gets wrong (what a surrogate
        that has learnt nothing scores); :attr:`no_better_than_majority` compares the two.
    misclassification_low, misclassification_high : float
        Wilson interval of the surrogate's misclassification rate on unrun points.
    predicted_unstable, predicted_stable : tuple of int
        ``(N_s, n_s, k_s)`` per stratum: unrun points predicted so, audited, audited unstable.
    surrogate_p, surrogate_low, surrogate_high : float
        The audited surrogate's estimate and combined interval.
    consistent : bool
        Whether the surrogate's interval overlaps the audit's.
    confidence : float
    """

    p: float
    low: float
    high: float
    n_audit: int
    misclassified: int
    majority_misclassified: int
    misclassification_low: float
    misclassification_high: float
    predicted_unstable: tuple
    predicted_stable: tuple
    surrogate_p: float
    surrogate_low: float
    surrogate_high: float
    consistent: bool
    confidence: float

    @property
    def no_better_than_majority(self) -> bool:
        """Whether the surrogate got some audit runs wrong and at least as many as calling them all
        by their majority sign: then its P is no better informed than a share of random runs."""
        return 0 < self.misclassified >= self.majority_misclassified

    def to_dict(self) -> dict:
        return {**asdict(self), "no_better_than_majority": self.no_better_than_majority}


def audit_sample(population: int, run: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """``k`` population indices drawn uniformly without replacement among those not in ``run``
    (fewer where fewer remain), shape (<= k,)."""
    if k < 0:
        raise ValueError(f"audit size must be non-negative, got {k}")
    free = np.setdiff1d(np.arange(int(population)), np.asarray(run, dtype=np.int64))
    if k == 0 or free.size == 0:
        return np.zeros(0, dtype=np.int64)
    return np.sort(rng.choice(free, size=min(k, free.size), replace=False)).astype(np.int64)


def audited_probability(predicted, run, run_unstable, audit, audit_unstable, *, surrogate=None,
                        confidence: float = 0.95) -> AuditedProbability:
    """The audit-corrected P and its interval (module docstring).

    Parameters
    ----------
    predicted : array_like of bool, shape (N,)
        The surrogate's predicted sign ("unstable") at every population point, from the fit to the
        ``run`` points only (the audit's points held out).
    run : array_like of int, shape (r,)
        Population indices run for the fit.
    run_unstable : array_like of bool, shape (r,)
        The event's flag there.
    audit : array_like of int, shape (n,)
        Population indices of the audit (a simple random sample of the points not in ``run``).
    audit_unstable : array_like of bool, shape (n,)
    surrogate : LearnedProbability, optional
        The audited surrogate's estimate (for :attr:`AuditedProbability.consistent`); default the
        share of ``predicted``, with no interval of its own.
    confidence : float
        Of the interval.

    Returns
    -------
    AuditedProbability
    """
    f = np.asarray(predicted, bool)
    N = f.size
    run = np.asarray(run, dtype=np.int64)
    audit = np.asarray(audit, dtype=np.int64)
    y_run = np.asarray(run_unstable, bool)
    y_a = np.asarray(audit_unstable, bool)
    if run.shape != y_run.shape or audit.shape != y_a.shape:
        raise ValueError(f"run {run.shape} and audit {audit.shape} indices need flags of the same shapes, "
                         f"got {y_run.shape} and {y_a.shape}")
    if N == 0:
        raise ValueError("the population is empty")
    both = np.intersect1d(run, audit).size
    if both:
        raise ValueError(f"{both} audit points were also run for the fit; "
                         "an audit must be held out of the fit")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    z = float(ndtri(0.5 + 0.5 * confidence))
    unrun = np.ones(N, dtype=bool)
    unrun[run] = False
    known = float(np.sum(y_run))
    est, centre, var = known, known, 0.0
    strata = {}
    for s in (True, False):
        N_s = int(np.sum(unrun & (f == s)))
        inside = f[audit] == s
        n_s, k_s = int(np.sum(inside)), int(np.sum(y_a[inside]))
        rest = N_s - n_s
        share = (k_s + 0.5 * z * z) / (n_s + z * z)           # Agresti-Coull
        est += k_s + rest * (k_s / n_s if n_s else float(s))
        centre += k_s + rest * share
        var += rest * rest * share * (1.0 - share) / (n_s + z * z)
        strata[s] = (N_s, n_s, k_s)
    p, c = est / N, centre / N
    half = z * np.sqrt(var / (N * N) + c * (1.0 - c) / N)
    low, high = max(0.0, c - half), min(1.0, c + half)
    wrong = int(np.sum(f[audit] != y_a))
    if audit.size:
        m_lo, m_hi = (float(x) for x in wilson_interval(wrong, audit.size, confidence))
    else:
        m_lo, m_hi = 0.0, 1.0
    if surrogate is None:
        s_p = float(np.mean(f))
        s_lo = s_hi = s_p
    else:
        s_p, s_lo, s_hi = float(surrogate.p), float(surrogate.low), float(surrogate.high)
    k_a = int(np.sum(y_a))
    return AuditedProbability(p=p, low=low, high=high, n_audit=int(audit.size), misclassified=wrong,
                              majority_misclassified=min(k_a, int(audit.size) - k_a),
                              misclassification_low=m_lo, misclassification_high=m_hi,
                              predicted_unstable=strata[True], predicted_stable=strata[False],
                              surrogate_p=s_p, surrogate_low=s_lo, surrogate_high=s_hi,
                              consistent=not (s_hi < low or s_lo > high), confidence=float(confidence))
