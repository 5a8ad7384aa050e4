"""One surrogate of one tracked family's growth rate under one law, of any kind (PCE, GP, classified).

The training set (:func:`family_training_set`) is the design rows of the study where the family
is present, the target its growth rate :math:`\\sigma = \\operatorname{Re}\\lambda` [1/s] and its
CEA instability flag (``unstable`` of :func:`uqbrake.modes.tracking.family_rows`). Kinds
(:data:`KINDS`):

* ``"pce"`` — :class:`surrogates.PCERegressor` (delegated to
  :func:`uqbrake.analysis.family_pce.fit_family_surrogate`: LOO :math:`Q^2`, Sobol from coefficients,
  bootstrap interval; the instability indicator :math:`1[\\hat\\sigma > 0]`'s Sobol indices by
  SALib on the PCE, ``sobol.indicator``);
* ``"gp"`` — :class:`surrogates.GPRegressor` (anisotropic Matérn 5/2 + noise); :math:`Q^2` from the
  analytic GP leave-one-out residuals, interval from joint posterior draws, Sobol by SALib
  (``sample.sobol`` + ``analyze.sobol``) on the posterior mean with bootstrap intervals, and of
  the instability indicator :math:`1[\\hat\\sigma > 0]` of that mean (``sobol.indicator``);
* ``"classified"`` — :class:`surrogates.ClassifiedGrowthSurrogate` with GP sides: a GP classifier
  of the CEA flag decides stable/unstable, GP regressions give the growth rate on each side (the
  remedy for the kink, and for undamped models whose stable side is :math:`\\sigma \\equiv 0`,
  where the sign of any regression of :math:`\\sigma` is round-off); :math:`Q^2` from the sides' GP
  leave-one-out residuals (classifier not left out); the probability is the mean over fresh inputs
  of the classifier's :math:`p(x) = P[\\text{unstable} \\mid x]` (``ClassifiedGrowthSurrogate.probability``,
  not the fraction of inputs where the most likely label is unstable, which is 0 for a label
  that stays random given the inputs), its surrogate error from latent draws of the classifier
  pushed through its link; Sobol by SALib of the growth rate and, as the indicator's, of
  :math:`p(x)` (``sobol.indicator``: the classifier's smooth version of the 0/1 label).

Every probability and interval here is computed by :mod:`uqbrake.stats.probability`
(:func:`~uqbrake.stats.probability.surrogate_probability`, :func:`~uqbrake.stats.probability.presence_scaled`,
and :func:`~uqbrake.stats.probability.count_probability` for the direct MC occurrence).

GPs are fitted from one start of the likelihood optimiser (restarts were measured to cost 3-7x
the time on the 2-core machine for the Hoffmann stores).

Absent families
---------------
As in :mod:`uqbrake.stats.mc`, a family absent from a realisation counts as stable there.

* ``pce``, ``gp``: the regression is fitted on the realisations where the family is present, and
  its probability scaled by the presence fraction of the training store,
  :math:`\\hat P = (n_\\text{present}/n)\\, P[\\hat\\sigma(X) > 0]` (interval scaled alike;
  :func:`uqbrake.stats.probability.presence_scaled`). This
  treats presence as independent of the inputs; a family whose presence depends on them shows it
  as a gap between surrogate and direct MC in :mod:`uqbrake.analysis.validation`.
* ``classified``: the classifier learns every realisation, absent ones labelled stable, and the
  growth-rate regressions the present ones; :math:`\\hat P = E[p(X)]` needs no independence.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from types import MappingProxyType

import numpy as np

__all__ = ["KINDS", "INDICATOR_OF", "explained_share", "family_all_realisations", "fit_quietly",
           "family_training_set", "fit_family_entry", "input_effects", "prefix_study", "make_surrogate", "salib_entry"]

#: Surrogate kinds of :func:`fit_family_entry`.
KINDS = ("pce", "gp", "classified")


def prefix_study(study, n: int):
    """The first ``n`` realisations (design order) of a :class:`uqbrake.analysis.occurrence.StudyRealisations`."""
    n = int(n)
    if not (1 <= n <= study.n):
        raise ValueError(f"prefix size must lie in [1, {study.n}], got {n}")
    return replace(study, ids=study.ids[:n], records=study.records[:n], params=study.params[:n])


def family_training_set(study, rows, family: int):
    """Inputs, growth rates and CEA flags of ``family`` over the realisations of ``study`` where it is present.

    Returns
    -------
    X : ndarray, shape (n_present, d)
    sigma : ndarray, shape (n_present,) [1/s]
    unstable : ndarray of bool, shape (n_present,)
    """
    pos = {rid: i for i, rid in enumerate(study.ids)}
    g = rows[(rows["family"] == family) & rows["realisation"].isin(pos)]
    X = np.asarray(study.params, float)[[pos[r] for r in g["realisation"]]].reshape(len(g), len(study.param_names))
    return X, g["real_part"].to_numpy(float), g["unstable"].to_numpy(bool)


def family_all_realisations(study, rows, family: int):
    """All realisations of ``study``: inputs (n, d), growth rate (``nan`` where ``family`` is absent),
    CEA flag (``False`` where absent)."""
    pos = {rid: i for i, rid in enumerate(study.ids)}
    g = rows[(rows["family"] == family) & rows["realisation"].isin(pos)]
    idx = np.array([pos[r] for r in g["realisation"]], dtype=int)
    sigma = np.full(study.n, np.nan)
    unstable = np.zeros(study.n, bool)
    sigma[idx] = g["real_part"].to_numpy(float)
    unstable[idx] = g["unstable"].to_numpy(bool)
    return np.asarray(study.params, float).reshape(study.n, -1), sigma, unstable


def make_surrogate(kind: str, marginals, *, seed: int = 0, max_degree: int = 3, n_bootstrap: int = 20,
                   classifier=None):
    """An unfitted surrogate of ``kind`` (see the module docstring); ``classifier`` (classified
    kind only) is a classifier already fitted to the family's labels (one column of a batch)."""
    from surrogates import ClassifiedGrowthSurrogate, GPRegressor, PCERegressor

    if kind == "pce":
        return PCERegressor(marginals, max_degree=max_degree, n_bootstrap=n_bootstrap, random_state=seed)
    if kind == "gp":
        return GPRegressor(n_restarts_optimizer=0, random_state=seed)
    if kind == "classified":
        return ClassifiedGrowthSurrogate(GPRegressor(n_restarts_optimizer=0, random_state=seed),
                                         classifier=classifier, prefit=classifier is not None)
    raise ValueError(f"surrogate kind must be one of {KINDS}, got {kind!r}")


