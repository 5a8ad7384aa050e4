"""Surrogates of every tracked family of run stores: the library behind ``uqbrake fit``.

Tracks the stores jointly (:func:`uqbrake.analysis.study.analyze_stores`), fits one surrogate of
each family's growth rate per friction law (:func:`uqbrake.analysis.family_fit.fit_family_entry`; kinds
``pce``, ``gp``, ``classified``) and returns a JSON-ready summary with stable keys per family and
law: ``p_unstable`` (direct MC), ``p_unstable_surrogate`` and ``p_ci_surrogate`` (the surrogate's
instability probability over fresh inputs with its interval: sampling error combined with the
surrogate's own error, PCE bootstrap or GP posterior draws), ``q2_loo``, ``degree`` (PCE),
``n_train`` and ``sobol`` (``S1``, ``ST`` per input, ``groups``). ``uqbrake analyze --surrogate
KIND`` fits the same entries on its own tracking and merges them into its families. Families
absent from some realisations count as stable there (see :mod:`uqbrake.analysis.family_fit`).
The classified kind's classifiers of one law are fitted as one torch batch above 500 realisations
(:func:`batched_classifiers`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from uqbrake.analysis.family_fit import KINDS

__all__ = ["family_surrogate_entries", "fit_store_surrogates", "merge_surrogates", "batched_classifiers", "SURROGATES"]

#: Surrogate kinds ``uqbrake fit --surrogate`` accepts.
SURROGATES = KINDS


def batched_classifiers(study, rows, families, *, seed: int = 0, min_points: int | None = None) -> dict:
    """The classified kind's classifiers of ``families`` under ``study``'s law, fitted as one batch.

    Every family's classifier learns the same realisations (absent = stable), so the families whose
    labels hold both classes are fitted together by one :class:`surrogates.gpc_torch.LaplaceGPClassifier`
    (kernels, factors and L-BFGS batched over the families), when the study has more than
    ``min_points`` realisations (default :data:`surrogates.classified.TORCH_CLASSIFIER_ABOVE`, where
    the classified surrogate would take that classifier anyway; below it scikit-learn's is faster
    family by family).

    Returns
    -------
    dict family -> :class:`surrogates.gpc_torch.OutputClassifier`
        Empty below ``min_points`` or without a family that has both labels.
    """
    from surrogates.classified import TORCH_CLASSIFIER_ABOVE
    from surrogates.gpc_torch import LaplaceGPClassifier, OutputClassifier
    from uqbrake.analysis.family_fit import family_all_realisations

    limit = TORCH_CLASSIFIER_ABOVE if min_points is None else int(min_points)
    if study.n <= limit:
        return {}
    cols, fams, X = [], [], None
    for fam in families:
        Xf, _, unstable = family_all_realisations(study, rows, int(fam))
        if X is None:
            X = Xf
        if 0 < unstable.sum() < unstable.size:
            cols.append(unstable)
            fams.append(int(fam))
    if not fams:
        return {}
    batch = LaplaceGPClassifier(random_state=seed).fit(X, np.column_stack(cols).astype(int))
    return {f: OutputClassifier(batch, j) for j, f in enumerate(fams)}


def family_surrogate_entries(studies, specs: dict, rows, families, *, surrogate: str = "pce", max_degree: int = 3,
                             n_bootstrap: int = 20, n_mc: int = 20000, seed: int = 0,
                             confidence: float = 0.95, **options) -> tuple[list, list]:
    """JSON-ready surrogate entries of ``families`` for each study (law).

    Parameters
    ----------
    studies : sequence of :class:`uqbrake.analysis.occurrence.StudyRealisations`
    specs : dict law -> StudySpec or None
    rows : pandas.DataFrame
        :meth:`uqbrake.modes.tracking.TrackingResult.family_rows` of the joint tracking.
    families : sequence of int
    surrogate : {"pce", "gp", "classified"}
    max_degree, n_bootstrap, n_mc, seed, confidence, **options
        Of :func:`uqbrake.analysis.family_fit.fit_family_entry`.

    Returns
    -------
    entries : list of dict
        ``family, law, kind, n_train, n, q2_loo, degree, p_unstable, p_unstable_surrogate,
        p_ci_surrogate, n_mc, sobol {S1, ST, groups}`` (see :func:`~uqbrake.analysis.family_fit.fit_family_entry`).
    skipped : list of dict
        ``family, law, reason`` where no surrogate was fitted.
    """
    from uqbrake.analysis.family_fit import fit_family_entry

    if surrogate not in SURROGATES:
        raise ValueError(f"surrogate must be one of {SURROGATES}, got {surrogate!r}")
    entries, skipped = [], []
    batches = {st.law: batched_classifiers(st, rows, families, seed=seed) if surrogate == "classified" else {}
               for st in studies}
    for fam in families:
        for st in studies:
            spec = specs.get(st.law)
            clf = batches[st.law].get(int(fam))
            extra = {} if clf is None else {"classifier": clf}
            res = ("study spec not available" if spec is None else
                   fit_family_entry(st, rows, spec, int(fam), surrogate, max_degree=max_degree,
                                    n_bootstrap=n_bootstrap, n_mc=n_mc, seed=seed, confidence=confidence,
                                    **options, **extra))
            if isinstance(res, str):
                skipped.append({"family": int(fam), "law": st.law, "reason": res})
            else:
                entries.append(res)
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
    surrogate : {"pce", "gp", "classified"}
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
    from uqbrake.analysis.study import analyze_stores

    analysis = analyze_stores(dirs, laws, rotor_mn=False)
    fams = [f["family"] for f in analysis.summary["families"]
            if not unstable_only or any(p > 0 for p in f["p_unstable"].values())]
    entries, skipped = family_surrogate_entries(analysis.studies, analysis.specs,
                                                analysis.tracking.family_rows(), fams, surrogate=surrogate,
                                                **options)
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
