"""Residual diagnosis: is the calibrated residual noise, a missing candidate effect, or neither?

1. Calibrate the declared parameters; test the residual against the stated noise:
   :math:`\\chi^2` with ``n - p`` degrees of freedom; p-value ``>= alpha`` means *explained by noise*.
2. Otherwise rank every candidate effect by how much of the residual it explains *beyond the span of
   the declared parameters' sensitivities*: with :math:`W^{1/2}J_d = U\\Sigma V^T` and
   :math:`P_\\perp = I - UU^T`, a candidate's secant column :math:`g` (the change its probe magnitude
   makes, weighted by 1/sigma) explains

   .. math::

       \\Delta\\chi^2 = \\lVert P_\\perp r\\rVert^2
       - \\min_{a \\in [a_{lo}, a_{hi}]}\\lVert P_\\perp (r + a g)\\rVert^2,

   with :math:`a` bounded by the effect's magnitude bounds (a mass cannot be negative).
3. Search sets of effects, smallest first. For each size k = 1 .. ``max_effects``, refit the
   declared parameters plus each of a few sets: the ``top_k`` best of a linear screen of every set
   of k candidates (:func:`screen_subsets`: the bounded least-squares fit of the sets' secant
   signatures to :math:`P_\\perp r`), and the best set of size k - 1 extended by each of the
   ``top_k`` candidates ranked at its fit. Each refit runs to convergence (restarted where the
   optimiser stopped early). A set *explains* the data if its refit passes the chi-square test
   (frequencies and, with MAC terms, shapes, each against the stated noise), AICc, BIC and the
   leave-modes-out held-out score (each fold holds out ``holdout`` modes, fits on the rest, predicts
   the held-out ones) all fall below the declared-only fit's, and every effect in it is needed:
   dropping any one of them raises AICc, BIC and the held-out score. The search stops at the
   smallest size at which some set explains the data, so a well-explained large effect does not
   drag in a second one.
4. Verdict. A set is *named* if it is the most probable of the sets refitted at its size (Laplace
   evidence with uniform priors over the bounds, :attr:`FitResult.log_evidence`) with probability
   at least ``min_probability`` and its magnitudes are determined (intervals exclude the off
   values, no magnitude on its bound, Jacobian condition below :data:`ILL_CONDITIONED`). If sets
   explain the data but none is named, the verdict is *ambiguous* and lists them (for instance two
   mirror-image pads that frequencies alone cannot tell apart: measured shapes in the objective
   separate them). If no set explains the data, the verdict is *unexplained structured residual*
   and the set with the lowest AICc is reported as the best partial explanation, never as the
   answer.

With MAC terms in the objective (``CalibrationProblem.mac_weight``) the chi-square, its degrees of
freedom and the criteria count them as data; the candidate ranking and the held-out score use the
frequency residuals only.

With known noise, :math:`-2\\log L = \\chi^2 + \\text{const}`, so
:math:`\\mathrm{AIC} = \\chi^2 + 2k`, :math:`\\mathrm{AICc} = \\mathrm{AIC} + 2k(k+1)/(n-k-1)`,
:math:`\\mathrm{BIC} = \\chi^2 + k\\ln n`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
import scipy.stats

from uqbrake.calibration.fit import CalibrationProblem, FitResult, chi2_pvalue, fit
from uqbrake.calibration.model import full_theta, parameter_specs, dtheta_du

__all__ = [
    "CandidateScore",
    "CrossValidation",
    "ModelComparison",
    "Diagnosis",
    "rank_candidates",
    "screen_subsets",
    "cross_validate",
    "leave_out_folds",
    "information_criteria",
    "diagnose",
    "VERDICT_NOISE",
    "VERDICT_EFFECT",
    "VERDICT_UNEXPLAINED",
    "VERDICT_AMBIGUOUS",
]

VERDICT_NOISE = "explained by noise"
VERDICT_EFFECT = "effect"
VERDICT_UNEXPLAINED = "unexplained structured residual"
VERDICT_AMBIGUOUS = "ambiguous"


@dataclass(frozen=True)
class CandidateScore:
    """How much of the residual beyond the declared span one candidate explains.

    Attributes
    ----------
    name : str
    explained_chi2 : float
        :math:`\\Delta\\chi^2` of the bounded projection (module docstring).
    fraction : float
        ``explained_chi2 / ||P_perp r||^2`` in [0, 1].
    magnitude : float
        Magnitude of the bounded linear fit, in the effect's unit.
    orthogonal_norm : float
        ``||P_perp g||``: the part of the effect's signature no declared parameter can mimic.
    refit_explained_chi2 : float or None
        ``chi2(baseline) - chi2(baseline + this effect)`` after refitting all of them (the exact,
        nonlinear counterpart of ``explained_chi2``), for the ``top_k`` refitted candidates.
    refit_fraction : float or None
        ``refit_explained_chi2 / chi2(baseline)``.
    """

    name: str
    explained_chi2: float
    fraction: float
    magnitude: float
    orthogonal_norm: float
    refit_explained_chi2: float | None = None
    refit_fraction: float | None = None


@dataclass(frozen=True)
class CrossValidation:
    """Leave-modes-out predictions.

    Attributes
    ----------
    folds : tuple of ndarray
        Positions (in the reference pairing) held out together.
    error_hz : ndarray, shape (n,)
        Held-out prediction minus measured, each mode predicted by the fit without its fold.
    z : ndarray, shape (n,)
        ``error_hz / sigma``.
    score : float
        ``mean(z**2)``: about 1 when the held-out modes are predicted to the noise level.
    """

    folds: tuple
    error_hz: np.ndarray
    z: np.ndarray
    score: float

    def error_pct(self, freq_measured_hz) -> np.ndarray:
        return 100.0 * self.error_hz / np.asarray(freq_measured_hz)


@dataclass(frozen=True)
class ModelComparison:
    """A fitted variant (declared parameters plus ``effects``) with its selection scores.

    ``reasons`` says why it is not the answer (empty for the named set); ``probability`` is its
    posterior probability among the variants refitted with as many effects (Laplace evidence).
    """

    effects: tuple
    fit: FitResult
    aicc: float
    bic: float
    cv: CrossValidation | None
    accepted: bool = False
    reasons: tuple = ()
    probability: float | None = None


@dataclass(frozen=True)
class Diagnosis:
    """Outcome of :func:`diagnose`.

    Attributes
    ----------
    verdict : str
        :data:`VERDICT_NOISE`, :data:`VERDICT_EFFECT` or :data:`VERDICT_UNEXPLAINED`.
    effect : str or None
        The named effect (verdict :data:`VERDICT_EFFECT` only).
    magnitude : float or None
    interval : tuple of float or None
        Linearised interval of the magnitude at confidence ``level``.
    nominal : FitResult
        The model at its nominal parameters (error before calibration).
    baseline : ModelComparison
        Declared parameters calibrated.
    chosen : ModelComparison or None
    ranking : tuple of CandidateScore
        All candidates, best first: the refitted ones by ``refit_explained_chi2``, then the others by
        the linear ``explained_chi2``.
    comparisons : tuple of ModelComparison
        The refitted sets of candidates.
    alpha : float
    declared : tuple of str
    level : float
    alternatives : tuple of ModelComparison
        Verdict :data:`VERDICT_AMBIGUOUS`: the sets that explain the data (chi-square tests
        passed, AICc, BIC and held-out modes improved, every effect needed), most probable first,
        none decisively (probability below ``min_probability``, or magnitudes not determined).
    """

    verdict: str
    effect: str | None
    magnitude: float | None
    interval: tuple | None
    nominal: FitResult
    baseline: ModelComparison
    chosen: ModelComparison | None
    ranking: tuple
    comparisons: tuple
    alpha: float
    declared: tuple
    level: float = 0.95
    alternatives: tuple = ()

    def __post_init__(self):
        if self.verdict not in (VERDICT_NOISE, VERDICT_EFFECT, VERDICT_UNEXPLAINED, VERDICT_AMBIGUOUS):
            raise ValueError(f"unknown verdict {self.verdict!r}")
        if (self.verdict == VERDICT_EFFECT) != (self.effect is not None):
            raise ValueError(f"verdict {self.verdict!r} with effect {self.effect!r}")

    @property
    def effects(self) -> tuple:
        """All named effects, in the order they were added (empty unless the verdict is an effect)."""
        return () if self.chosen is None else self.chosen.effects

    def interval_of(self, name: str) -> tuple[float, float]:
        """Interval of one named effect's magnitude at the diagnosis' ``level``."""
        z = float(scipy.stats.norm.ppf(0.5 + 0.5 * self.level))
        return self.chosen.fit.interval(name, z)

    @property
    def final(self) -> FitResult:
        """The fit the verdict stands on: the chosen effect's or the baseline's."""
        return (self.chosen or self.baseline).fit

    @property
    def best_partial(self) -> ModelComparison | None:
        """Verdict :data:`VERDICT_UNEXPLAINED`: the refitted set with the lowest AICc if it beats the
        declared-only fit's, reported as a partial explanation, never as the answer; else ``None``."""
        better = [c for c in self.comparisons if self.verdict == VERDICT_UNEXPLAINED and c.aicc < self.baseline.aicc]
        return min(better, key=lambda c: c.aicc) if better else None

    def _named(self, cmp_: ModelComparison) -> str:
        z = float(scipy.stats.norm.ppf(0.5 + 0.5 * self.level))
        parts = []
        for e in cmp_.effects:
            lo, hi = cmp_.fit.interval(e, z)
            parts.append(f"{e} ({cmp_.fit.theta[e]:.4g} ± {0.5 * (hi - lo):.2g})")
        return " + ".join(parts)

    @property
    def text(self) -> str:
        if self.verdict == VERDICT_EFFECT:
            return ("effect " if len(self.effects) == 1 else "effects ") + self._named(self.chosen)
        if self.verdict == VERDICT_AMBIGUOUS:
            if len(self.alternatives) == 1:
                c = self.alternatives[0]
                return f"ambiguous: {'+'.join(c.effects)} explains the data, but {c.reasons[0]}"
            return "ambiguous: the data do not tell apart " + " or ".join(
                f"{'+'.join(c.effects)} (probability {c.probability:.2f})" for c in self.alternatives)
        if self.best_partial is not None:
            b = self.best_partial
            return (f"{self.verdict}; best partial explanation, not the answer: {self._named(b)} "
                    f"leaves chi2 {b.fit.chi2:.1f} on {b.fit.dof} dof")
        return self.verdict


