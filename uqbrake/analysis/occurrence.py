"""From run stores to tracked families and their occurrence of instability (paper's Figure 5).

The glue behind ``uqbrake track`` and ``uqbrake analyze``: read the finished realisations of one
or more run stores (one per friction law), track their modes jointly (:mod:`uqbrake.modes.tracking`,
so a family means the same mode under every law), optionally with deterministic baselines run
through the same oracle and tracker, label the families (:mod:`uqbrake.modes.labels`) and compute the
direct Monte Carlo statistics (:mod:`uqbrake.stats.mc`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from uqbrake.errors import UqbrakeError
from uqbrake.modes.labels import ENERGY_GROUP_CODES, FamilyLabel, RotorSurface, label_shapes
from uqbrake.stats.mc import ROBUST_THRESHOLDS, family_statistics, nearest_squeal, robust_flags
from uqbrake.stats.probability import count_probability
from uqbrake.modes.tracking import TrackerSettings, TrackingResult, track_modes

__all__ = [
    "fe_rotor_rows",
    "store_mac_rows",
    "StudyRealisations",
    "read_study",
    "track_studies",
    "deterministic_baselines",
    "family_energy_shares",
    "family_labels",
    "fe_rotor_surface",
    "occurrence_summary",
    "squeal_comparison",
    "BASELINE_NAMES",
    "NO_SQUEAL_LINES",
]

#: The paper's two deterministic models (medians of every distribution; flat or one rough lining).
BASELINE_NAMES = ("deterministic smooth", "deterministic rough")


@dataclass(frozen=True)
class StudyRealisations:
    """The finished realisations of one run store.

    Parameters
    ----------
    law : str
        Name of the study in comparisons (friction law), default the study name.
    root : Path
    ids : tuple of str
        ``"LAW:INDEX"`` per realisation (design row order).
    records : tuple of RealisationRecord
    param_names : tuple of str
        Uncertain parameters (design columns).
    params : ndarray of float, shape (n, d)
    """

    law: str
    root: Path
    ids: tuple
    records: tuple
    param_names: tuple
    params: np.ndarray

    def __post_init__(self):
        if not (len(self.ids) == len(self.records) == np.shape(self.params)[0]):
            raise ValueError(f"ids, records and params disagree: {len(self.ids)}, {len(self.records)}, "
                             f"{np.shape(self.params)[0]}")

    @property
    def n(self) -> int:
        return len(self.records)


def read_study(root, law: str | None = None) -> StudyRealisations:
    """Finished realisations of the run store at ``root`` in design order.

    Raises
    ------
    uqbrake.run.store.StoreError
        Not a store, no finished realisation, realisations stored without mode shapes, or a damaged
        record (the message names it and the command that repairs the store).
    """
    from uqbrake.run.store import RunStore, StoreError

    store = RunStore.read(root)
    man = store.manifest()
    design = store.read_design()
    done, _ = store.record_keys()
    names = tuple(c for c in design.columns if c not in ("index", "key", "seed_entropy", "spawn_key"))
    law = law or str(man.get("study") or Path(root).name)
    rows = design[design["key"].isin(done)].sort_values("index")
    if rows.empty:
        raise StoreError(f"{store.root} has no finished realisation yet (run it first)")
    records = tuple(store.read_records(list(rows["key"])))  # each checked: a damaged store is refused
    no_shapes = [r.index for r in records if r.n_modes and r.mode_shapes.shape[0] == 0]
    if no_shapes:
        raise StoreError(f"{store.root}: {len(no_shapes)} realisations (first index {no_shapes[0]}) keep no mode "
                         f"shapes; tracking needs them: set [output] mode_shapes = true in the spec")
    ids = tuple(f"{law}:{int(i)}" for i in rows["index"])
    return StudyRealisations(law, store.root, ids, records, names, rows[list(names)].to_numpy(float))


def _nearest_median(params: np.ndarray) -> int:
    P = np.asarray(params, float)
    if P.shape[1] == 0:
        return 0
    sd = P.std(axis=0)
    z = (P - np.median(P, axis=0)) / np.where(sd > 0, sd, 1.0)
    return int(np.argmin(np.einsum("ij,ij->i", z, z)))


def track_studies(
    studies: Sequence[StudyRealisations],
    *,
    settings: TrackerSettings | None = None,
    reference=None,
    baselines: Mapping[str, object] | None = None,
) -> TrackingResult:
    """Track the modes of several studies (and baselines) jointly.

    Parameters
    ----------
    studies : sequence of StudyRealisations
    settings : TrackerSettings, optional
        ``strategy="continuation"`` needs a single study (it walks its parameter space).
    reference : str or None
        A realisation or baseline id; default the baseline ``"deterministic smooth"`` of the first
        study when given (the nominal model), else the realisation of the first study nearest to the
        median of its parameters.
    baselines : mapping id -> CEA result, optional
        Extra realisations tracked with the rest (ids such as ``"deterministic smooth|coulomb"``);
        :func:`occurrence_summary` leaves them out of the statistics.
    """
    s = settings or TrackerSettings()
    if not studies:
        raise ValueError("no study to track")
    laws = [st.law for st in studies]
    if len(set(laws)) != len(laws):
        raise ValueError(f"studies need distinct names (friction laws), got {laws}")
    reals: dict = {}
    for st in studies:
        reals.update(zip(st.ids, st.records, strict=True))
    baselines = dict(baselines or {})
    clash = sorted(set(baselines) & set(reals))
    if clash:
        raise ValueError(f"baseline ids {clash} clash with realisation ids")
    reals.update(baselines)
    if reference is None:
        smooth = f"{BASELINE_NAMES[0]}|{studies[0].law}"
        reference = smooth if smooth in baselines else studies[0].ids[_nearest_median(studies[0].params)]
    params = None
    if s.strategy == "continuation":
        if len(studies) != 1:
            raise ValueError("strategy 'continuation' tracks one study at a time (its parameter space); "
                             f"got {len(studies)} studies: use strategy 'reference' to compare laws")
        med = np.median(studies[0].params, axis=0)
        params = np.vstack([studies[0].params] + [med[None, :]] * len(baselines))
    return track_modes(reals, reference=reference, settings=s, params=params)


def deterministic_baselines(spec, *, rough_seed: int = 0) -> dict:
    """The paper's deterministic models of a study, run through its oracle.

    ``"deterministic smooth"``: medians of every distribution, flat linings; ``"deterministic
    rough"`` (only for studies with roughness): medians and one rough surface drawn with
    ``rough_seed`` (KL latents at their medians, i.e. the median field, for correlated roughness).

    Returns
    -------
    dict name -> CEAResult
    """
    from uqbrake.oracles import build_oracle

    params = spec.medians()
    latents = set(spec.roughness.latent_names) if spec.roughness is not None else set()
    out = {BASELINE_NAMES[0]: build_oracle(replace(spec, roughness=None))(
        {k: v for k, v in params.items() if k not in latents}, seed=np.random.SeedSequence(rough_seed))}
    if spec.roughness is not None:
        out[BASELINE_NAMES[1]] = build_oracle(spec)(params, seed=np.random.SeedSequence(rough_seed))
    return out


def fe_rotor_surface(model, observation_dofs=None) -> RotorSurface:
    """Rotor-face normal DOFs among the observation DOFs of an ``oracle.fe`` brake model.

    Uses only the model's arrays: ``coords`` (n_nodes, 3) [m], ``free`` (free -> all DOF),
    ``node_component`` (0 = rotor) and ``observation_dofs`` (free-DOF indices); the rotor axis is
    ``z``; of the rotor's observed axial DOFs, those on the lowest face are kept.
    """
    obs = np.asarray(model.observation_dofs if observation_dofs is None else observation_dofs, np.int64)
    alldof = np.asarray(model.free)[obs]
    node, direction = alldof // 3, alldof % 3
    sel = (np.asarray(model.node_component)[node] == 0) & (direction == 2)
    z = np.asarray(model.coords)[node, 2]
    zmin = z[sel].min() if sel.any() else 0.0
    sel &= np.abs(z - zmin) < 1e-9
    if sel.sum() < 3:
        raise ValueError(f"only {int(sel.sum())} rotor-face axial DOFs are observed; need at least 3 on a ring")
    xy = np.asarray(model.coords)[node[sel], :2]
    return RotorSurface(np.flatnonzero(sel), np.arctan2(xy[:, 1], xy[:, 0]), np.hypot(xy[:, 0], xy[:, 1]))


#: How far above 1 a mean energy share may lie and still be read as 1 (float32 Gram round-off of
#: the static basis reached 2.5e-8); further above, the family label refuses it.
SHARE_ROUND_OFF = 1e-6


def _share_vectors(rows, fractions_of) -> dict:
    """Mean energy-share vector per family over ``rows`` (``realisation, mode, family``);
    ``fractions_of(realisation id)`` gives an array (n_modes, n_codes) or ``None`` (skipped)."""
    cache: dict = {}
    fractions: dict = {}
    for rid, mode, fam in rows[["realisation", "mode", "family"]].itertuples(index=False):
        if rid not in cache:
            cache[rid] = fractions_of(rid)
        frac = cache[rid]
        if frac is not None:
            fractions.setdefault(int(fam), []).append(frac[int(mode)])
    return {fam: np.mean(v, axis=0) for fam, v in fractions.items()}


def _dominant(vectors: dict, codes: Sequence[str]) -> dict:
    """``{family: (code, share)}`` of the largest mean share."""
    out = {}
    for fam, mean in vectors.items():
        share = float(mean.max())
        if 1.0 < share <= 1.0 + SHARE_ROUND_OFF:  # an oracle's round-off (stores of earlier versions keep it)
            share = 1.0
        out[fam] = (codes[int(np.argmax(mean))], share)
    return out


def _record_fractions(reals: Mapping, codes):
    """``fractions_of`` from the records' ``energy_fractions`` diagnostics, on ``codes``."""
    def fractions_of(rid):
        diag = getattr(reals.get(rid), "diagnostics", None) or {}
        groups, frac = diag.get("energy_groups"), diag.get("energy_fractions")
        if not groups or frac is None:
            return None
        cols = [ENERGY_GROUP_CODES.get(str(g)) for g in groups]
        if None in cols:
            return None
        frac = np.asarray(frac, float)
        out = np.zeros((frac.shape[0], len(codes)))
        for j, c in enumerate(cols):
            out[:, codes.index(c)] += frac[:, j]
        return out

    return fractions_of


