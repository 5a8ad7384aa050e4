"""Surrogates of every tracked family of run stores: the library behind ``uqbrake fit``.

Tracks the stores jointly (:func:`uqbrake.report.analysis.analyze_stores`), fits one PCE of each
family's growth rate per friction law (:func:`uqbrake.report.surrogate.fit_family_surrogates`) and
returns a JSON-ready summary with stable keys per family and law: ``p_unstable`` (direct MC),
``p_unstable_surrogate`` and ``p_ci_surrogate`` (the surrogate's instability probability over fresh
inputs with its sampling + bootstrap interval), ``q2_loo``, ``degree``, ``n_train`` and ``sobol``
(``S1``, ``ST`` per input, ``groups``). ``uqbrake analyze --surrogate pce`` fits the same entries on
its own tracking and merges them into its families.
Only PCE is offered here: the GP estimators of :mod:`surrogates` work on arrays but are not yet
wired to stores.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

__all__ = ["family_surrogate_entries", "fit_store_surrogates", "merge_surrogates", "SURROGATES"]

#: Surrogate kinds ``uqbrake fit --surrogate`` accepts.
SURROGATES = ("pce",)


def family_surrogate_entries(studies, specs: dict, rows, families, *, max_degree: int = 3,
                             n_bootstrap: int = 20, n_mc: int = 20000, seed: int = 0,
                             confidence: float = 0.95) -> tuple[list, list]:
    """JSON-ready surrogate entries of ``families`` for each study (law).

    Parameters
    ----------
    studies : sequence of :class:`uqbrake.occurrence.StudyRealisations`
    specs : dict law -> StudySpec or None
    rows : pandas.DataFrame
        :meth:`uqbrake.tracking.TrackingResult.family_rows` of the joint tracking.
    families : sequence of int

    Returns
    -------
    entries : list of dict
        ``family, law, n_train, n, q2_loo, degree, p_unstable, p_unstable_surrogate, p_ci_surrogate,
        n_mc, sobol {S1, ST, groups}``.
    skipped : list of dict
        ``family, law, reason`` where no surrogate was fitted.
    """
    from uqbrake.report.surrogate import fit_family_surrogate

    entries, skipped = [], []
    for fam in families:
        for st in studies:
            spec = specs.get(st.law)
            res = ("study spec not available" if spec is None else
                   fit_family_surrogate(st, rows, spec, int(fam), max_degree=max_degree, n_bootstrap=n_bootstrap,
                                        n_mc=n_mc, seed=seed, confidence=confidence))
            if isinstance(res, str):
                skipped.append({"family": int(fam), "law": st.law, "reason": res})
                continue
            sob = next(iter(res.sobol.to_dict()["outputs"].values()))  # one output: this family
            entries.append({
                "family": res.family, "law": res.law, "n_train": res.n_train, "n": res.n,
                "q2_loo": res.q2_loo, "degree": res.degree, "p_unstable": res.p_direct,
                "p_unstable_surrogate": res.p_surrogate, "p_ci_surrogate": [res.p_surrogate_lo, res.p_surrogate_hi],
                "n_mc": res.n_mc,
                "sobol": {"S1": sob.get("S1", {}), "ST": sob.get("ST", {}), "groups": sob.get("groups", {})},
            })
    return entries, skipped


def fit_store_surrogates(dirs: Sequence, laws: Sequence[str] | None = None, *, surrogate: str = "pce",
                         unstable_only: bool = False, **options) -> dict:
    """Fit a surrogate of every family's growth rate in the stores ``dirs`` (one per friction law).

    Parameters
    ----------
    dirs : sequence of path
        Run stores.
    laws : sequence of str, optional
        Their names (default: the study names).
    surrogate : {"pce"}
    unstable_only : bool
        Fit only families unstable in at least one realisation.
    **options
        ``max_degree``, ``n_bootstrap``, ``n_mc``, ``seed``, ``confidence`` of
        :func:`family_surrogate_entries` (same seed, same numbers).

    Returns
    -------
    dict
        ``{"surrogate", "laws", "stores", "families": [...], "skipped": [...]}``.
    """
    if surrogate not in SURROGATES:
        raise ValueError(f"surrogate must be one of {SURROGATES}, got {surrogate!r}")
    from uqbrake.report.analysis import analyze_stores

    analysis = analyze_stores(dirs, laws, rotor_mn=False)
    fams = [f["family"] for f in analysis.summary["families"]
            if not unstable_only or any(p > 0 for p in f["p_unstable"].values())]
    entries, skipped = family_surrogate_entries(analysis.studies, analysis.specs,
                                                analysis.tracking.family_rows(), fams, **options)
    return {"surrogate": surrogate, "laws": analysis.laws, "stores": [str(Path(d)) for d in dirs],
            "options": options, "families": entries, "skipped": skipped}


def merge_surrogates(summary: dict, entries: Sequence[dict], surrogate: str = "pce") -> dict:
    """Add ``p_unstable_surrogate``, ``p_ci_surrogate`` and ``sobol`` (each ``{law: ...}``) to the
    families of an ``analyze`` summary from :func:`family_surrogate_entries` of the same tracking."""
    by_key = {(e["family"], e["law"]): e for e in entries}
    for fam in summary["families"]:
        for key in ("p_unstable_surrogate", "p_ci_surrogate", "sobol"):
            fam[key] = {}
        for law in summary["laws"]:
            e = by_key.get((fam["family"], law))
            if e is not None:
                fam["p_unstable_surrogate"][law] = e["p_unstable_surrogate"]
                fam["p_ci_surrogate"][law] = e["p_ci_surrogate"]
                fam["sobol"][law] = e["sobol"]
    summary["surrogate"] = surrogate
    return summary