def fit_quietly(model, X, y, unstable=None):
    """``model.fit(X, y)`` (``unstable=`` for the classified kind) with scikit-learn's convergence
    warnings silenced: one start of the likelihood optimiser is the documented choice here."""
    from sklearn.exceptions import ConvergenceWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        if unstable is None:
            return model.fit(X, y)
        return model.fit(X, y, unstable=unstable)


def _q2(kind, model, X, y, unstable):
    """``(q2, method)``: 1 - mean squared leave-one-out residual / variance of ``y``.

    GP: analytic LOO at the fitted hyperparameters. Classified: the same per side (the unstable
    side's LOO prediction of :math:`\\sigma^2` mapped back by the square root), with each point on
    the side of its training label: the classifier is not left out, so misclassification near
    the onset does not show in this :math:`Q^2`.
    """
    var = float(np.var(y))
    if kind == "gp":
        r = np.ravel(model.loo_residuals())
        return float(1.0 - np.mean(r * r) / var), "loo"
    pred = np.empty_like(y)
    for side, reg, const in ((unstable, model.unstable_regressor_, model.unstable_constant_),
                             (~unstable, model.stable_regressor_, model.stable_constant_)):
        if not side.any():
            continue
        target = y[side] ** 2 if side is unstable else y[side]
        loo = target - np.ravel(reg.loo_residuals()) if reg is not None else np.full(side.sum(), const)
        pred[side] = np.sqrt(np.maximum(loo, 0.0)) if side is unstable else loo
    r = y - pred
    return float(1.0 - np.mean(r * r) / var), "loo per side"


#: What the instability-indicator Sobol indices of each kind are of (``sobol.indicator.of``).
INDICATOR_OF = MappingProxyType({
    "pce": "1[PCE > 0]: the indicator of instability of the PCE growth rate (SALib on the PCE)",
    "gp": "1[GP mean > 0]: the indicator of instability of the posterior-mean growth rate",
    "classified": "p(x) = P[unstable | x] of the classifier (ClassifiedGrowthSurrogate.probability)",
})


