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
3. Refit the declared parameters plus each of the ``top_k`` best candidates and compare with the
   declared-only fit by AICc, BIC and leave-modes-out cross-validation (each fold holds out
   ``holdout`` modes, fits on the rest, predicts the held-out ones). A candidate is *accepted* only if
   AICc and BIC both fall, the held-out error falls, its magnitude interval excludes the off value,
   and the refit residual passes the chi-square test. The accepted candidate with the lowest AICc is
   named; if none is accepted the verdict is *unexplained structured residual*: no effect is named
   that does not bring the held-out modes to the noise level.
4. Forward selection (``max_effects``): when the best improving candidate still fails the
   chi-square test, the others are ranked at its fit and the best improving one is added; the
   verdict names the set only if the final refit passes the test.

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

from uqbrake.calibration.fit import CalibrationProblem, FitResult, fit
from uqbrake.calibration.model import full_theta, parameter_specs, dtheta_du

__all__ = [
    "CandidateScore",
    "CrossValidation",
    "ModelComparison",
    "Diagnosis",
    "rank_candidates",
    "cross_validate",
    "information_criteria",
    "diagnose",
    "VERDICT_NOISE",
    "VERDICT_EFFECT",
    "VERDICT_UNEXPLAINED",
]

VERDICT_NOISE = "explained by noise"
VERDICT_EFFECT = "effect"
VERDICT_UNEXPLAINED = "unexplained structured residual"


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
    """A fitted variant (declared parameters plus ``effects``) with its selection scores."""

    effects: tuple
    fit: FitResult
    aicc: float
    bic: float
    cv: CrossValidation | None
    accepted: bool = False
    reasons: tuple = ()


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
        The refitted candidates.
    alpha : float
    declared : tuple of str
    level : float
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

    def __post_init__(self):
        if self.verdict not in (VERDICT_NOISE, VERDICT_EFFECT, VERDICT_UNEXPLAINED):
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
    def text(self) -> str:
        if self.verdict == VERDICT_EFFECT:
            parts = []
            for e in self.effects:
                lo, hi = self.interval_of(e)
                parts.append(f"{e} ({self.chosen.fit.theta[e]:.4g} ± {0.5 * (hi - lo):.2g})")
            return ("effect " if len(parts) == 1 else "effects ") + " + ".join(parts)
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


