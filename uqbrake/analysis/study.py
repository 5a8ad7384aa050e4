"""Everything a report shows that comes from the run stores: tracking, labels, MC statistics.

A thin composition of the library functions behind ``uqbrake analyze``
(:func:`uqbrake.analysis.occurrence.read_study`, :func:`~uqbrake.analysis.occurrence.deterministic_baselines`,
:func:`~uqbrake.analysis.occurrence.track_studies`, :func:`~uqbrake.analysis.occurrence.family_labels`,
:func:`~uqbrake.analysis.occurrence.occurrence_summary`), kept as one record so that the report, the demo
and their tests read the same numbers.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["StudyAnalysis", "analyze_stores", "load_store_spec", "select_report_families", "study_family_labels"]


@dataclass(frozen=True)
class StudyAnalysis:
    """Tracked families and direct Monte Carlo statistics of one or more run stores.

    Attributes
    ----------
    studies : tuple of :class:`uqbrake.analysis.occurrence.StudyRealisations`
        One per store (friction law), in the order given.
    specs : dict law -> StudySpec or None
        The study spec of each store (``None`` when its source file is not available).
    manifests : dict law -> dict
        Each store's ``manifest.json``.
    tracking : :class:`uqbrake.modes.tracking.TrackingResult`
    labels : dict family -> :class:`uqbrake.modes.labels.FamilyLabel`
    stats : pandas.DataFrame
        :func:`uqbrake.stats.mc.family_statistics` (one row per law and family).
    summary : dict
        :func:`uqbrake.analysis.occurrence.occurrence_summary`'s JSON-ready summary (the ``analyze`` JSON).
    measured_hz : tuple of float or None
        Measured squeal frequencies [Hz] the families were compared with.
    timings : dict
        Wall-clock seconds of the stages (``baselines``, ``tracking``, ``labels``, ``statistics``).
    rotor_surface : :class:`uqbrake.modes.labels.RotorSurface` or None
        Observed rotor-face normal DOFs (``fe_brake`` studies, ``matrices`` studies with a DOF map
        and ``rotor``), for (m, n) and mode-shape pictures.
    notes : tuple of str
        One line per label that is not available (e.g. a ``matrices`` store without a DOF map).
    """

    studies: tuple
    specs: dict
    manifests: dict
    tracking: object
    labels: dict
    stats: object
    summary: dict
    measured_hz: tuple | None = None
    timings: dict = field(default_factory=dict)
    rotor_surface: object = None
    notes: tuple = ()

    def __post_init__(self):
        laws = [st.law for st in self.studies]
        if not laws:
            raise ValueError("a StudyAnalysis needs at least one study")
        if set(self.specs) != set(laws) or set(self.manifests) != set(laws):
            raise ValueError(f"specs {sorted(self.specs)} and manifests {sorted(self.manifests)} must be keyed by "
                             f"the laws {laws}")

    @property
    def laws(self) -> list:
        return [st.law for st in self.studies]


def load_store_spec(root):
    """The study spec a store was run from (its ``spec_source``, else the store's ``spec.toml``),
    or ``None`` when neither can be read (e.g. relative model paths that no longer resolve)."""
    from uqbrake.study.spec import SpecError, load_spec
    from uqbrake.run.store import RunStore

    man = RunStore.read(root).manifest()
    for cand in (man.get("spec_source"), Path(root) / "spec.toml"):
        if cand and Path(cand).is_file():
            try:
                return load_spec(cand)
            except (SpecError, FileNotFoundError, ValueError):
                continue
    return None


def study_family_labels(tracking, studies, spec, *, rotor_mn: bool = True) -> tuple:
    """Family labels of tracked studies, with what their first store's model gives.

    ``fe_brake`` (``spec``): energy groups from the records, (m, n) from the FE model's rotor face;
    a store with a DOF map (``matrices`` studies): component tags and mass of the map
    (:func:`uqbrake.analysis.dof_labels.store_label_inputs`), (m, n) when the spec gives ``rotor``;
    a ``matrices`` store without a map: no component nor (m, n), and one note saying so.

    Returns
    -------
    labels : dict family -> FamilyLabel
    surface : RotorSurface or None
    notes : tuple of str
    """
    from uqbrake.analysis.dof_labels import store_dof_map_settings, store_label_inputs
    from uqbrake.analysis.occurrence import family_labels, fe_rotor_surface

    reals = {rid: rec for st in studies for rid, rec in zip(st.ids, st.records, strict=True)}
    root = studies[0].root
    if spec is not None and spec.oracle.name == "fe_brake":
        surface = None
        if rotor_mn:
            from uqbrake.oracles import build_oracle

            orc = build_oracle(spec)
            surface = fe_rotor_surface(orc.model())
        return family_labels(tracking, reals, surface=surface), surface, ()
    is_matrices = spec is not None and spec.oracle.name == "matrices"
    if not is_matrices and store_dof_map_settings(root) is None:
        return family_labels(tracking, reals), None, ()
    inp = store_label_inputs(root, studies[0].records[0].observation_dofs, spec=spec, rotor_mn=rotor_mn)
    labels = family_labels(tracking, reals, components=inp.components, codes=inp.codes or None, mass=inp.mass,
                           surface=inp.surface)
    return labels, inp.surface, inp.notes


def analyze_stores(
    dirs: Sequence,
    laws: Sequence[str] | None = None,
    *,
    baselines: bool = False,
    measured_hz=None,
    rtol: float = 0.03,
    tol_hz: float = 0.0,
    thresholds: Sequence[float] = (0.5, 0.7),
    confidence: float = 0.95,
    method: str = "clopper-pearson",
    settings=None,
    reference=None,
    rotor_mn: bool = True,
) -> StudyAnalysis:
    """Track the stores jointly and compute the ``uqbrake analyze`` statistics.

    Parameters
    ----------
    dirs : sequence of path
        Run stores, one per friction law.
    laws : sequence of str, optional
        Their names in comparisons (default: the study names).
    baselines : bool
        Also run the deterministic smooth/rough models of each spec through its oracle (they become
        the tracker's reference and the occurrence chart's markers).
    measured_hz : array_like or None
        Measured squeal frequencies [Hz]; ``None``: no comparison.
    rtol, tol_hz, thresholds, confidence, method, settings, reference
        As for :func:`uqbrake.analysis.occurrence.occurrence_summary` /
        :func:`~uqbrake.analysis.occurrence.track_studies`.
    rotor_mn : bool
        Rotor nodal diameters for ``fe_brake`` studies (builds the FE model once).

    Raises
    ------
    uqbrake.run.store.StoreError
        A folder that is not a store or has no finished realisation.
    ValueError
        Baselines asked for a store whose spec is not available, or tracker errors.
    """
    import numpy as np

    from uqbrake.analysis.occurrence import deterministic_baselines, occurrence_summary, read_study, track_studies
    from uqbrake.run.store import RunStore

    if laws is not None and len(laws) != len(dirs):
        raise ValueError(f"{len(laws)} law names for {len(dirs)} stores")
    studies = tuple(read_study(d, lw) for d, lw in zip(dirs, laws or [None] * len(dirs), strict=True))
    specs = {st.law: load_store_spec(st.root) for st in studies}
    manifests = {st.law: RunStore.read(st.root).manifest() for st in studies}
    timings = {}
    t0 = time.perf_counter()
    base = {}
    if baselines:
        missing = [lw for lw, sp in specs.items() if sp is None]
        if missing:
            raise ValueError(f"deterministic baselines need the study specs; not available for {missing}")
        for st in studies:
            for name, res in deterministic_baselines(specs[st.law]).items():
                base[f"{name}|{st.law}"] = res
    timings["baselines"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    tr = track_studies(studies, settings=settings, reference=reference, baselines=base)
    timings["tracking"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    labels, surface, notes = study_family_labels(tr, studies, specs[studies[0].law], rotor_mn=rotor_mn)
    timings["labels"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    meas = None if measured_hz is None else tuple(float(x) for x in np.asarray(measured_hz, float).ravel())
    stats, summary = occurrence_summary(tr, studies, labels=labels, measured_hz=meas, rtol=rtol, tol_hz=tol_hz,
                                        thresholds=thresholds, confidence=confidence, method=method)
    timings["statistics"] = time.perf_counter() - t0
    return StudyAnalysis(studies, specs, manifests, tr, labels, stats, summary, meas, timings, surface, notes)


def select_report_families(summary: dict, *, max_rows: int = 8) -> list:
    """Families for the robust-mode table: every family robust at the lowest threshold under all
    laws, then the most unstable others (largest occurrence under any law, ties by frequency),
    at most ``max_rows`` in all; families never unstable are left out.

    Returns
    -------
    list of dict
        Entries of ``summary["families"]``, each with an added ``"robust_all"`` (bool: robust at
        the lowest threshold under every law).
    """
    thr = summary.get("thresholds") or []
    key = f"{min(thr):g}" if thr else None
    rows = []
    for f in summary["families"]:
        pmax = max(f["p_unstable"].values()) if f["p_unstable"] else 0.0
        if pmax <= 0:
            continue
        robust = bool(key is not None and f["robust"].get(key, False))
        rows.append((not robust, -pmax, f["freq_hz_median"] or 0.0, {**f, "robust_all": robust}))
    rows.sort(key=lambda r: r[:3])
    return [r[3] for r in rows[:max_rows]]