def _salib_indices(predict, marginals, names, groups, seed, n_base, confidence, **options) -> dict:
    """``{S1, ST, S1_conf, ST_conf: {input: value}, groups: {group: {...}}}`` by SALib on ``predict``."""
    from uqbrake.stats.sensitivity import salib_sobol

    res = salib_sobol(predict, marginals, n_base=n_base, names=names, seed=seed, confidence=confidence, **options)
    out = {key: dict(zip(res.names, getattr(res, key)[:, 0].tolist(), strict=True))
           for key in ("S1", "ST", "S1_conf", "ST_conf")}
    out["groups"] = {}
    if groups:
        gres = salib_sobol(predict, marginals, n_base=n_base, names=names, groups=groups, seed=seed,
                           confidence=confidence, **options)
        for j, g in enumerate(gres.names):
            if g in groups:
                out["groups"][g] = {"S1": float(gres.S1[j, 0]), "ST": float(gres.ST[j, 0]),
                                    "S1_conf": float(gres.S1_conf[j, 0]), "ST_conf": float(gres.ST_conf[j, 0])}
    return out


def salib_entry(model, marginals, names, groups, seed, n_base, confidence, kind=None):
    """SALib Sobol indices of the growth rate ``model.predict`` and, for ``kind`` in
    :data:`INDICATOR_OF`, of the instability indicator under ``"indicator"`` (with ``of`` saying
    what it is of; ``reason`` instead of indices where it is constant over the SALib sample)."""
    out = _salib_indices(model.predict, marginals, names, groups, seed, n_base, confidence)
    out["method"] = "salib"
    if kind in INDICATOR_OF:
        out["indicator"] = _indicator_indices(kind, model, marginals, names, groups, seed, n_base, confidence)
    return out


def _indicator_indices(kind, model, marginals, names, groups, seed, n_base, confidence) -> dict:
    """``sobol.indicator`` of a fitted ``model`` of ``kind``: SALib indices of ``model.probability``
    (classified) or of :math:`1[\\text{model.predict} > 0]`, with ``of`` from :data:`INDICATOR_OF`."""
    if kind == "classified":
        ind = _salib_indices(model.probability, marginals, names, groups, seed, n_base, confidence)
    else:
        ind = _salib_indices(model.predict, marginals, names, groups, seed, n_base, confidence,
                             indicator_threshold=0.0)
    if all(np.isnan(v) for v in ind["S1"].values()):
        ind = {"reason": "constant over the SALib sample (stable or unstable everywhere): indices undefined"}
    return {"of": INDICATOR_OF[kind], **ind}