def information_criteria(chi2: float, n: int, k: int) -> tuple[float, float]:
    """``(AICc, BIC)`` for a least-squares fit with known noise, ``n`` data, ``k`` parameters."""
    aic = chi2 + 2 * k
    aicc = aic + (2 * k * (k + 1) / (n - k - 1) if n - k - 1 > 0 else math.inf)
    return aicc, chi2 + k * math.log(n)


def _weighted(problem: CalibrationProblem, res: FitResult):
    ref = problem.reference_pairing
    rows = np.searchsorted(ref.measured, res.measured_index)
    r = (res.error_hz / res.sigma_hz)[rows]
    return rows, r


def _signatures(problem: CalibrationProblem, baseline: FitResult, candidates: Sequence, n_secant: int):
    """Per candidate its weighted secant signature beyond the declared span, at the magnitude it asks for.

    Returns ``(rp, out)``: the projected residual ``P_perp r`` and, per candidate,
    ``(candidate, gp, current, score)`` with ``gp = P_perp g`` the last secant column (per unit of
    magnitude; ``None`` when the candidate has no signature) and ``score`` its :class:`CandidateScore`.
    """
    model = problem.model
    specs = parameter_specs(model)
    rows, r = _weighted(problem, baseline)
    theta = dict(baseline.theta)
    _, idx, _ = problem.paired(theta)
    sig = problem.measured.sigma_hz[problem.reference_pairing.measured][rows]

    # a declared parameter held on a bound by the baseline fit cannot absorb more residual: its
    # column is left out of the span that is projected away
    def on_bound(n):
        sp_ = specs[n]
        tol = 1e-9 * max(abs(sp_.upper - sp_.lower), 1e-300)
        return theta[n] <= sp_.lower + tol or theta[n] >= sp_.upper - tol

    names = tuple(n for n in baseline.names if not on_bound(n))
    sens = getattr(model, "frequency_sensitivities", None)
    if names:
        if sens is not None:
            J = np.asarray(sens(theta, names))[idx][rows]
        else:
            from uqbrake.calibration.model import finite_difference_sensitivities
            J = finite_difference_sensitivities(model, full_theta(model, theta), names)[idx][rows]
        J = J * np.array([dtheta_du(specs[n], theta[n]) for n in names])[None, :] / sig[:, None]
        U, s, _ = np.linalg.svd(J, full_matrices=False)
        U = U[:, s > 1e-10 * s.max()] if s.size and s.max() > 0 else U[:, :0]
    else:
        U = np.zeros((r.size, 0))
    perp = lambda v: v - U @ (U.T @ v)  # noqa: E731
    rp = perp(r)
    rr = float(rp @ rp)
    base_f = model(full_theta(model, theta)).freq_hz[idx][rows]

    def column(c, magnitude):
        """Weighted secant signature per unit of magnitude, re-paired at the probed point."""
        t = dict(theta)
        t[c.name] = magnitude
        pred, idx_t, _ = problem.paired(t)
        return (pred.freq_hz[idx_t][rows] - base_f) / sig / (magnitude - theta.get(c.name, c.off))

    out = []
    for c in candidates:
        cur = float(theta.get(c.name, c.off))
        g = column(c, c.probe)
        best, gp_best = None, None
        for _ in range(n_secant):
            gp = perp(g)
            gg = float(gp @ gp)
            if gg <= 0.0 or rr <= 0.0:
                break
            a = min(max(-float(gp @ rp) / gg, c.lower - cur), c.upper - cur)
            res = rp + a * gp
            best, gp_best = (rr - float(res @ res), cur + a, math.sqrt(gg)), gp
            if abs(a) <= 1e-12 * max(abs(c.upper - c.lower), 1.0):
                break
            g = column(c, cur + a)  # secant through the estimate: follows a nonlinear effect
        if best is None:
            out.append((c, None, cur, CandidateScore(c.name, 0.0, 0.0, cur, 0.0)))
        else:
            out.append((c, gp_best, cur, CandidateScore(c.name, best[0], best[0] / rr, float(best[1]), best[2])))
    return rp, out


