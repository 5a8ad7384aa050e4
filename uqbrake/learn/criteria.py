"""What active learning decides with: the learning function, the next batch, the estimate and its
interval, and when to stop. Pure functions of arrays.

A surrogate of a limit state ``g`` (unstable where ``g > 0``) gives, at every point of a fixed Monte
Carlo population, a mean ``m`` and a standard deviation ``s``. The sign of ``g`` there is uncertain
by the misclassification probability :math:`\\Phi(-|m|/s)`; the learning function of AK-MCS
(Echard, Gayton and Lemaire 2011) is :math:`U = |m| / s`, the next point the one of least ``U``.
The estimate is the share of the population with ``m > 0``; its surrogate error is bracketed by the
shares with ``m - z s > 0`` and ``m + z s > 0``, its sampling error by the binomial (Wilson) interval
of the population size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr

from uqbrake.stats.probability import wilson_interval

__all__ = ["learning_function", "misclassification", "next_batch", "LearnedProbability", "learned_probability",
           "StopRule", "stop_reason"]


def learning_function(mean, std) -> np.ndarray:
    """AK-MCS's :math:`U = |m|/s`, shape of ``mean``; ``inf`` where ``s = 0`` (the sign is known)."""
    m = np.abs(np.asarray(mean, float))
    s = np.asarray(std, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(s > 0, m / np.where(s > 0, s, 1.0), np.inf)
    return u


def misclassification(mean, std) -> np.ndarray:
    """Probability :math:`\\Phi(-U)` that the surrogate's sign at a point is wrong [-]."""
    return ndtr(-learning_function(mean, std))


def next_batch(u: np.ndarray, points: np.ndarray, k: int, exclude: np.ndarray | None = None,
               min_distance: float | None = None) -> np.ndarray:
    """The ``k`` population points to run next: least ``U`` first, each at least ``min_distance``
    from the ones already taken (so a batch for ``k`` workers does not pile onto one spot).

    Parameters
    ----------
    u : ndarray, shape (N,)
        Learning function at the population.
    points : ndarray, shape (N, d)
        The population in the unit cube (distances are measured there).
    k : int
        Batch size (>= 1).
    exclude : ndarray of int, optional
        Population indices already run (never chosen again).
    min_distance : float, optional
        Default ``0.5 / N^(1/d)``, half the mean spacing of the population.

    Returns
    -------
    ndarray of int, shape (<= k,)
        Population indices, in the order chosen; fewer than ``k`` only where fewer remain.
    """
    if k < 1:
        raise ValueError(f"batch size must be at least 1, got {k}")
    u = np.asarray(u, float)
    P = np.asarray(points, float)
    n, d = P.shape
    if u.shape != (n,):
        raise ValueError(f"u has shape {u.shape}, expected ({n},) (one value per population point)")
    r = 0.5 / n ** (1.0 / d) if min_distance is None else float(min_distance)
    free = np.ones(n, dtype=bool)
    if exclude is not None and len(exclude):
        free[np.asarray(exclude, dtype=np.int64)] = False
    order = np.argsort(u, kind="stable")
    taken: list[int] = []
    for i in order:
        if len(taken) == k:
            break
        if not free[i]:
            continue
        if taken and np.min(np.linalg.norm(P[taken] - P[i], axis=1)) < r:
            continue
        taken.append(int(i))
    if len(taken) < k:  # too few far enough apart: fill with the next least U
        rest = [int(i) for i in order if free[i] and int(i) not in taken]
        taken.extend(rest[:k - len(taken)])
    return np.asarray(taken, dtype=np.int64)


@dataclass(frozen=True)
class LearnedProbability:
    """P[g > 0] on a population from a surrogate, with its two errors.

    Attributes
    ----------
    p : float
        Share of the population with surrogate mean above zero.
    surrogate_low, surrogate_high : float
        Shares with ``m - z s > 0`` and ``m + z s > 0`` (``z`` = ``z``): the surrogate's bracket.
    sampling_low, sampling_high : float
        Wilson interval of ``p`` for the population size at the same confidence.
    low, high : float
        The two combined: ``surrogate_low``'s sampling lower bound and ``surrogate_high``'s upper one.
    n_population : int
    z : float
    """

    p: float
    surrogate_low: float
    surrogate_high: float
    sampling_low: float
    sampling_high: float
    low: float
    high: float
    n_population: int
    z: float

    @property
    def surrogate_half_width(self) -> float:
        """Half the surrogate bracket [-]."""
        return 0.5 * (self.surrogate_high - self.surrogate_low)


def learned_probability(mean, std, z: float = 1.96) -> LearnedProbability:
    """:class:`LearnedProbability` of the surrogate ``(mean, std)`` at the population, shape (N,) each."""
    m = np.asarray(mean, float)
    s = np.asarray(std, float)
    n = m.size
    if n == 0:
        raise ValueError("the population is empty")
    k = np.array([np.sum(m > 0), np.sum(m - z * s > 0), np.sum(m + z * s > 0)])
    low, high = wilson_interval(k, n, confidence=2.0 * float(ndtr(z)) - 1.0)
    return LearnedProbability(p=k[0] / n, surrogate_low=k[1] / n, surrogate_high=k[2] / n,
                              sampling_low=float(low[0]), sampling_high=float(high[0]),
                              low=float(low[1]), high=float(high[2]), n_population=n, z=z)


@dataclass(frozen=True)
class StopRule:
    """When active learning stops.

    Attributes
    ----------
    budget : int
        Oracle runs at most (the initial design included).
    target : float
        Stop once the surrogate bracket's half-width is at most ``target`` (absolute, in P) ...
    min_u : float
        ... and the least learning function at the population is at least ``min_u`` (AK-MCS: 2),
        or the bracket is within target on its own for ``patience`` rounds in a row.
    patience : int
    """

    budget: int
    target: float = 0.005
    min_u: float = 2.0
    patience: int = 2


def stop_reason(rule: StopRule, n_runs: int, estimate: LearnedProbability, u_min: float, seen_both: bool,
                calm_rounds: int) -> str | None:
    """Why to stop now, or ``None`` to go on.

    Never stops on accuracy before both signs of ``g`` have been seen among the runs (an initial
    design with no unstable point says nothing about the boundary); only the budget stops it then.

    Parameters
    ----------
    rule : StopRule
    n_runs : int
        Oracle runs so far.
    estimate : LearnedProbability
    u_min : float
        Least learning function over the population points not yet run.
    seen_both : bool
        Whether the runs hold at least one point of each sign.
    calm_rounds : int
        Rounds in a row, this one included, whose bracket was within target.

    Returns
    -------
    str or None
    """
    if n_runs >= rule.budget:
        return f"budget: {n_runs} runs of {rule.budget}"
    if not seen_both:
        return None
    if estimate.surrogate_half_width <= rule.target and (u_min >= rule.min_u or calm_rounds >= rule.patience):
        return (f"converged: surrogate half-width {estimate.surrogate_half_width:.4g} <= {rule.target:g}, "
                f"least U {u_min:.3g}")
    return None