def _shape_fractions(reals: Mapping, components, mass, codes):
    """``fractions_of`` from the records' shapes, per-DOF ``components`` tags and ``mass``."""
    from uqbrake.modes.labels import energy_fractions

    def fractions_of(rid):
        X = getattr(reals.get(rid), "mode_shapes", None)
        if X is None or X.shape[0] != len(components) or X.shape[1] == 0:
            return None
        return energy_fractions(X, components, mass=mass, codes=codes)[0]

    return fractions_of


def family_energy_shares(tracking: TrackingResult, reals: Mapping, *, components=None, mass=None, codes=None,
                         unstable_only: bool = False) -> tuple[list, dict]:
    """Mean kinetic-energy share of each component in each family's modes.

    Parameters
    ----------
    tracking : TrackingResult
    reals : mapping realisation id -> record
    components, mass, codes
        Per-DOF component tags of the shapes' rows, their mass and the codes (as
        :func:`family_labels`); without tags, the records' ``energy_fractions`` diagnostics on the
        FE brake's :data:`~uqbrake.modes.labels.ENERGY_GROUP_CODES`.
    unstable_only : bool
        Average over the family's unstable modes only (what squeals, not the family at large).

    Returns
    -------
    codes : list of str
    shares : dict family -> ndarray, shape (len(codes),)
        Families without shares (no diagnostics, no tags) are absent.
    """
    rows = tracking.family_rows()
    if unstable_only:
        rows = rows[rows["unstable"].astype(bool)]
    if components is None:
        codes = list(ENERGY_GROUP_CODES.values())
        return codes, _share_vectors(rows, _record_fractions(reals, codes))
    from uqbrake.modes.labels import COMPONENTS

    codes = list(COMPONENTS) if codes is None else list(codes)
    return codes, _share_vectors(rows, _shape_fractions(reals, components, mass, codes))