def rank_candidates(problem: CalibrationProblem, baseline: FitResult, candidates: Sequence, *,
                    n_secant: int = 3) -> tuple:
    """Score ``candidates`` at the baseline optimum (bounded projection, module docstring), best first.

    The signature of a candidate is first the secant to its ``probe`` magnitude, then (``n_secant - 1``
    times) the secant to the magnitude the previous projection estimated, so that an effect that is
    nonlinear in its magnitude is scored near the magnitude the data ask for. Declared parameters
    that the baseline fit left on a bound are not part of the projected span.
    """
    _, sigs = _signatures(problem, baseline, candidates, n_secant)
    return tuple(sorted((sc for *_, sc in sigs), key=lambda s: -s.explained_chi2))


def screen_subsets(problem: CalibrationProblem, baseline: FitResult, candidates: Sequence, size: int, *,
                   keep: int = 3, n_secant: int = 3, max_sets: int = 5000, signatures: tuple | None = None) -> tuple:
    """The ``keep`` best sets of ``size`` candidates by the bounded linear fit beyond the declared span.

    Each set's magnitudes solve :math:`\\min_a \\lVert P_\\perp (r + G_S a)\\rVert^2` within the
    effects' bounds (``scipy.optimize.lsq_linear``), with ``G_S`` the candidates' secant signatures
    at the magnitudes they ask for alone (:func:`rank_candidates`). All ``C(n, size)`` sets are
    tried up to ``max_sets``; beyond it, sets grow from the ``keep`` best of one size smaller.

    ``signatures``: what ``_signatures(problem, baseline, candidates, n_secant)`` returned, to
    screen several sizes without evaluating the model again.

    Returns
    -------
    tuple of (tuple of str, dict, float)
        Per set: its names (in candidate order), the start magnitudes ``{name: value}`` and the
        linear chi-square it leaves; best first.
    """
    import itertools

    import scipy.optimize

    if signatures is None:
        signatures = _signatures(problem, baseline, candidates, n_secant)
    rp, sigs = signatures
    usable = [(c, gp, cur) for c, gp, cur, _ in sigs if gp is not None]
    if size < 1 or size > len(usable):
        return ()

    def solve(group):
        G = np.column_stack([gp for _, gp, _ in group])
        lo = np.array([c.lower - cur for c, _, cur in group])
        hi = np.array([c.upper - cur for c, _, cur in group])
        sol = scipy.optimize.lsq_linear(G, -rp, bounds=(lo, hi))
        res = rp + G @ sol.x
        mags = {c.name: cur + float(a) for (c, _, cur), a in zip(group, sol.x, strict=True)}
        return tuple(c.name for c, _, _ in group), mags, float(res @ res)

    if math.comb(len(usable), size) <= max_sets:
        found = [solve(g) for g in itertools.combinations(usable, size)]
    else:
        by_name = {c.name: (c, gp, cur) for c, gp, cur in usable}
        seeds = screen_subsets(problem, baseline, candidates, size - 1, keep=keep, n_secant=n_secant,
                               max_sets=max_sets, signatures=signatures)
        sets = {tuple(sorted(set(names) | {c.name}, key=list(by_name).index))
                for names, _, _ in seeds for c, _, _ in usable if c.name not in names}
        found = [solve([by_name[n] for n in names]) for names in sets]
    return tuple(sorted(found, key=lambda t: t[2])[: max(keep, 0)])


