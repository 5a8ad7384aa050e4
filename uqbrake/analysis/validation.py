"""Validation of per-family surrogates against a direct Monte Carlo store of the same study.

A study has a *training* store (a space-filling design, e.g. LHS, of the inputs) and a *direct
MC* store (i.i.d. draws of the same inputs). :func:`validate_surrogates` tracks both jointly (one
:func:`uqbrake.analysis.occurrence.track_studies` call, so a family is the same mode in both), then per
family:

* fits the surrogate (:func:`uqbrake.analysis.family_fit.fit_family_entry`, kinds ``pce``, ``gp``,
  ``classified``) on the whole training store: :math:`Q^2` (PCE / GP leave-one-out, per side for
  ``classified``) and :math:`\\hat P_\\text{sur}` with its interval (sampling + surrogate error);
* the direct MC occurrence :math:`\\hat P_\\text{MC} = k/n` with its Clopper–Pearson interval
  (:func:`uqbrake.stats.probability.count_probability`, where every probability here is computed);
* convergence: the same fit on nested prefixes (first ``n`` realisations in design order) of the
  training store, :math:`|\\hat P_\\text{sur}(n) - \\hat P_\\text{MC}|` for ``n`` in ``sizes``.
  A prefix of an LHS is not itself a Latin hypercube, only a subsample of one.

Absent families: as in :mod:`uqbrake.stats.mc`, a family absent from a realisation counts as
stable there, in both stores: :math:`\\hat P_\\text{MC}` divides by all MC realisations, and the
surrogate probability is scaled by the family's presence fraction in the training prefix
(``pce``, ``gp``) or has the classifier learn absent = stable (``classified``; see
:mod:`uqbrake.analysis.family_fit`). A family present in fewer training realisations of a prefix than the
surrogate needs gets no value at that size (``null``), and is listed under ``skipped`` when this
holds for the whole store.

:func:`validation_markdown` writes the table; the convergence chart is
:func:`uqbrake.report.convergence_plot.plot_convergence`'s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence


__all__ = ["FamilyValidation", "ValidationResult", "validate_surrogates", "validation_markdown", "mc_occurrence",
           "DEFAULT_SIZES"]

#: Training sizes of the convergence study.
DEFAULT_SIZES = (25, 50, 100, 200)


@dataclass(frozen=True)
class FamilyValidation:
    """Surrogate against direct MC for one family.

    Attributes
    ----------
    family : int
    freq_hz_median : float
        Median frequency [Hz] over the MC realisations where the family is present.
    n_present_train, n_present_mc : int
        Realisations of each store where the family is present.
    q2 : float
        :math:`Q^2` of the surrogate fitted on the whole training store.
    q2_method : str
        ``"loo"`` or ``"loo per side"`` (classified).
    p_surrogate : float
    p_surrogate_ci : (float, float)
        Interval of the surrogate probability (sampling + surrogate error).
    p_mc : float
        ``k_unstable / n_mc`` (absent = stable).
    p_mc_ci : (float, float)
        Clopper–Pearson interval of ``p_mc``.
    sizes : tuple of int
        Training prefix sizes of the convergence study.
    p_by_size : tuple of float or None
        Surrogate probability per size (``None`` where too few training points).
    ci_by_size : tuple of (float, float) or None
    """

    family: int
    freq_hz_median: float
    n_present_train: int
    n_present_mc: int
    q2: float
    q2_method: str
    p_surrogate: float
    p_surrogate_ci: tuple
    p_mc: float
    p_mc_ci: tuple
    sizes: tuple
    p_by_size: tuple
    ci_by_size: tuple

    def __post_init__(self):
        if not (len(self.sizes) == len(self.p_by_size) == len(self.ci_by_size)):
            raise ValueError(f"sizes, p_by_size and ci_by_size disagree in length: {len(self.sizes)}, "
                             f"{len(self.p_by_size)}, {len(self.ci_by_size)}")
        lo, hi = self.p_mc_ci
        if not (lo - 1e-12 <= self.p_mc <= hi + 1e-12):
            raise ValueError(f"MC interval [{lo}, {hi}] does not contain p_mc = {self.p_mc}")

    @property
    def error(self) -> float:
        """:math:`|\\hat P_\\text{sur} - \\hat P_\\text{MC}|` at the whole training store."""
        return abs(self.p_surrogate - self.p_mc)

    @property
    def tolerance(self) -> float:
        """Sum of the two intervals' half-widths: the error one expects to stay below."""
        return 0.5 * (self.p_surrogate_ci[1] - self.p_surrogate_ci[0]) + 0.5 * (self.p_mc_ci[1] - self.p_mc_ci[0])

    @property
    def agrees(self) -> bool:
        """The two intervals overlap."""
        return bool(self.p_surrogate_ci[0] <= self.p_mc_ci[1] and self.p_mc_ci[0] <= self.p_surrogate_ci[1])

    @property
    def error_by_size(self) -> tuple:
        return tuple(None if p is None else abs(p - self.p_mc) for p in self.p_by_size)

    def to_dict(self) -> dict:
        return {"family": self.family, "freq_hz_median": self.freq_hz_median,
                "n_present_train": self.n_present_train, "n_present_mc": self.n_present_mc,
                "q2": self.q2, "q2_method": self.q2_method,
                "p_surrogate": self.p_surrogate, "p_surrogate_ci": list(self.p_surrogate_ci),
                "p_mc": self.p_mc, "p_mc_ci": list(self.p_mc_ci), "error": self.error,
                "tolerance": self.tolerance, "agrees": self.agrees,
                "convergence": [{"n_train": n, "p_surrogate": p, "p_surrogate_ci": None if c is None else list(c),
                                 "error": e}
                                for n, p, c, e in zip(self.sizes, self.p_by_size, self.ci_by_size,
                                                      self.error_by_size, strict=True)]}