def family_labels(tracking: TrackingResult, reals: Mapping | None = None, *, components=None, mass=None,
                  surface: RotorSurface | None = None, codes=None) -> dict:
    """:class:`~uqbrake.modes.labels.FamilyLabel` per family.

    Component: from per-DOF ``components`` tags (names among ``codes``, default the
    :data:`~uqbrake.modes.labels.COMPONENTS` codes) with optional ``mass`` on the shapes' rows,
    the kinetic-energy shares averaged over the family's rows of ``reals`` when given (else of its
    representative shape); without tags, from the records' energy-fraction diagnostics (mean over
    the family's rows). ``(m, n)`` from ``surface``.
    """
    labs = label_shapes(tracking.family_shapes(), components=components, mass=mass, surface=surface,
                        families=range(tracking.n_families), codes=codes)
    if reals is not None:
        names, vectors = family_energy_shares(tracking, reals, components=components, mass=mass, codes=codes)
        shares = _dominant(vectors, names)
        labs = [replace(lb, component=shares[lb.family][0], fraction=shares[lb.family][1])
                if lb.family in shares else lb for lb in labs]
    return {lb.family: lb for lb in labs}


def _finite(v):
    v = float(v)
    return v if np.isfinite(v) else None


#: What a summary says when no measured squeal frequencies were given.
NO_SQUEAL_LINES = "no squeal lines given"