def leave_out_folds(n: int, holdout: int, seed) -> tuple:
    """Folds of about ``holdout`` of ``n`` paired modes (positions), a seeded random partition, tuple of ndarray."""
    if holdout < 1 or holdout >= n:
        raise ValueError(f"holdout must be in [1, {n - 1}] for {n} paired modes, got {holdout}")
    perm = np.random.default_rng(seed).permutation(n)
    return tuple(np.sort(f) for f in np.array_split(perm, math.ceil(n / holdout)))


def cross_validate(problem: CalibrationProblem, names: Sequence[str], start: dict, folds: tuple, *,
                   method: str = "trf") -> CrossValidation:
    """Leave-modes-out: for each fold, fit ``names`` on the other modes, predict the fold's modes."""
    n = problem.reference_pairing.n_pairs
    err = np.full(n, np.nan)
    sig = problem.measured.sigma_hz[problem.reference_pairing.measured]
    for fold in folds:
        train = np.setdiff1d(np.arange(n), fold)
        res = fit(problem, names, theta0=start, modes=train, method=method)
        err[fold] = res.error_hz[fold]
    z = err / sig
    return CrossValidation(folds, err, z, float(np.mean(z**2)))


def _compare(problem, names, effects, start, folds, method) -> ModelComparison:
    res = fit(problem, tuple(names) + tuple(effects), theta0=start, method=method)
    n_data = res.n_data if res.n_data is not None else res.measured_index.size
    aicc, bic = information_criteria(res.chi2, n_data, len(res.names))
    cv = cross_validate(problem, res.names, res.theta, folds, method=method) if folds else None
    return ModelComparison(tuple(effects), res, aicc, bic, cv)