@dataclass(frozen=True)
class ValidationResult:
    """Validation of one surrogate kind on one law (training store against direct MC store)."""

    law: str
    surrogate: str
    train_store: str
    mc_store: str
    n_train: int
    n_mc: int
    confidence: float
    families: tuple
    skipped: tuple = ()
    options: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"law": self.law, "surrogate": self.surrogate, "train_store": self.train_store,
                "mc_store": self.mc_store, "n_train": self.n_train, "n_mc": self.n_mc,
                "confidence": self.confidence, "absent": "stable (counted in n, not unstable)",
                "options": dict(self.options), "families": [f.to_dict() for f in self.families],
                "skipped": [dict(s) for s in self.skipped]}


def mc_occurrence(rows, mc_study, family, confidence):
    """Direct MC occurrence of ``family`` in ``mc_study`` (absent = stable): ``(p, (lo, hi)
    Clopper–Pearson, realisations where present, median frequency [Hz])``."""
    from uqbrake.stats.probability import count_probability

    g = rows[(rows["family"] == family) & rows["realisation"].isin(set(mc_study.ids))]
    est = count_probability(int(g["unstable"].sum()), mc_study.n, confidence=confidence, method="clopper-pearson")
    freq = float(g["frequency_hz"].median()) if len(g) else float("nan")
    return float(est.p[0]), (float(est.low[0]), float(est.high[0])), int(len(g)), freq


def validate_surrogates(train_dir, mc_dir, *, law: str | None = None, surrogate="pce",
                        sizes: Sequence[int] = DEFAULT_SIZES, families: Sequence[int] | None = None,
                        all_families: bool = False, confidence: float = 0.95, seed: int = 0, n_mc: int = 20000,
                        settings=None, reference=None, max_degree: int = 3):
    """Surrogates of ``train_dir``'s families against the direct MC store ``mc_dir`` (module docstring).

    Parameters
    ----------
    train_dir, mc_dir : path
        Run stores of the same study inputs (training design, direct MC).
    law : str, optional
        Name in the result (default the training store's study name).
    surrogate : {"pce", "gp", "classified"} or a sequence of them
        One validation per kind, on one joint tracking.
    sizes : sequence of int
        Training prefix sizes; sizes above the training store's size are dropped.
    families : sequence of int, optional
        Families to validate; default every family unstable in some realisation of either store
        (``all_families``: every family present in the training store).
    confidence : float
    seed : int
        Seeds every fit and surrogate probability (same seed, same numbers).
    n_mc : int
        Fresh inputs per surrogate probability.
    settings, reference
        Tracker settings and reference id (:func:`uqbrake.analysis.occurrence.track_studies`).
    max_degree : int
        Largest PCE degree.

    Returns
    -------
    ValidationResult, or a list of them (one per kind) when ``surrogate`` is a sequence.

    Raises
    ------
    ValueError
        The two stores have different uncertain parameters, the training store's spec is not
        available, or no size is usable.
    uqbrake.run.store.StoreError
        A folder that is not a store or has no finished realisation.
    """
    from uqbrake.analysis.family_fit import KINDS
    from uqbrake.analysis.occurrence import read_study, track_studies
    from uqbrake.analysis.study import load_store_spec

    kinds = [surrogate] if isinstance(surrogate, str) else list(dict.fromkeys(surrogate))
    bad = [k for k in kinds if k not in KINDS]
    if bad or not kinds:
        raise ValueError(f"surrogate must be one or more of {KINDS}, got {surrogate!r}")
    train = read_study(train_dir, "train")
    mc = read_study(mc_dir, "mc")
    if tuple(train.param_names) != tuple(mc.param_names):
        raise ValueError(f"the stores have different uncertain parameters: training {list(train.param_names)}, "
                         f"MC {list(mc.param_names)}")
    spec = load_store_spec(train.root)
    if spec is None:
        raise ValueError(f"{train.root}: the study spec is not available (needed for the input marginals)")
    law = law or spec.name
    sizes = tuple(sorted({int(s) for s in sizes if 1 <= int(s) <= train.n}))
    if not sizes:
        raise ValueError(f"no training size in [1, {train.n}] among the sizes given")
    tr = track_studies([train, mc], settings=settings, reference=reference)
    rows = tr.family_rows()
    if families is None:
        pres = rows[rows["realisation"].isin(set(train.ids))]
        fams = sorted(int(f) for f in pres["family"].unique()) if all_families else \
            sorted(int(f) for f in rows.loc[rows["unstable"].astype(bool), "family"].unique())
    else:
        fams = [int(f) for f in families]
    opts = dict(n_mc=n_mc, seed=seed, confidence=confidence, max_degree=max_degree)
    results = [_validate_kind(kind, train, mc, rows, spec, fams, sizes, law, confidence, opts) for kind in kinds]
    return results[0] if isinstance(surrogate, str) else results