def squeal_comparison(measured_hz, *, rtol: float, tol_hz: float) -> str:
    """One sentence on the squeal comparison: :data:`NO_SQUEAL_LINES`, or how many lines and the tolerance.

    Parameters
    ----------
    measured_hz : array_like of float [Hz] or None
    rtol, tol_hz : float
        Relative and absolute [Hz] parts of the match tolerance.
    """
    if measured_hz is None or np.asarray(measured_hz).size == 0:
        return NO_SQUEAL_LINES
    n = int(np.asarray(measured_hz).size)
    return (f"nearest of {n} squeal line{'s' if n != 1 else ''}, a match within {tol_hz:g} Hz + "
            f"{100 * rtol:g} % of the line")


def occurrence_summary(
    tracking: TrackingResult,
    studies: Sequence[StudyRealisations],
    *,
    labels: Mapping[int, FamilyLabel] | None = None,
    measured_hz=None,
    rtol: float = 0.03,
    tol_hz: float = 0.0,
    thresholds: Sequence[float] = tuple(ROBUST_THRESHOLDS.values()),
    confidence: float = 0.95,
    method: str = "clopper-pearson",
):
    """Statistics table and JSON-ready summary of tracked studies.

    Returns
    -------
    stats : pandas.DataFrame
        :func:`uqbrake.stats.mc.family_statistics` over the studies' realisations (baselines excluded).
    summary : dict
        ``{"laws", "n_realisations", "confidence", "interval", "thresholds", "tolerance", "measured_hz",
        "squeal_comparison", "tracker", "baselines", "families": [...]}`` (``measured_hz`` None and
        ``squeal_comparison`` :data:`NO_SQUEAL_LINES` when no squeal lines were given); one family
        entry has ``family, members`` (list of int: the families merged into it),
        freq_hz_median`` [Hz] (over all laws' realisations), ``p_unstable`` {law: p},
        ``p_ci`` {law: [lo, hi]}, ``label``, ``component``, ``mn``, ``robust`` {threshold: bool},
        ``nearest_squeal_hz``, ``squeal_distance_hz``, ``near_squeal`` (within the tolerance), and
        ``by_law`` {law: frequency and real-part statistics}.
    """
    fr = tracking.family_rows()
    law_of = {rid: st.law for st in studies for rid in st.ids}
    mc = fr[fr["realisation"].isin(law_of)]
    stats = family_statistics(mc, law=law_of, n_realisations={st.law: st.n for st in studies},
                              confidence=confidence, method=method)
    laws = [st.law for st in studies]
    robust = {f"{t:g}": robust_flags(stats, t, laws) for t in thresholds}
    base = fr[~fr["realisation"].isin(law_of)]
    baselines = {}
    for rid, g in base.groupby("realisation"):
        baselines[str(rid)] = {
            "unstable_families": [int(f) for f in g.loc[g["unstable"], "family"]],
            "unstable_freq_hz": [float(f) for f in g.loc[g["unstable"], "frequency_hz"]],
        }
    meas = None if measured_hz is None else np.asarray(measured_hz, float)
    fams = []
    by_fam = stats.groupby("family")
    for _, frow in tracking.families.iterrows():
        f = int(frow["family"])
        sub = by_fam.get_group(f) if f in by_fam.groups else stats.iloc[0:0]
        g = mc[mc["family"] == f]
        fmed = float(g["frequency_hz"].median()) if len(g) else float("nan")
        unst = g.loc[g["unstable"], "frequency_hz"]
        f_squeal = float(unst.median()) if len(unst) else fmed
        lab = (labels or {}).get(f)
        entry = {
            "family": f,
            "members": [int(k) for k in str(frow["members"]).split("+")],
            "freq_hz_median": _finite(fmed),
            "p_unstable": {lw: 0.0 for lw in laws},
            "p_ci": {},
            "label": lab.text if lab is not None and lab.text else None,
            "component": lab.component if lab is not None and lab.component else None,
            "mn": lab.mn if lab is not None else None,
            "robust": {k: bool(v.get(f, False)) for k, v in robust.items()},
            "nearest_squeal_hz": None,
            "squeal_distance_hz": None,
            "near_squeal": None,
            "by_law": {},
        }
        for _, r in sub.iterrows():
            entry["p_unstable"][r["law"]] = float(r["p_unstable"])
            entry["p_ci"][r["law"]] = [float(r["p_lo"]), float(r["p_hi"])]
            entry["by_law"][r["law"]] = {k: (_finite(r[k]) if isinstance(r[k], float) else int(r[k]))
                                         for k in r.index if k not in ("law", "family")}
        for st in studies:  # a family never present under a law: 0 of n
            if st.law not in entry["p_ci"]:
                est = count_probability(0, st.n, confidence=confidence, method=method)
                entry["p_ci"][st.law] = [float(est.low[0]), float(est.high[0])]
        if meas is not None and meas.size and np.isfinite(f_squeal):
            m = nearest_squeal(f_squeal, meas, rtol=rtol, tol_hz=tol_hz)
            entry.update(nearest_squeal_hz=m.nearest_hz, squeal_distance_hz=m.distance_hz, near_squeal=m.within)
        fams.append(entry)
    summary = {
        "laws": laws,
        "n_realisations": {st.law: st.n for st in studies},
        "confidence": confidence,
        "interval": method,
        "thresholds": [float(t) for t in thresholds],
        "tolerance": {"rtol": rtol, "tol_hz": tol_hz},
        "measured_hz": None if meas is None else [float(x) for x in meas],
        "squeal_comparison": squeal_comparison(meas, rtol=rtol, tol_hz=tol_hz),
        "tracker": {**tracking.settings.to_dict(), "reference": str(tracking.reference)},
        "baselines": baselines,
        "families": fams,
    }
    return stats, summary