def diagnose(problem: CalibrationProblem, *, declared: Sequence[str] | None = None,
             candidates: Sequence[str] | None = None, alpha: float = 0.01, holdout: int = 3,
             top_k: int = 3, method: str = "trf", seed: int = 0, level: float = 0.95,
             max_effects: int = 2, min_probability: float = 0.9) -> Diagnosis:
    """Calibrate, test the residual, search sets of candidate effects, and give a verdict.

    Parameters
    ----------
    problem : CalibrationProblem
    declared : sequence of str, optional
        Declared parameters to calibrate (default all of ``model.parameters``).
    candidates : sequence of str, optional
        Candidate effects to consider (default all of ``model.candidates`` but those in ``declared``:
        a candidate may be declared, e.g. an FE calliper's modulus factor on a brake whose calliper
        is known to be uncertain, and is then calibrated with the declared parameters).
    alpha : float
        Significance level of the chi-square tests.
    holdout : int
        Modes held out per cross-validation fold.
    top_k : int
        Sets refitted per size: the ``top_k`` best of the linear screen
        (:func:`screen_subsets`) and the best smaller set extended by each of the ``top_k``
        candidates ranked at its fit.
    method : {"trf", "gauss-newton"}
    seed : int
        Seeds the fold assignment.
    level : float
        Confidence level of the magnitude intervals (linearised, normal).
    max_effects : int
        Largest set of effects considered. Sizes are tried in turn and the search stops at the
        smallest size at which some set explains the data (a larger set is never preferred to a
        smaller one that passes).
    min_probability : float
        A set is named only if its posterior probability among the sets refitted at its size
        (Laplace evidence, :attr:`FitResult.log_evidence`) is at least this; otherwise the
        verdict is :data:`VERDICT_AMBIGUOUS`.

    Returns
    -------
    Diagnosis
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    if not 0.0 < min_probability <= 1.0:
        raise ValueError(f"min_probability must be in (0, 1], got {min_probability}")
    z = float(scipy.stats.norm.ppf(0.5 + 0.5 * level))
    model = problem.model
    declared = tuple(p.name for p in model.parameters) if declared is None else tuple(declared)
    by_name = {c.name: c for c in model.candidates}
    # a candidate effect declared (calibrated like the declared parameters) is no longer a candidate
    names = tuple(c for c in by_name if c not in declared) if candidates is None else tuple(candidates)
    unknown = [c for c in names if c not in by_name]
    if unknown:
        raise KeyError(f"unknown candidate effects {unknown}; known: {sorted(by_name)}")
    cands = [by_name[c] for c in names]
    order = {c: k for k, c in enumerate(names)}
    nominal = fit(problem, ())
    n = problem.reference_pairing.n_pairs
    folds = leave_out_folds(n, holdout, seed) if holdout else ()
    base = _compare(problem, declared, (), None, folds, method)
    signatures = _signatures(problem, base.fit, cands, 3)
    ranking = tuple(sorted((sc for *_, sc in signatures[1]), key=lambda sc: -sc.explained_chi2))
    if _noise_reasons(base.fit, problem, alpha) == []:
        return Diagnosis(VERDICT_NOISE, None, None, None, nominal, base, None, ranking, (), alpha, declared, level)
    fitted = {(): base}

    def compare(effects, start):
        key = tuple(sorted(effects, key=order.__getitem__))
        if key not in fitted:
            fitted[key] = _refit(problem, declared, key, start, folds, method, base, by_name)
        return fitted[key]

    judged, explaining = {}, []
    for size in range(1, max(max_effects, 0) + 1):
        smaller = [judged[k] for k in judged if len(k) == size - 1] or [base]
        starts = _sets_to_try(problem, base, min(smaller, key=lambda c: c.aicc), cands, size, ranking, top_k, order,
                              signatures)
        for key, start in starts.items():
            if key in judged:
                continue
            cmp_ = compare(key, start)
            fit_reasons = _improvement_reasons(cmp_, base) + _noise_reasons(cmp_.fit, problem, alpha)
            for e in key if size > 1 else ():
                rest = tuple(x for x in key if x != e)
                sub = compare(rest, {**cmp_.fit.theta, e: by_name[e].off})
                fit_reasons += [f"{e} not needed: {r}" for r in _improvement_reasons(cmp_, sub)]
            judged[key] = replace(cmp_, reasons=tuple(fit_reasons + _determination_reasons(cmp_, by_name, z)))
            if not fit_reasons:
                explaining.append(key)
        if explaining:
            break
    comps = _with_probabilities(tuple(judged.values()))
    by_key = {c.effects: c for c in comps}
    ranking = _rescored(ranking, base, by_key)
    if not explaining:
        return Diagnosis(VERDICT_UNEXPLAINED, None, None, None, nominal, base, None, ranking, comps,
                         alpha, declared, level)
    alts = sorted((by_key[k] for k in explaining), key=lambda c: -c.probability)
    best = alts[0]
    if best.probability >= min_probability and not _determination_reasons(best, by_name, z):
        best = replace(best, accepted=True)
        comps = tuple(best if c.effects == best.effects else c for c in comps)
        name = best.effects[0]
        return Diagnosis(VERDICT_EFFECT, name, float(best.fit.theta[name]), best.fit.interval(name, z), nominal,
                         base, best, ranking, comps, alpha, declared, level)
    return Diagnosis(VERDICT_AMBIGUOUS, None, None, None, nominal, base, None, ranking, comps, alpha, declared,
                     level, alternatives=tuple(alts))


def _refit(problem, declared, key, start, folds, method, base, by_name) -> ModelComparison:
    """The refit of effects ``key`` from ``start``; if that lands above the declared-only fit's
    chi-square (a local optimum: the declared-only fit is the special case with the effects off),
    also from the declared-only fit, keeping the lower."""
    cmp_ = _compare(problem, declared, key, start, folds, method)
    if cmp_.fit.chi2 > base.fit.chi2:
        again = _compare(problem, declared, key, {**base.fit.theta, **{e: by_name[e].off for e in key}}, folds, method)
        cmp_ = again if again.fit.chi2 < cmp_.fit.chi2 else cmp_
    return cmp_


def _sets_to_try(problem, base, parent, cands, size, ranking, top_k, order, signatures) -> dict:
    """Sets of ``size`` effects to refit, with their start values: the linear screen's best and
    ``parent`` (the best refitted set of one effect fewer) extended by the candidates ranked at its fit."""
    starts = {}
    for set_names, mags, _ in screen_subsets(problem, base.fit, cands, size, keep=top_k, signatures=signatures):
        starts.setdefault(set_names, {**base.fit.theta, **mags})
    pool = [c for c in cands if c.name not in parent.effects]
    for sc in (rank_candidates(problem, parent.fit, pool) if size > 1 else ranking)[: max(top_k, 0)]:
        if sc.explained_chi2 > 0.0:
            key = tuple(sorted(parent.effects + (sc.name,), key=order.__getitem__))
            starts.setdefault(key, {**parent.fit.theta, sc.name: sc.magnitude})
    return starts


def _rescored(ranking: tuple, base: ModelComparison, by_key: dict) -> tuple:
    """The linear ranking with each refitted single effect's exact explained chi-square, refitted first."""
    refit = {k[0]: base.fit.chi2 - c.fit.chi2 for k, c in by_key.items() if len(k) == 1}
    rescored = [replace(sc, refit_explained_chi2=refit[sc.name], refit_fraction=refit[sc.name] / base.fit.chi2)
                for sc in ranking if sc.name in refit]
    return tuple(sorted(rescored, key=lambda sc: -sc.refit_explained_chi2)) + tuple(
        sc for sc in ranking if sc.name not in refit)