def rank_candidates(problem: CalibrationProblem, baseline: FitResult, candidates: Sequence, *,
                    n_secant: int = 3) -> tuple:
    """Score ``candidates`` at the baseline optimum (bounded projection, module docstring), best first.

    The signature of a candidate is first the secant to its ``probe`` magnitude, then (``n_secant - 1``
    times) the secant to the magnitude the previous projection estimated, so that an effect that is
    nonlinear in its magnitude is scored near the magnitude the data ask for. Declared parameters
    that the baseline fit left on a bound are not part of the projected span.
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
        best = None
        for _ in range(n_secant):
            gp = perp(g)
            gg = float(gp @ gp)
            if gg <= 0.0 or rr <= 0.0:
                break
            a = min(max(-float(gp @ rp) / gg, c.lower - cur), c.upper - cur)
            res = rp + a * gp
            best = (rr - float(res @ res), cur + a, math.sqrt(gg))
            if abs(a) <= 1e-12 * max(abs(c.upper - c.lower), 1.0):
                break
            g = column(c, cur + a)  # secant through the estimate: follows a nonlinear effect
        if best is None:
            out.append(CandidateScore(c.name, 0.0, 0.0, cur, 0.0))
        else:
            out.append(CandidateScore(c.name, best[0], best[0] / rr, float(best[1]), best[2]))
    return tuple(sorted(out, key=lambda s: -s.explained_chi2))


def _folds(n: int, holdout: int, seed) -> tuple:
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
             max_effects: int = 2) -> Diagnosis:
    """Calibrate, test the residual, rank and refit candidates, and give a verdict.

    Parameters
    ----------
    problem : CalibrationProblem
    declared : sequence of str, optional
        Declared parameters to calibrate (default all of ``model.parameters``).
    candidates : sequence of str, optional
        Candidate effects to consider (default all of ``model.candidates``).
    alpha : float
        Significance level of the chi-square test.
    holdout : int
        Modes held out per cross-validation fold.
    top_k : int
        How many of the best-ranked candidates are refitted.
    method : {"trf", "gauss-newton"}
    seed : int
        Seeds the fold assignment.
    level : float
        Confidence level of the magnitude interval (linearised, normal).
    max_effects : int
        Effects added one at a time (forward selection): while the refit with the best improving
        candidate still fails the chi-square test, the remaining candidates are ranked at that fit
        and the best improving one is added, up to ``max_effects``.

    Returns
    -------
    Diagnosis
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    z = float(scipy.stats.norm.ppf(0.5 + 0.5 * level))
    model = problem.model
    declared = tuple(p.name for p in model.parameters) if declared is None else tuple(declared)
    by_name = {c.name: c for c in model.candidates}
    names = tuple(by_name) if candidates is None else tuple(candidates)
    unknown = [c for c in names if c not in by_name]
    if unknown:
        raise KeyError(f"unknown candidate effects {unknown}; known: {sorted(by_name)}")
    cands = [by_name[c] for c in names]
    nominal = fit(problem, ())
    n = problem.reference_pairing.n_pairs
    folds = _folds(n, holdout, seed) if holdout else ()
    base = _compare(problem, declared, (), None, folds, method)
    ranking = rank_candidates(problem, base.fit, cands)
    if not (base.fit.p_value < alpha):
        return Diagnosis(VERDICT_NOISE, None, None, None, nominal, base, None, ranking, (), alpha, declared, level)
    comps, current, final = [], base, None
    for step in range(max(max_effects, 0)):
        pool = [c for c in cands if c.name not in current.effects]
        rk = ranking if step == 0 else rank_candidates(problem, current.fit, pool)
        improving = []
        for score in rk[: max(top_k, 0)]:
            if score.explained_chi2 <= 0.0:
                continue
            start = dict(current.fit.theta)
            start[score.name] = score.magnitude
            cmp_ = _compare(problem, declared, current.effects + (score.name,), start, folds, method)
            better = _improvement_reasons(cmp_, current, by_name, z)
            noise = [] if cmp_.fit.p_value >= alpha else [
                f"refit chi2 {cmp_.fit.chi2:.1f} on {cmp_.fit.dof} dof, p = {cmp_.fit.p_value:.2g} < alpha {alpha}"]
            cmp_ = replace(cmp_, accepted=not (better or noise), reasons=tuple(better + noise))
            comps.append(cmp_)
            if not better:
                improving.append(cmp_)
        if step == 0:
            refit = {c.effects[-1]: base.fit.chi2 - c.fit.chi2 for c in comps}
            rescored = [replace(sc, refit_explained_chi2=refit[sc.name], refit_fraction=refit[sc.name] / base.fit.chi2)
                        for sc in ranking if sc.name in refit]
            ranking = tuple(sorted(rescored, key=lambda sc: -sc.refit_explained_chi2)) + tuple(
                sc for sc in ranking if sc.name not in refit)
        if not improving:
            break
        current = min(improving, key=lambda c: c.aicc)
        if current.fit.p_value >= alpha:
            final = current
            break
    if final is None:
        return Diagnosis(VERDICT_UNEXPLAINED, None, None, None, nominal, base, None, ranking, tuple(comps),
                         alpha, declared, level)
    name = final.effects[0]
    return Diagnosis(VERDICT_EFFECT, name, float(final.fit.theta[name]), final.fit.interval(name, z), nominal, base,
                     final, ranking, tuple(comps), alpha, declared, level)


def _improvement_reasons(cmp_: ModelComparison, current: ModelComparison, by_name: dict, z: float) -> list:
    """Why ``cmp_`` (``current`` plus one effect) does not beat ``current``; empty if it does."""
    reasons = []
    what = "baseline" if not current.effects else "+".join(current.effects)
    if not cmp_.aicc < current.aicc:
        reasons.append(f"AICc {cmp_.aicc:.1f} not below {what} {current.aicc:.1f}")
    if not cmp_.bic < current.bic:
        reasons.append(f"BIC {cmp_.bic:.1f} not below {what} {current.bic:.1f}")
    if cmp_.cv is not None and not cmp_.cv.score < current.cv.score:
        reasons.append(f"held-out score {cmp_.cv.score:.2f} not below {what} {current.cv.score:.2f}")
    for e in cmp_.effects:
        lo, hi = cmp_.fit.interval(e, z)
        off = by_name[e].off
        if lo <= off <= hi:
            reasons.append(f"{e} interval [{lo:.3g}, {hi:.3g}] contains the off value {off}")
    return reasons
