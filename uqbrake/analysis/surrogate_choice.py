"""Which surrogate of a family's instability to believe: each kind's own check, the first that passes.

A report's Sobol indices and surrogate probability are only as good as the surrogate behind them.
:func:`choose_family_surrogate` fits the kinds of :mod:`uqbrake.analysis.family_fit` in the order
:data:`AUTO_ORDER` (cheapest first) and keeps the first whose check passes:

* ``pce``, ``gp`` (regressions of the growth rate): leave-one-out :math:`Q^2 \\ge`
  :data:`~uqbrake.analysis.family_pce.MIN_USABLE_Q2` (the regression explains at least half of the
  growth rate's variance over the declared inputs);
* ``classified`` (a classifier of the CEA's unstable flag): a held-out check,
  :func:`classifier_holdout`. The realisations are split into ``folds`` seeded folds; each fold's
  :math:`p(x) = P[\\text{unstable} \\mid x]` comes from the classifier fitted on the others. It
  passes when the mean held-out probability lies inside the direct Monte Carlo interval of
  :math:`k/n` (the classifier's probability of instability validates on realisations it has not
  seen). The held-out Brier skill score against the training folds' base rate says in addition
  whether the inputs predict *which* realisations go unstable (> 0) or only how many (about 0).

With ``surrogate`` set to one kind, only that kind is fitted and its check reported (a failing
check is shown, never hidden). Where no kind passes, the direct Monte Carlo occurrence is the
estimate and the report says why, kind by kind.
"""

from __future__ import annotations

import numpy as np

from uqbrake.analysis.family_fit import KINDS

__all__ = ["AUTO_ORDER", "CHOICES", "DEFAULT_FOLDS", "choose_family_surrogate", "classifier_holdout", "check_text"]

#: Kinds tried by ``surrogate = "auto"``, in order.
AUTO_ORDER = ("pce", "gp", "classified")

#: Values of ``uqbrake report --surrogate``.
CHOICES = ("auto", *KINDS)

#: Folds of the classifier's held-out check.
DEFAULT_FOLDS = 5


def classifier_holdout(study, rows, spec, family: int, *, folds: int = DEFAULT_FOLDS, seed: int = 0,
                       confidence: float = 0.95) -> dict | str:
    """K-fold held-out check of the ``classified`` surrogate of ``family`` (module docstring).

    Parameters
    ----------
    study : :class:`uqbrake.analysis.occurrence.StudyRealisations`
    rows : pandas.DataFrame
        :meth:`uqbrake.modes.tracking.TrackingResult.family_rows` of a tracking containing ``study``.
    spec : :class:`uqbrake.study.spec.StudySpec`
    family : int
    folds : int
        At least 2; at most the number of realisations.
    seed : int
        Seeds the split and the fits.
    confidence : float
        Of the direct MC (Clopper–Pearson) interval.

    Returns
    -------
    dict or str
        ``p_heldout`` (mean held-out :math:`p(x)`), ``p_direct`` (:math:`k/n`), ``p_direct_ci``,
        ``brier``, ``brier_reference`` (held-out Brier score of the training folds' base rate),
        ``brier_skill`` (:math:`1 -` their ratio), ``folds``, ``passes``; a string says why no
        check was made (one label only).
    """
    from uqbrake.analysis.family_fit import family_all_realisations, fit_quietly, make_surrogate
    from uqbrake.stats.probability import count_probability

    X, sigma, unstable = family_all_realisations(study, rows, family)
    n, k = len(unstable), int(unstable.sum())
    folds = int(folds)
    if not 2 <= folds <= n:
        raise ValueError(f"folds must lie in [2, {n}] (the realisations), got {folds}")
    if k in (0, n):
        return f"{'un' if k else ''}stable in all {n} realisations: nothing to classify"
    marginals = [spec.parameters[nm] for nm in study.param_names]
    rng = np.random.default_rng(seed)
    part = np.array_split(rng.permutation(n), folds)
    p_hold = np.empty(n)
    p_base = np.empty(n)
    for test in part:
        train = np.setdiff1d(np.arange(n), test)
        model = fit_quietly(make_surrogate("classified", marginals, seed=seed), X[train], sigma[train],
                            unstable[train])
        p_hold[test] = model.probability(X[test])
        p_base[test] = unstable[train].mean()
    y = unstable.astype(float)
    brier = float(np.mean((p_hold - y) ** 2))
    ref = float(np.mean((p_base - y) ** 2))
    direct = count_probability(k, n, confidence=confidence, method="clopper-pearson")
    lo, hi = float(direct.low[0]), float(direct.high[0])
    p_h = float(p_hold.mean())
    return {"p_heldout": p_h, "p_direct": k / n, "p_direct_ci": [lo, hi], "brier": brier, "brier_reference": ref,
            "brier_skill": float(1.0 - brier / ref) if ref > 0 else float("nan"), "folds": folds,
            "passes": bool(lo <= p_h <= hi)}