def _with_probabilities(comps: tuple) -> tuple:
    """Each comparison with its posterior probability among the comparisons of the same size."""
    out = []
    for c in comps:
        peers = [x.fit.log_evidence for x in comps if len(x.effects) == len(c.effects)]
        top = max(peers)
        out.append(replace(c, probability=float(math.exp(c.fit.log_evidence - top)
                                                / sum(math.exp(v - top) for v in peers))))
    return tuple(out)


def _noise_reasons(res: FitResult, problem: CalibrationProblem, alpha: float) -> list:
    """Why the residual of ``res`` is not noise: the frequencies' chi-square test, and the shapes' one
    when MAC terms are in the objective (``w * sum(1 - MAC)`` against chi-square with one degree of
    freedom per paired mode, as ``w = 1/eps^2`` makes it); empty if both pass."""
    if not problem.uses_mac:
        return [] if res.p_value >= alpha else [
            f"refit chi2 {res.chi2:.1f} on {res.dof} dof, p = {res.p_value:.2g} < alpha {alpha}"]
    n_modes = res.measured_index.size
    chi2_f, dof_f = res.chi2 - res.chi2_mac, max(n_modes - len(res.names), 1)
    out = []
    p_f = chi2_pvalue(chi2_f, dof_f)
    if p_f < alpha:
        out.append(f"frequency chi2 {chi2_f:.1f} on {dof_f} dof, p = {p_f:.2g} < alpha {alpha}")
    p_s = chi2_pvalue(res.chi2_mac, n_modes)
    if p_s < alpha:
        out.append(f"shape terms w sum(1 - MAC) = {res.chi2_mac:.1f} on {n_modes} modes, p = {p_s:.2g} < alpha {alpha}")
    return out


