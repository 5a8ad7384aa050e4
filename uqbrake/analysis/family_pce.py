"""Per-family PCE surrogates of the growth rate, their Sobol indices and their validation.

For one tracked family and one friction law, the training set is the store's design rows where the
family is present, the target its growth rate :math:`\\sigma = \\operatorname{Re}\\lambda` [1/s]
(the family's member with the largest real part, as in :func:`uqbrake.modes.tracking.family_rows`).
A :class:`surrogates.PCERegressor` is fitted on the spec's marginals; Sobol indices come from its
coefficients (:func:`uqbrake.stats.sensitivity.pce_sobol`) and the surrogate's instability probability
from fresh Monte Carlo inputs (:func:`uqbrake.stats.probability.surrogate_probability`, scaled by
the family's presence fraction by :func:`uqbrake.stats.probability.presence_scaled`), to be set
against the direct MC occurrence of the same store (:func:`uqbrake.stats.probability.count_probability`).
Randomness the design does not carry (e.g. i.i.d. lining roughness drawn from each realisation's
seed) is noise to the surrogate: it shows as a low leave-one-out :math:`Q^2`.

Usability
---------
A surrogate whose leave-one-out :math:`Q^2` is below :data:`MIN_USABLE_Q2` (0.5) explains less
than half of the growth rate's variance over the declared inputs; its instability probability and
Sobol indices are then no estimates of the study's, and the report shows them as
``"unusable (Q2 = x)"`` (:func:`surrogate_verdict`; JSON: ``surrogate_usable``, ``q2``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["FamilySurrogate", "MIN_USABLE_Q2", "UNUSABLE_REASON", "fit_family_surrogate", "fit_family_surrogates",
           "surrogate_usable", "surrogate_verdict", "PCE_BASES"]

#: Leave-one-out Q^2 below which a family's surrogate is reported as unusable.
MIN_USABLE_Q2 = 0.5

#: PCE bases of :func:`fit_family_surrogate`: those of :data:`surrogates.pce.BASES`, or "best" (both
#: fitted, the larger leave-one-out Q^2 kept)
PCE_BASES = ("isoprobabilistic", "native", "best")

#: The report's sentence saying why (formatted with the threshold).
UNUSABLE_REASON = ("A surrogate whose leave-one-out Q² is below {q2_min:g} explains less than half of the "
                   "growth rate's variance over the declared inputs (e.g. where randomness that is not an input, "
                   "such as i.i.d. lining roughness, decides the growth rate), so its probability of instability "
                   "and its Sobol indices are no estimates of the study's: they are shown as unusable and the "
                   "direct Monte Carlo occurrence is the estimate.")


def surrogate_usable(q2, q2_min: float = MIN_USABLE_Q2) -> bool:
    """Whether a surrogate with leave-one-out ``q2`` is usable: finite and at least ``q2_min``."""
    return bool(np.isfinite(q2) and q2 >= q2_min)


def surrogate_verdict(q2, q2_min: float = MIN_USABLE_Q2) -> str | None:
    """``None`` for a usable surrogate, else ``"unusable (Q2 = -0.02)"`` (two decimals)."""
    return None if surrogate_usable(q2, q2_min) else f"unusable (Q2 = {q2:.2f})"


@dataclass(frozen=True)
class FamilySurrogate:
    """PCE of one family's growth rate under one law.

    Attributes
    ----------
    family : int
    law : str
    n_train : int
        Realisations where the family is present (training points).
    n : int
        Realisations of the law.
    q2_loo : float
        ``1 -`` corrected relative leave-one-out error of the PCE.
    degree : int
        Selected total degree.
    sobol : :class:`uqbrake.stats.sensitivity.SobolResult`
        One output (``"family F (law)"``).
    observed, fitted : ndarray, shape (n_train,)
        Training growth rates [1/s] and the PCE's predictions there.
    p_direct : float
        Direct MC occurrence ``k_unstable / n``.
    p_surrogate, p_surrogate_lo, p_surrogate_hi : float
        ``(n_train / n) * P[sigma_hat > 0]`` over ``n_mc`` fresh inputs, with the surrogate's interval
        (sampling and bootstrap spread) scaled the same way: the family's presence is taken from the
        store, its instability from the surrogate.
    n_mc : int
    model : PCERegressor or None
        The fitted PCE (not serialised), e.g. for SALib indices of its instability indicator.
    basis : str
        Its polynomial basis (:data:`surrogates.pce.BASES`).
    q2_by_basis : dict of str -> float
        LOO :math:`Q^2` of every basis tried (``basis="best"`` tries both and keeps the larger).
    """

    family: int
    law: str
    n_train: int
    n: int
    q2_loo: float
    degree: int
    sobol: object
    observed: np.ndarray
    fitted: np.ndarray
    p_direct: float
    p_surrogate: float
    p_surrogate_lo: float
    p_surrogate_hi: float
    n_mc: int
    model: object = field(default=None, repr=False, compare=False)
    basis: str = "isoprobabilistic"
    q2_by_basis: dict = field(default_factory=dict)

    def __post_init__(self):
        if not (0 < self.n_train <= self.n):
            raise ValueError(f"need 0 < n_train <= n, got n_train = {self.n_train}, n = {self.n}")
        if np.shape(self.observed) != (self.n_train,) or np.shape(self.fitted) != (self.n_train,):
            raise ValueError(f"observed/fitted must have shape ({self.n_train},), got {np.shape(self.observed)}, "
                             f"{np.shape(self.fitted)}")
        if not (self.p_surrogate_lo - 1e-12 <= self.p_surrogate <= self.p_surrogate_hi + 1e-12):
            raise ValueError(f"surrogate interval [{self.p_surrogate_lo}, {self.p_surrogate_hi}] does not contain "
                             f"{self.p_surrogate}")

    @property
    def usable(self) -> bool:
        """Leave-one-out :math:`Q^2` at least :data:`MIN_USABLE_Q2` (see the module docstring)."""
        return surrogate_usable(self.q2_loo)

    def to_dict(self) -> dict:
        """JSON-ready summary (no arrays).

        ``surrogate_usable`` and ``q2`` (= ``q2_loo``) say whether ``p_surrogate`` and ``sobol``
        are estimates; where not, ``verdict`` is the report's ``"unusable (Q2 = x)"`` and the
        numbers are kept for diagnosis only."""
        return {"family": self.family, "law": self.law, "n_train": self.n_train, "n": self.n,
                "q2_loo": self.q2_loo, "q2": self.q2_loo, "surrogate_usable": self.usable,
                "q2_min_usable": MIN_USABLE_Q2, "verdict": surrogate_verdict(self.q2_loo),
                "degree": self.degree, "p_direct": self.p_direct,
                "p_surrogate": self.p_surrogate, "p_surrogate_ci": [self.p_surrogate_lo, self.p_surrogate_hi],
                "n_mc": self.n_mc, "sobol": self.sobol.to_dict(), "basis": self.basis,
                "q2_by_basis": dict(self.q2_by_basis)}


def inputs_problem(study, spec) -> str | None:
    """Why a surrogate of ``study``'s families cannot be fitted on its design (``None`` if it can):
    no uncertain parameter, or design columns without a marginal in ``spec``."""
    names = list(study.param_names)
    if not names:
        return "no uncertain parameters in the design"
    missing = [nm for nm in names if nm not in spec.parameters]
    if missing:
        return f"design columns {missing} have no marginal in the spec"
    return None


def fit_family_surrogate(study, rows, spec, family: int, *, max_degree: int = 3, n_bootstrap: int = 20,
                         n_mc: int = 20000, seed: int = 0, confidence: float = 0.95,
                         basis: str = "isoprobabilistic"):
    """Fit the PCE of ``family``'s growth rate on ``study`` (see the module docstring).

    Parameters
    ----------
    study : :class:`uqbrake.analysis.occurrence.StudyRealisations`
    rows : pandas.DataFrame
        :meth:`uqbrake.modes.tracking.TrackingResult.family_rows` (any realisations; those of ``study`` are used).
    spec : :class:`uqbrake.study.spec.StudySpec`
        For the marginals of the design columns (and roughness groups).
    family : int
    max_degree, n_bootstrap : int
        PCE settings (:class:`surrogates.PCERegressor`).
    n_mc : int
        Fresh inputs for the surrogate probability.
    seed : int
        Seeds the bootstrap and the fresh inputs.
    basis : {"isoprobabilistic", "native", "best"}
        The PCE's polynomials: Legendre/Hermite of the iso-probabilistic germ, orthonormal to each
        input's own distribution, or both fitted and the larger leave-one-out :math:`Q^2` kept.

    Returns
    -------
    FamilySurrogate or str
        A string says why no surrogate was fitted (too few points, constant target, no marginals).
    """
    from surrogates import PCERegressor
    from uqbrake.stats.probability import count_probability, presence_scaled, surrogate_probability
    from uqbrake.stats.sensitivity import pce_sobol

    names = list(study.param_names)
    d = len(names)
    problem = inputs_problem(study, spec)
    if problem:
        return problem
    pos = {rid: i for i, rid in enumerate(study.ids)}
    g = rows[(rows["family"] == family) & rows["realisation"].isin(pos)]
    n_train = len(g)
    if n_train < d + 3:
        return f"present in {n_train} of {study.n} realisations; a PCE needs at least d + 3 = {d + 3}"
    X = study.params[[pos[r] for r in g["realisation"]]]
    y = g["real_part"].to_numpy(float)
    if np.ptp(y) <= 1e-12 * max(1.0, float(np.abs(y).max())):
        return "growth rate constant over the realisations"
    marginals = [spec.parameters[nm] for nm in names]
    if basis not in PCE_BASES:
        raise ValueError(f"PCE basis must be one of {PCE_BASES}, got {basis!r}")
    fits = {}
    for b in (("isoprobabilistic", "native") if basis == "best" else (basis,)):
        fits[b] = PCERegressor(marginals, max_degree=max_degree, n_bootstrap=n_bootstrap, random_state=seed,
                               basis=b).fit(X, y)
    q2s = {b: float(1.0 - np.ravel(m.loo_error_)[0]) for b, m in fits.items()}
    chosen = max(q2s, key=lambda b: (q2s[b], b == "isoprobabilistic"))  # a tie keeps the iso-probabilistic one
    pce = fits[chosen]
    label = f"family {family} ({study.law})"
    groups = {k: v for k, v in spec.parameter_groups().items() if len(v) > 1}
    sob = pce_sobol(pce, names=names, outputs=[label], groups=groups or None, confidence=confidence)
    pr = presence_scaled(surrogate_probability(pce, marginals, threshold=0.0, n_samples=n_mc, seed=seed,
                                               n_draws=n_bootstrap, n_draw_points=min(1000, n_mc),
                                               confidence=confidence), n_train, study.n)
    direct = count_probability(int(np.sum(g["unstable"].to_numpy(bool))), study.n, confidence=confidence)
    return FamilySurrogate(
        family=int(family), law=study.law, n_train=n_train, n=study.n,
        q2_loo=float(1.0 - np.ravel(pce.loo_error_)[0]), degree=int(np.ravel(pce.degree_)[0]), sobol=sob,
        observed=y, fitted=np.asarray(pce.predict(X), float).ravel(), p_direct=float(direct.p[0]),
        p_surrogate=float(pr.p[0]), p_surrogate_lo=float(pr.low[0]), p_surrogate_hi=float(pr.high[0]),
        n_mc=int(n_mc), model=pce, basis=chosen, q2_by_basis=q2s)


def fit_family_surrogates(analysis, families, **options):
    """:func:`fit_family_surrogate` for every ``family`` and law of a
    :class:`~uqbrake.analysis.study.StudyAnalysis` with a spec.

    Returns
    -------
    fitted : list of FamilySurrogate
    skipped : list of (family, law, reason)
    """
    rows = analysis.tracking.family_rows()
    fitted, skipped = [], []
    for fam in families:
        for st in analysis.studies:
            spec = analysis.specs.get(st.law)
            if spec is None:
                skipped.append((int(fam), st.law, "study spec not available"))
                continue
            res = fit_family_surrogate(st, rows, spec, int(fam), **options)
            if isinstance(res, str):
                skipped.append((int(fam), st.law, res))
            else:
                fitted.append(res)
    return fitted, skipped