def fit_family_entry(study, rows, spec, family: int, kind: str = "pce", *, max_degree: int = 3,
                     n_bootstrap: int = 20, n_mc: int = 20000, n_draws: int = 100, seed: int = 0,
                     confidence: float = 0.95, sobol: bool = True, sobol_n_base: int = 2**10,
                     classifier=None, pce_basis: str = "isoprobabilistic") -> dict | str:
    """JSON-ready surrogate entry of ``family`` under ``study``'s law, or a string saying why none was fitted.

    Parameters
    ----------
    study : :class:`uqbrake.analysis.occurrence.StudyRealisations`
    rows : pandas.DataFrame
        :meth:`uqbrake.modes.tracking.TrackingResult.family_rows` of a tracking that includes ``study``.
    spec : :class:`uqbrake.study.spec.StudySpec`
        Marginals of the design columns and roughness groups.
    family : int
    kind : {"pce", "gp", "classified"}
    max_degree, n_bootstrap : int
        PCE settings.
    n_mc : int
        Fresh inputs behind the surrogate probability.
    n_draws : int
        GP posterior (or classifier latent) draws behind the surrogate-error part of the interval.
    seed : int
        Seeds the fits, the draws, the fresh inputs and SALib.
    confidence : float
    sobol : bool
        Compute Sobol indices (SALib for GP kinds: ``sobol_n_base (d + 2)`` predictions, twice with groups).
    sobol_n_base : int
        SALib base sample size (power of 2).
    classifier : fitted classifier, optional
        The classified kind's classifier, already fitted to this family's labels over every
        realisation (:func:`uqbrake.analysis.store_fit.batched_classifiers`); default: fitted here.
    pce_basis : {"isoprobabilistic", "native", "best"}
        The PCE kind's polynomials (:data:`uqbrake.analysis.family_pce.PCE_BASES`); the entry says
        which it used (``basis``) and the Q2 of each tried (``q2_by_basis``).

    Returns
    -------
    dict or str
        ``family, law, kind, n_train, n, q2_loo, q2_method, degree, p_unstable, p_unstable_surrogate,
        p_ci_surrogate, n_mc, sobol {S1, ST, groups}``; ``p_unstable`` is the direct MC occurrence
        of ``study`` (absent = stable), ``degree`` the PCE degree (``None`` for the GP kinds). The GP
        kinds add ``p_ci_sampling`` (the interval without the surrogate error) and the SALib
        bootstrap half-widths ``sobol.S1_conf``, ``sobol.ST_conf`` (and per group). Every kind
        adds (with ``sobol``) ``sobol.indicator`` (``of``, ``S1``, ``ST``, ``S1_conf``,
        ``ST_conf``, ``groups``): SALib indices of the instability indicator, of
        :math:`1[\\hat\\sigma > 0]` for ``pce`` and ``gp``, of the classifier's
        :math:`P[\\text{unstable} \\mid x]` for ``classified`` (:data:`INDICATOR_OF`).
    """
    if kind == "pce":
        return _pce_entry(study, rows, spec, family, max_degree=max_degree, n_bootstrap=n_bootstrap, n_mc=n_mc,
                          seed=seed, confidence=confidence, sobol=sobol, sobol_n_base=sobol_n_base,
                          basis=pce_basis)
    if kind not in KINDS:
        raise ValueError(f"surrogate kind must be one of {KINDS}, got {kind!r}")
    from uqbrake.analysis.family_pce import inputs_problem
    from uqbrake.stats.probability import count_probability, presence_scaled, surrogate_probability

    names = list(study.param_names)
    d = len(names)
    problem = inputs_problem(study, spec)
    if problem:
        return problem
    X, y, unstable = family_training_set(study, rows, family)
    n_train = len(y)
    if n_train < d + 3:
        return f"present in {n_train} of {study.n} realisations; a {kind} surrogate needs at least d + 3 = {d + 3}"
    if np.ptp(y) <= 1e-12 * max(1.0, float(np.abs(y).max())):
        return "growth rate constant over the realisations"
    marginals = [spec.parameters[nm] for nm in names]
    if kind == "classified":  # every realisation: the classifier learns absent = stable
        model = fit_quietly(make_surrogate(kind, marginals, seed=seed, classifier=classifier),
                            *family_all_realisations(study, rows, family))
    else:
        model = fit_quietly(make_surrogate(kind, marginals, seed=seed), X, y, None)
    q2, q2_method = _q2(kind, model, X, y, unstable)
    pr = surrogate_probability(model, marginals, threshold=0.0, n_samples=n_mc, seed=seed, n_draws=n_draws,
                               n_draw_points=min(1000, n_mc), confidence=confidence)
    if kind != "classified":  # fitted where present: presence from the store
        pr = presence_scaled(pr, n_train, study.n)
    groups = {k: v for k, v in spec.parameter_groups().items() if len(v) > 1}
    sob = salib_entry(model, marginals, names, groups, seed, sobol_n_base, confidence, kind) if sobol else {}
    extra = {"explained_share": explained_share(model, marginals, n_mc, seed)} if kind == "classified" else {}
    if sobol:
        scale = 1.0 if kind == "classified" else n_train / study.n
        extra["input_effects"] = input_effects(_probability_of(kind, model, scale), marginals, names, n_mc, seed)
    return {**extra, "family": int(family), "law": study.law, "kind": kind, "n_train": n_train, "n": study.n,
            "q2_loo": q2, "q2_method": q2_method, "degree": None,
            "p_unstable": float(count_probability(int(unstable.sum()), study.n, confidence=confidence).p[0]),
            "p_unstable_surrogate": float(pr.p[0]),
            "p_ci_surrogate": [float(pr.low[0]), float(pr.high[0])],
            "p_ci_sampling": [float(pr.sampling_low[0]), float(pr.sampling_high[0])],
            "n_mc": int(n_mc), "sobol": sob}