def _improvement_reasons(cmp_: ModelComparison, ref: ModelComparison) -> list:
    """Why ``cmp_`` does not beat ``ref`` on AICc, BIC and the held-out modes; empty if it does."""
    reasons = []
    what = "baseline" if not ref.effects else "+".join(ref.effects)
    if not cmp_.aicc < ref.aicc:
        reasons.append(f"AICc {cmp_.aicc:.1f} not below {what} {ref.aicc:.1f}")
    if not cmp_.bic < ref.bic:
        reasons.append(f"BIC {cmp_.bic:.1f} not below {what} {ref.bic:.1f}")
    if cmp_.cv is not None and ref.cv is not None and not cmp_.cv.score < ref.cv.score:
        reasons.append(f"held-out score {cmp_.cv.score:.2f} not below {what} {ref.cv.score:.2f}")
    return reasons


#: condition number of the weighted Jacobian above which the fitted parameters are reported as
#: trading off (a combination determined a million times worse than the best one)
ILL_CONDITIONED = 1e6


def _determination_reasons(cmp_: ModelComparison, by_name: dict, z: float) -> list:
    """Why the magnitudes of ``cmp_``'s effects are not determined: an interval holding the off
    value, a magnitude on its bound, parameters that trade off; empty if none."""
    reasons = []
    if cmp_.fit.condition > ILL_CONDITIONED:
        reasons.append(f"{', '.join(cmp_.fit.names)} trade off (Jacobian condition {cmp_.fit.condition:.1e}): "
                       "these data do not fix them together")
    for e in cmp_.effects:
        lo, hi = cmp_.fit.interval(e, z)
        c = by_name[e]
        v = cmp_.fit.theta[e]
        if lo <= c.off <= hi:
            reasons.append(f"{e} interval [{lo:.3g}, {hi:.3g}] contains the off value {c.off}")
        tol = 1e-6 * (c.upper - c.lower)
        if abs(v - c.off) > tol and (v <= c.lower + tol or v >= c.upper - tol):
            side = "lower" if v <= c.lower + tol else "upper"
            reasons.append(f"{e} on its {side} bound {c.lower if side == 'lower' else c.upper:g} {c.unit}: "
                           "the data ask for more than its range")
    return reasons