def _validate_kind(surrogate, train, mc, rows, spec, fams, sizes, law, confidence, opts) -> ValidationResult:
    from uqbrake.analysis.family_fit import fit_family_entry, prefix_study

    out, skipped = [], []
    for fam in fams:
        p_mc, ci_mc, n_mc_present, freq = mc_occurrence(rows, mc, fam, confidence)
        full = fit_family_entry(train, rows, spec, fam, surrogate, sobol=False, **opts)
        if isinstance(full, str):
            skipped.append({"family": fam, "reason": full, "p_mc": p_mc, "p_mc_ci": list(ci_mc)})
            continue
        p_by, ci_by = [], []
        for n in sizes:
            e = full if n == train.n else fit_family_entry(prefix_study(train, n), rows, spec, fam, surrogate,
                                                            sobol=False, **opts)
            p_by.append(None if isinstance(e, str) else float(e["p_unstable_surrogate"]))
            ci_by.append(None if isinstance(e, str) else tuple(float(v) for v in e["p_ci_surrogate"]))
        out.append(FamilyValidation(
            family=fam, freq_hz_median=freq, n_present_train=int(full["n_train"]), n_present_mc=n_mc_present,
            q2=float(full["q2_loo"]), q2_method=str(full["q2_method"]),
            p_surrogate=float(full["p_unstable_surrogate"]),
            p_surrogate_ci=tuple(float(v) for v in full["p_ci_surrogate"]), p_mc=p_mc, p_mc_ci=ci_mc,
            sizes=sizes, p_by_size=tuple(p_by), ci_by_size=tuple(ci_by)))
    out.sort(key=lambda f: (-f.p_mc, f.family))
    return ValidationResult(law=law, surrogate=surrogate, train_store=str(train.root), mc_store=str(mc.root),
                            n_train=train.n, n_mc=mc.n, confidence=confidence, families=tuple(out),
                            skipped=tuple(skipped), options=opts)


def _pct(v) -> str:
    return "–" if v is None else f"{100 * v:.1f}"


def validation_markdown(results: Sequence[ValidationResult]) -> str:
    """One Markdown table of every family of every result (law, surrogate kind), percentages."""
    results = list(results)
    sizes = sorted({n for r in results for f in r.families for n in f.sizes})
    head = ["law", "surrogate", "family", "f [Hz]", "n present (train / MC)", "Q2", "P surrogate [%]",
            "P MC [%]", "\\|ΔP\\| [%]", "intervals overlap"] + [f"\\|ΔP\\| n={n} [%]" for n in sizes]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in results:
        for f in r.families:
            err = dict(zip(f.sizes, f.error_by_size, strict=True))
            cells = [r.law, r.surrogate, str(f.family), f"{f.freq_hz_median:.4g}",
                     f"{f.n_present_train}/{r.n_train} / {f.n_present_mc}/{r.n_mc}", f"{f.q2:.3f} ({f.q2_method})",
                     f"{_pct(f.p_surrogate)} [{_pct(f.p_surrogate_ci[0])}, {_pct(f.p_surrogate_ci[1])}]",
                     f"{_pct(f.p_mc)} [{_pct(f.p_mc_ci[0])}, {_pct(f.p_mc_ci[1])}]", _pct(f.error),
                     "yes" if f.agrees else "no"] + [_pct(err.get(n)) for n in sizes]
            lines.append("| " + " | ".join(cells) + " |")
    conf = sorted({r.confidence for r in results})
    lines.append("")
    lines.append(f"Intervals at {', '.join(f'{100 * c:g} %' for c in conf)}: surrogate = sampling + surrogate error "
                 f"(PCE bootstrap, GP posterior or classifier latent draws), MC = Clopper–Pearson. A family absent "
                 f"from a realisation counts as stable there. \\|ΔP\\| n=N: surrogate fitted on the first N training "
                 f"runs.")
    for r in results:
        for s in r.skipped:
            lines.append(f"- {r.law} / {r.surrogate}: family {s['family']} not fitted ({s['reason']}); "
                         f"P MC {_pct(s['p_mc'])} %")
    return "\n".join(lines) + "\n"