def fe_rotor_rows(model, observation_dofs=None):
    """Rows of the rotor's DOFs among the observation DOFs of an ``oracle.fe`` brake model.

    Parameters
    ----------
    model
        Has ``free`` (free -> all DOF), ``node_component`` (0 = rotor) and ``observation_dofs``.
    observation_dofs : array_like of int, optional
        Free-DOF indices of the shapes' rows (default the model's own).

    Returns
    -------
    ndarray of int
    """
    import numpy as np

    obs = np.asarray(model.observation_dofs if observation_dofs is None else observation_dofs, np.int64)
    rows = np.flatnonzero(np.asarray(model.node_component)[np.asarray(model.free)[obs] // 3] == 0)
    if rows.size == 0:
        raise ValueError("no rotor DOF among the observation DOFs")
    return rows


def _map_mac_rows(root, choice: str):
    """MAC rows of a store with a DOF map (``False``: the store has none). ``choice``: ``"auto"``
    (the spec's ``mac_dofs``, else all rows) or comma-separated set names of the map."""
    from uqbrake.analysis.dof_labels import map_mac_rows, observed_map, store_dof_map, store_dof_map_settings

    settings = store_dof_map_settings(root)
    if settings is None:
        if choice not in ("auto", "rotor"):
            raise UqbrakeError(f"--mac-dofs {choice}: {root} keeps no DOF map, so it has no node sets; expected "
                               "auto, all or rotor (give [oracle] dof_map for matrices studies)")
        return False
    sets = settings.mac_dofs if choice == "auto" else tuple(s.strip() for s in choice.split(",") if s.strip())
    if not sets:
        return None
    from uqbrake.run.store import RunStore

    store = RunStore.read(root)
    done, _ = store.record_keys()
    obs = store.read_record(sorted(done)[0]).observation_dofs if done else None
    return map_mac_rows(observed_map(store_dof_map(root), obs), sets)


def store_mac_rows(root, choice: str, *, note=print):
    """``TrackerSettings.mac_rows`` for the run store at ``root``: which observation rows MAC compares.

    Parameters
    ----------
    root : path
        A run store folder.
    choice : {"auto", "all", "rotor"} or comma-separated node-set names
        ``"all"``: every row (``None``); ``"rotor"``: the rotor's rows of an ``fe_brake`` study (the
        pads' observed shapes change with each realisation's contact state); ``"auto"``: the rotor's
        rows for ``fe_brake`` stores, else all. For a store with a DOF map (``matrices`` studies
        with ``dof_map``): set names (``"rotor"`` is the map's set of that name) pick the rows of
        those sets, and ``"auto"`` the spec's ``mac_dofs`` (else all rows).
    note : callable
        Receives a one-line note when ``"auto"`` falls back to all rows.

    Returns
    -------
    tuple of int or None

    Raises
    ------
    UqbrakeError
        ``"rotor"`` for a store that is not an ``fe_brake`` study with a readable spec.
    """
    if choice == "all":
        return None
    rows = _map_mac_rows(root, choice)
    if rows is not False:
        return rows
    from uqbrake.study.spec import SpecError, load_spec
    from uqbrake.run.store import RunStore, StoreError

    try:
        store = RunStore.read(root)
        src = store.manifest().get("spec_source")
        spec = load_spec(src) if src and Path(src).is_file() else None
    except (StoreError, SpecError, FileNotFoundError) as exc:
        if choice == "rotor":
            raise UqbrakeError(f"--mac-dofs rotor: {exc}") from None
        return None
    if spec is None or spec.oracle.name != "fe_brake":
        if choice == "rotor":
            raise UqbrakeError(f"--mac-dofs rotor needs an fe_brake study with its spec file; {root} has "
                           f"{'no readable spec' if spec is None else 'oracle ' + repr(spec.oracle.name)}")
        return None
    from uqbrake.oracles import build_oracle

    orc = build_oracle(spec)
    model = orc.model()
    done, _ = store.record_keys()
    if done:
        obs = store.read_record(sorted(done)[0]).observation_dofs
        if obs is None or obs.size != model.observation_dofs.size or (obs != model.observation_dofs).any():
            n_rec = "all" if obs is None else obs.size
            msg = (f"{root}: its records keep shapes at {n_rec} DOFs, the FE model observes "
                   f"{model.observation_dofs.size} (a store of another model version?)")
            if choice == "rotor":
                raise UqbrakeError(f"--mac-dofs rotor: {msg}")
            note(f"note: {msg}; comparing shapes on all DOFs")
            return None
    return tuple(int(r) for r in fe_rotor_rows(model))
