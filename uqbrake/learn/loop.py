"""Active learning of P[g > 0] on a fixed Monte Carlo population (AK-MCS, batched).

The population is a set of input points in the unit cube; the oracle is asked only at points of it
the loop chooses. Start from a space-filling subset (greedy maximin), fit a Gaussian process of the
limit state ``g`` at the points run so far, evaluate its mean and spread at the whole population,
choose the next batch where the learning function :math:`U = |m|/s` is least
(:func:`uqbrake.learn.criteria.next_batch`), run it, and repeat until
:func:`uqbrake.learn.criteria.stop_reason` says why to stop. Every round is kept with the points it
chose and why, so a store can record them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from uqbrake.learn.audit import AuditedProbability, audit_sample, audited_probability
from uqbrake.learn.criteria import (LearnedProbability, StopRule, learned_probability, learning_function, next_batch,
                                    stop_reason)

__all__ = ["maximin_subset", "warp", "warp_scale", "WARP_RATIO", "gp_limit_state", "gp_classifier_limit_state",
           "pce_limit_state", "SURROGATES", "series_system", "LearnRound", "LearnResult", "active_learning"]


def maximin_subset(points: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """``k`` population indices spread over the cube: a random first point, then each next one the
    farthest from those taken (greedy maximin), shape (k,)."""
    P = np.asarray(points, float)
    n = P.shape[0]
    if not 1 <= k <= n:
        raise ValueError(f"initial design size must be between 1 and the population size {n}, got {k}")
    taken = [int(rng.integers(n))]
    dist = np.linalg.norm(P - P[taken[0]], axis=1)
    for _ in range(k - 1):
        i = int(np.argmax(dist))
        taken.append(i)
        dist = np.minimum(dist, np.linalg.norm(P - P[i], axis=1))
    return np.asarray(taken, dtype=np.int64)


#: ratio of the two sides' median ``|g|`` beyond which the GP learns the warped limit state
WARP_RATIO = 10.0


def warp(y: np.ndarray, scale: float) -> np.ndarray:
    """:math:`\\operatorname{asinh}(g/s)`: odd, monotone, analytic, linear near zero (so smooth
    through the boundary) and logarithmic far from it, so that a limit state whose two
    sides differ in scale by orders of magnitude (a pair's discriminant: gaps squared on the stable
    side, growth times frequency on the unstable one) does not leave one side flat to the GP."""
    y = np.asarray(y, float)
    return np.arcsinh(y / scale)


def warp_scale(y: np.ndarray, ratio: float = WARP_RATIO) -> float | None:
    """The scale of :func:`warp` for the runs ``y``: the median ``|g|`` of the side with the smaller
    one, where the two sides' medians differ by more than ``ratio``; ``None`` (no warp) otherwise,
    or while one side has no run."""
    y = np.asarray(y, float)
    pos, neg = np.abs(y[y > 0]), np.abs(y[y < 0])
    if pos.size == 0 or neg.size == 0:
        return None
    a, b = float(np.median(pos)), float(np.median(neg))
    return min(a, b) if max(a, b) > ratio * min(a, b) else None


def gp_limit_state(X: np.ndarray, y: np.ndarray, rng: np.random.Generator):
    """A Gaussian process of the limit state, warped (:func:`warp`, :func:`warp_scale`) where its two
    sides differ in scale by more than :data:`WARP_RATIO` (:class:`surrogates.gp.GPRegressor`,
    Matérn 5/2 ARD), fitted at ``X`` (n, d), ``y`` (n,); returns ``predict(Xs) -> (mean, std)`` of
    its latent function (the sign is ``g``'s)."""
    import warnings

    from sklearn.exceptions import ConvergenceWarning

    from surrogates.gp import GPRegressor

    with warnings.catch_warnings():  # a bound reached by a length scale is expected on few points
        warnings.simplefilter("ignore", ConvergenceWarning)
        scale = warp_scale(y)
        gp = GPRegressor(n_restarts_optimizer=2, random_state=rng).fit(X, y if scale is None else warp(y, scale))

    def predict(Xs):
        m, s = gp.predict(Xs, return_std=True)
        return np.asarray(m, float).ravel(), np.asarray(s, float).ravel()

    return predict


def gp_classifier_limit_state(X: np.ndarray, y: np.ndarray, rng: np.random.Generator):
    """A Gaussian-process classifier of the sign of ``g`` (:class:`surrogates.gpc_torch.LaplaceGPClassifier`,
    Laplace, logistic link): ``predict(Xs) -> (mean, std)`` of its latent function, positive on the
    unstable side; only the signs of ``y`` are used, so it serves where no smooth margin exists, and
    its bracket narrows slowly (labels say less than margins). Until both signs have been seen it is
    the GP regression of ``y`` (:func:`gp_limit_state`), which explores where it knows least."""
    labels = np.asarray(y, float) > 0
    if labels.all() or not labels.any():
        return gp_limit_state(X, y, rng)
    from surrogates.gpc_torch import LaplaceGPClassifier

    clf = LaplaceGPClassifier(random_state=int(rng.integers(2**31 - 1))).fit(X, labels)

    def predict(Xs):
        m, v = clf.latent_posterior(Xs)
        return np.asarray(m, float).ravel(), np.sqrt(np.maximum(np.asarray(v, float).ravel(), 0.0))

    return predict


def pce_limit_state(marginals, to_inputs: Callable[[np.ndarray], np.ndarray], max_degree: int = 4,
                    n_bootstrap: int = 30):
    """A factory of sparse-PCE surrogates of the (warped, as :func:`gp_limit_state`) limit state on the
    inputs' own orthonormal polynomials (:class:`surrogates.pce.PCERegressor`, ``basis="native"``);
    the spread is that of ``n_bootstrap`` refits. ``to_inputs`` maps the learner's points back to
    the physical inputs the marginals describe.

    Returns
    -------
    callable
        ``fit(X, y, rng) -> predict``, ``predict(Xs) -> (mean, std)``.
    """
    from surrogates.pce import PCERegressor

    def fit(X, y, rng):
        scale = warp_scale(y)
        yy = y if scale is None else warp(y, scale)
        n = len(yy)
        deg = int(max(1, min(max_degree, n // (2 * X.shape[1]) + 1)))  # no more terms than the runs carry
        pce = PCERegressor(marginals, max_degree=deg, n_bootstrap=n_bootstrap, basis="native",
                           random_state=int(rng.integers(2**31 - 1))).fit(to_inputs(X), yy)

        def predict(Xs):
            m, sd = pce.predict(to_inputs(Xs), return_std=True)
            return np.asarray(m, float).ravel(), np.asarray(sd, float).ravel()

        return predict

    return fit


#: the surrogates of the limit state :func:`active_learning` takes by name
SURROGATES = {"gp": gp_limit_state, "classifier": gp_classifier_limit_state}


def series_system(means: np.ndarray, stds: np.ndarray) -> tuple:
    """The series system of component surrogates (AK-SYS, Fauriat and Gayton 2014): unstable where any
    component is, so its mean is the largest component mean and its spread that component's.

    Parameters
    ----------
    means, stds : ndarray, shape (c, N)
        Each component's surrogate mean and standard deviation at the population.

    Returns
    -------
    mean, std : ndarray, shape (N,)
    governing : ndarray of int, shape (N,)
        The component with the largest mean at each point.
    """
    M = np.asarray(means, float)
    S = np.asarray(stds, float)
    if M.ndim != 2 or M.shape != S.shape or M.shape[0] == 0:
        raise ValueError(f"component means and stds must both have shape (c >= 1, N), got {M.shape} and {S.shape}")
    j = np.argmax(M, axis=0)
    cols = np.arange(M.shape[1])
    return M[j, cols], S[j, cols], j


@dataclass(frozen=True)
class LearnRound:
    """One round: what was known, what it chose and why.

    Attributes
    ----------
    round : int
        0 for the initial design.
    n_runs : int
        Oracle runs before this round's batch.
    chosen : tuple of int
        Population indices run in this round.
    reason : str
        ``"initial"`` (space-filling), ``"least U"`` or ``"audit"`` (random, held out of the fit).
    u : tuple of float
        The learning function at each chosen point when it was chosen (``inf`` for the initial design).
    estimate : LearnedProbability or None
        The estimate from the runs before this round (``None`` for the initial design).
    governing : tuple
        With component limit states: the component whose surrogate governed each chosen point
        (its label), else empty.
    """

    round: int
    n_runs: int
    chosen: tuple
    reason: str
    u: tuple
    estimate: LearnedProbability | None
    governing: tuple = ()


@dataclass(frozen=True)
class LearnResult:
    """The outcome of :func:`active_learning`.

    Attributes
    ----------
    estimate : LearnedProbability
        From the surrogate fitted to every run.
    runs : ndarray of int
        Population indices run, in order.
    g : ndarray
        The limit state at ``runs`` (NaN where the oracle failed).
    rounds : tuple of LearnRound
    stop : str
        Why it stopped.
    history : tuple of (int, LearnedProbability)
        The estimate after each round, with the number of runs it used.
    unstable : ndarray of bool or None
        The event's exact flag at ``runs`` where ``evaluate`` gave it.
    audit : AuditedProbability or None
        With ``audit > 0``: ``estimate`` checked on random runs held out of the fit
        (:mod:`uqbrake.learn.audit`).
    audit_runs : ndarray of int
        Population indices of the audit (empty without one); also in ``runs``.
    """

    estimate: LearnedProbability
    runs: np.ndarray
    g: np.ndarray
    rounds: tuple
    stop: str
    history: tuple
    unstable: np.ndarray | None = None
    audit: AuditedProbability | None = None
    audit_runs: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def n_runs(self) -> int:
        """Oracle runs made."""
        return int(self.runs.size)


def _outcome(out) -> tuple:
    """``evaluate``'s answer as ``(g, unstable or None)``."""
    if isinstance(out, tuple):
        g, flag = out
        return np.asarray(g, float), np.asarray(flag, bool)
    return np.asarray(out, float), None


def _component_surrogate(fit, components, P: np.ndarray, known: np.ndarray, rng: np.random.Generator):
    """Mean, spread and governing component label at the population from one surrogate per component."""
    G, labels = components(known)
    G = np.asarray(G, float)
    if G.shape != (known.size, len(labels)):
        raise ValueError(f"components gave margins of shape {G.shape}, expected ({known.size}, {len(labels)}) "
                         "(one row per run, one column per label)")
    means, stds, used = [], [], []
    for c in range(G.shape[1]):
        fin = np.isfinite(G[:, c])
        if fin.sum() < 2:
            continue
        mc, sc = fit(P[known[fin]], G[fin, c], rng)(P)
        means.append(mc)
        stds.append(sc)
        used.append(labels[c])
    if not means:
        return None
    m, s, j = series_system(np.vstack(means), np.vstack(stds))
    return m, s, np.asarray(used, dtype=object)[j]


def active_learning(evaluate: Callable[[np.ndarray], np.ndarray], points: np.ndarray, *, n_initial: int,
                    rule: StopRule, rng: np.random.Generator, batch: int = 1,
                    fit: Callable | None = None, on_round: Callable[[LearnRound], None] | None = None,
                    initial: Sequence[int] | None = None, components: Callable | None = None,
                    audit: int = 0) -> LearnResult:
    """Learn P[g > 0] on ``points`` asking ``evaluate`` as few times as the stop rule allows.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(indices) -> g`` at those population indices, shape (k,); NaN marks a failed run
        (kept out of the fit, never chosen again). It may return ``(g, unstable)`` instead, the
        event's exact flag beside the margin: the runs' signs are then the flags' (a margin whose
        sign only approximates the event's is still a good thing to fit).
    points : ndarray, shape (N, d)
        The population in the unit cube.
    n_initial : int
        Size of the space-filling start (ignored when ``initial`` is given).
    rule : StopRule
        Its budget counts every run, the audit's included.
    rng : numpy.random.Generator
        For the start, the surrogate's optimiser restarts and the audit's draw.
    batch : int
        Points per round after the start (one per worker).
    fit : callable or str, optional
        ``fit(X, y, rng) -> predict``, ``predict(Xs) -> (mean, std)``, or a name of :data:`SURROGATES`;
        default :func:`gp_limit_state`.
    on_round : callable, optional
        Called with each :class:`LearnRound` once its batch has run (a store records it).
    initial : sequence of int, optional
        Population indices already run or to run first (a resumed study).
    components : callable, optional
        ``components(runs) -> (G, labels)``: the limit states of the system's components (mode
        families) at the finished runs, ``G`` of shape (len(runs), c) with NaN where a component is
        absent, asked anew every round (components may be re-identified as runs are added). One
        surrogate is fitted per component and the system is their :func:`series_system`; ``g``
        then only gives the runs' signs.
    audit : int
        Runs kept from the budget for a final check: once learning stops (its own budget is
        ``rule.budget - audit``), this many points not yet run are drawn at random, run, held out
        of the fit, and the learned P is checked and corrected on them
        (:func:`uqbrake.learn.audit.audited_probability`, :attr:`LearnResult.audit`).

    Returns
    -------
    LearnResult
    """
    P = np.asarray(points, float)
    if not 0 <= audit <= rule.budget - 2:
        raise ValueError(f"audit must be between 0 and the budget less 2 ({rule.budget - 2}) runs, got {audit}")
    full_rule, rule = rule, replace(rule, budget=rule.budget - audit)
    fit = gp_limit_state if fit is None else SURROGATES[fit] if isinstance(fit, str) else fit
    start = (np.asarray(initial, dtype=np.int64) if initial is not None
             else maximin_subset(P, min(n_initial, rule.budget), rng))
    runs = start.copy()
    g, flag = _outcome(evaluate(start))
    rounds = [LearnRound(0, 0, tuple(int(i) for i in start), "initial", tuple([float("inf")] * start.size), None)]
    if on_round is not None:
        on_round(rounds[0])
    history = []
    calm = 0
    while True:
        ok = np.isfinite(g)
        if ok.sum() < 2:
            raise ValueError(f"only {int(ok.sum())} of {g.size} runs gave a limit state: too few to fit a surrogate")
        known = runs[ok]
        sign = flag[ok] if flag is not None else g[ok] > 0
        system = None if components is None else _component_surrogate(fit, components, P, known, rng)
        if system is None:
            m, s = fit(P[known], g[ok], rng)(P)
            gov = None
        else:
            m, s, gov = system
        # the runs' signs are known exactly (the surrogate's scale need not be g's: a classifier's latent)
        m[known] = np.where(sign, 1.0, -1.0) * np.maximum(np.abs(m[known]), 1e-300)
        s[known] = 0.0
        est = learned_probability(m, s)
        history.append((int(runs.size), est))
        u = learning_function(m, s)
        u[runs] = np.inf
        u_min = float(u.min()) if np.isfinite(u).any() else float("inf")
        calm = calm + 1 if est.surrogate_half_width <= rule.target else 0
        seen_both = bool(np.any(sign) and not np.all(sign))
        why = stop_reason(rule, int(runs.size), est, u_min, seen_both, calm)
        if why is not None:
            break
        k = min(batch, rule.budget - runs.size)
        pick = next_batch(u, P, k, exclude=runs)
        if pick.size == 0:
            why = "population exhausted: every point has been run"
            break
        rnd = LearnRound(len(rounds), int(runs.size), tuple(int(i) for i in pick), "least U",
                         tuple(float(x) for x in u[pick]), est, () if gov is None else tuple(gov[pick].tolist()))
        g_new, f_new = _outcome(evaluate(pick))
        g = np.concatenate([g, g_new])
        if flag is not None:
            flag = np.concatenate([flag, f_new if f_new is not None else g_new > 0])
        runs = np.concatenate([runs, pick])
        rounds.append(rnd)
        if on_round is not None:
            on_round(rnd)
    if audit and why.startswith("budget"):
        why = (f"budget: {runs.size} learning runs of {rule.budget} (the other {audit} of {full_rule.budget} "
               "kept for the audit)")
    checked, picked = None, np.zeros(0, dtype=np.int64)
    if audit:
        picked = audit_sample(P.shape[0], runs, audit, rng)
        if picked.size:
            ga, fa = _outcome(evaluate(picked))
            fa = fa if fa is not None else ga > 0
            rnd = LearnRound(len(rounds), int(runs.size), tuple(int(i) for i in picked), "audit",
                             tuple(float(x) for x in u[picked]), est)
            rounds.append(rnd)
            if on_round is not None:
                on_round(rnd)
            good = np.isfinite(ga)
            checked = audited_probability(m > 0, known, sign, picked[good], fa[good], surrogate=est)
            g = np.concatenate([g, ga])
            if flag is not None:
                flag = np.concatenate([flag, fa])
            runs = np.concatenate([runs, picked])
    return LearnResult(estimate=est, runs=runs, g=g, rounds=tuple(rounds), stop=why, history=tuple(history),
                       unstable=flag, audit=checked, audit_runs=picked)