def check_text(kind: str, check: dict) -> str:
    """One line on a kind's check: ``"pce: Q² (LOO) = 0.93 >= 0.5: passes"``, ``"classified: held-out
    P 8.9 % in the direct-MC interval [4.5, 14.5] %, Brier skill 0.12: passes"``, or why it was not fitted."""
    if "reason" in check:
        return f"{kind}: not fitted ({check['reason']})"
    verdict = "passes" if check["passes"] else "fails"
    if kind == "classified":
        h = check
        where = "in" if h["passes"] else "outside"
        return (f"classified: held-out P {100 * h['p_heldout']:.1f} % {where} the direct-MC interval "
                f"[{100 * h['p_direct_ci'][0]:.1f}, {100 * h['p_direct_ci'][1]:.1f}] %, Brier skill "
                f"{h['brier_skill']:.2f} ({h['folds']} folds): {verdict}")
    rel = ">=" if check["passes"] else "<"
    return f"{kind}: Q² (LOO) = {check['q2']:.2f} {rel} {check['q2_min']:g}: {verdict}"


def choose_family_surrogate(study, rows, spec, family: int, surrogate: str = "auto", *,
                            folds: int = DEFAULT_FOLDS, seed: int = 0, confidence: float = 0.95,
                            **options) -> dict:
    """Fit and check the surrogates of ``family`` under ``study``'s law; keep the first that passes.

    Parameters
    ----------
    study, rows, spec, family
        As :func:`uqbrake.analysis.family_fit.fit_family_entry`.
    surrogate : {"auto", "pce", "gp", "classified"}
        ``auto`` tries :data:`AUTO_ORDER`; a kind tries that kind only.
    folds : int
        Of the classifier's held-out check.
    seed, confidence, **options
        Of :func:`~uqbrake.analysis.family_fit.fit_family_entry` (``max_degree``, ``n_bootstrap``,
        ``n_mc``, ``n_draws``, ``sobol_n_base``).

    Returns
    -------
    dict
        ``family, law, requested, kind`` (the kind kept, ``None`` where none passes or none could
        be fitted), ``checks`` (one per kind tried: ``kind, passes`` and ``q2, q2_min`` or the
        held-out numbers of :func:`classifier_holdout`, or ``reason``), ``entry`` (the kept kind's
        :func:`~uqbrake.analysis.family_fit.fit_family_entry` with Sobol indices; for a single
        requested kind that fails its check, that kind's entry, flagged by ``kind = None``).
    """
    from uqbrake.analysis.family_fit import fit_family_entry
    from uqbrake.analysis.family_pce import MIN_USABLE_Q2, surrogate_usable

    if surrogate not in CHOICES:
        raise ValueError(f"surrogate must be one of {CHOICES}, got {surrogate!r}")
    kinds = AUTO_ORDER if surrogate == "auto" else (surrogate,)
    checks, kept, last = [], None, None
    for kind in kinds:
        entry = fit_family_entry(study, rows, spec, family, kind, seed=seed, confidence=confidence, sobol=False,
                                 **options)
        if isinstance(entry, str):
            checks.append({"kind": kind, "passes": False, "reason": entry})
            continue
        last = kind
        if kind == "classified":
            hold = classifier_holdout(study, rows, spec, family, folds=folds, seed=seed, confidence=confidence)
            check = ({"kind": kind, "passes": False, "reason": hold} if isinstance(hold, str)
                     else {"kind": kind, **hold})
        else:
            check = {"kind": kind, "q2": float(entry["q2_loo"]), "q2_min": MIN_USABLE_Q2,
                     "passes": surrogate_usable(entry["q2_loo"])}
        checks.append(check)
        if check["passes"]:
            kept = kind
            break
    shown = kept or (last if surrogate != "auto" else None)
    entry = None if shown is None else fit_family_entry(study, rows, spec, family, shown, seed=seed,
                                                        confidence=confidence, sobol=True, **options)
    return {"family": int(family), "law": study.law, "requested": surrogate, "kind": kept, "checks": checks,
            "entry": entry if isinstance(entry, dict) else None}