def explained_share(model, marginals, n_samples: int = 20000, seed: int = 0) -> float:
    """Share of the instability indicator's variance that the declared inputs explain,
    :math:`\\operatorname{Var}[p(X)] / (P (1 - P))` with :math:`p(x) = P[\\text{unstable} \\mid x]`
    the classifier's probability and :math:`P = E[p(X)]`, over ``n_samples`` fresh inputs.

    The indicator :math:`1[\\text{unstable}]` of a realisation depends on the declared inputs
    :math:`X` and on randomness that is not an input (i.i.d. roughness drawn from the seed); its
    variance is :math:`P(1-P)`, of which :math:`\\operatorname{Var}[E[1 \\mid X]] =
    \\operatorname{Var}[p(X)]` is explained by :math:`X`. The indicator's Sobol index of an input
    is therefore this share times the Sobol index of :math:`p(x)`; ``1 -`` the share belongs to the
    randomness that is not an input. ``nan`` where :math:`P` is 0 or 1.
    """
    from surrogates import InputMap

    X = InputMap(tuple(marginals)).sample(int(n_samples), seed)
    p = np.asarray(model.probability(X), float).ravel()
    P = float(p.mean())
    if not 0.0 < P < 1.0:
        return float("nan")
    return float(min(1.0, np.var(p) / (P * (1.0 - P))))


def _probability_of(kind: str, model, scale: float):
    """``x -> P[unstable | x]`` of a fitted surrogate: the classifier's probability, or a regression's
    indicator :math:`1[\\hat\\sigma(x) > 0]` times the family's presence fraction ``scale``."""
    if kind == "classified":
        return model.probability
    return lambda X: scale * (np.ravel(model.predict(X)) > 0.0)


def input_effects(probability, marginals, names, n_samples: int = 20000, seed: int = 0) -> dict:
    """What moving one input does to the probability of instability, the others kept random.

    For each input, :math:`E[p(X) \\mid X_i \\text{ in its lower third}]` and in its upper third
    (terciles of its marginal), over ``n_samples`` fresh inputs (the same sample for every input):
    "family F is unstable in 12 % of brakes with ``mu_c`` in its lower third, 41 % in its upper".

    Parameters
    ----------
    probability : callable ``X (n, d) -> p (n,)``
    marginals : sequence of marginals with ``ppf`` (length d)
    names : sequence of str (length d)
    n_samples : int
    seed : int

    Returns
    -------
    dict name -> {"low": P, "high": P, "low_range": [x_lo, x_1/3], "high_range": [x_2/3, x_hi]}
        Probabilities as fractions; ranges in the input's unit (the 0.5 % and 99.5 % quantiles
        stand in for unbounded ends).
    """
    from surrogates import InputMap

    U = np.random.default_rng(seed).random((int(n_samples), len(marginals)))
    X = InputMap(tuple(marginals)).from_unit(U)
    p = np.asarray(probability(X), float).ravel()
    out = {}
    for j, (nm, m) in enumerate(zip(names, marginals, strict=True)):
        lo, hi = U[:, j] < 1.0 / 3.0, U[:, j] > 2.0 / 3.0
        q = [float(m.ppf(v)) for v in (0.005, 1.0 / 3.0, 2.0 / 3.0, 0.995)]
        out[str(nm)] = {"low": float(p[lo].mean()), "high": float(p[hi].mean()), "low_range": q[:2],
                        "high_range": q[2:]}
    return out


def _pce_entry(study, rows, spec, family, *, sobol=True, sobol_n_base=2**10, **options):
    from uqbrake.analysis.family_pce import fit_family_surrogate

    res = fit_family_surrogate(study, rows, spec, int(family), **options)
    if isinstance(res, str):
        return res
    sob = next(iter(res.sobol.to_dict()["outputs"].values()))  # one output: this family
    sob = {"S1": sob.get("S1", {}), "ST": sob.get("ST", {}), "groups": sob.get("groups", {})}
    if sobol:
        names = list(study.param_names)
        marginals = [spec.parameters[nm] for nm in names]
        groups = {k: v for k, v in spec.parameter_groups().items() if len(v) > 1}
        sob["indicator"] = _indicator_indices("pce", res.model, marginals, names, groups, options.get("seed", 0),
                                              sobol_n_base, options.get("confidence", 0.95))
    extra = {}
    if sobol:
        extra["input_effects"] = input_effects(_probability_of("pce", res.model, res.n_train / res.n), marginals,
                                               names, res.n_mc, options.get("seed", 0))
    return {**extra, "family": res.family, "law": res.law, "kind": "pce", "n_train": res.n_train, "n": res.n,
            "q2_loo": res.q2_loo, "q2_method": "loo", "degree": res.degree, "p_unstable": res.p_direct,
            "p_unstable_surrogate": res.p_surrogate, "p_ci_surrogate": [res.p_surrogate_lo, res.p_surrogate_hi],
            "n_mc": res.n_mc, "sobol": sob, "basis": res.basis, "q2_by_basis": dict(res.q2_by_basis)}
