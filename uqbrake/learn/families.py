"""Limit states per tracked mode family: the components of the series system "some mode unstable".

The mode tracker (:func:`uqbrake.modes.tracking.track_modes`) groups the modes of the realisations
run so far into families and knows which ones coalesce. Each family's limit state in a realisation
is the damped pair margin (:func:`uqbrake.learn.margins.pair_margin`) of its least stable mode
``a`` and that mode's coupling partner ``b``:

* another mode of the same family there (a coupled family holds both members of its pair), the
  nearest in frequency;
* else the tracker's coalescing partner of ``a`` (``partner_mode``);
* else the mode nearest to ``a`` in frequency (the pair that would merge first);

never a degenerate twin of ``a`` (a symmetric doublet at equal frequency and growth,
:data:`uqbrake.learn.margins.DEGENERATE`), whose margin is zero whatever the inputs.

Each family's margin is smooth in the inputs where the family is present (one pair, no switch of
the governing pair as in the single ``pairs`` margin), so a surrogate per family and the series
system over them (:func:`uqbrake.learn.loop.series_system`) place the boundary with fewer runs
where several pairs take turns. A family absent from a realisation has no margin there (NaN).

Which families the tracker finds among a few tens of runs depends on the reference realisation the
others are matched to: from some references a mode branch is split into several families, each
present in only part of the input space, and a surrogate per such part predicts instability
beyond its runs. :func:`best_tracking` therefore tracks the runs against several references and
keeps the tracking with the fewest families (whole branches; ties: the larger mean presence).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from oracle.cea.result import UNSTABLE_TOL
from uqbrake.learn.margins import DEGENERATE, pair_margin

__all__ = ["family_margins", "closest_families", "fill_absent", "best_tracking", "reference_candidates",
           "family_components", "MAX_FAMILIES", "REFERENCES"]

#: families the learner fits at most (those ever unstable first, then those closest to it)
MAX_FAMILIES = 8
#: reference realisations the learner tries when it tracks its runs (the one giving the fewest families is kept)
REFERENCES = 16


def _partner(i: int, lam: np.ndarray, fam: np.ndarray, partner: np.ndarray, mode: np.ndarray) -> int:
    """Row of the coupling partner of row ``i`` within one realisation's rows (-1: none), never a
    degenerate twin (a symmetric doublet at equal frequency and growth, whose margin says nothing)."""
    w2 = 0.5 * (np.abs(lam) ** 2 + np.abs(lam[i]) ** 2)
    ok = np.abs(lam * lam - lam[i] * lam[i]) > DEGENERATE * w2
    ok[i] = False
    gap = np.abs(lam.imag - lam[i].imag)
    same = np.flatnonzero(ok & (fam == fam[i]))
    if same.size:
        return int(same[np.argmin(gap[same])])
    if partner[i] >= 0:
        hit = np.flatnonzero(ok & (mode == partner[i]))
        if hit.size:
            return int(hit[0])
    rest = np.flatnonzero(ok)
    return int(rest[np.argmin(gap[rest])]) if rest.size else -1


def family_margins(modes: pd.DataFrame, *, tol: float = UNSTABLE_TOL, band: tuple | None = None) -> pd.DataFrame:
    """The limit state of every family in every realisation (module docstring).

    Parameters
    ----------
    modes : pandas.DataFrame
        :attr:`uqbrake.modes.tracking_result.TrackingResult.modes` (columns ``realisation``,
        ``mode``, ``family``, ``frequency_hz``, ``real_part``, ``partner_mode``).
    tol : float
        Relative growth rate above which a mode counts as unstable.
    band : (float, float), optional
        Only the families whose median frequency [Hz] over the realisations lies in the band.

    Returns
    -------
    pandas.DataFrame
        Rows: realisation ids (sorted as in ``modes``); columns: family numbers; NaN where a family
        has no mode in a realisation, or the realisation has a single mode.
    """
    need = {"realisation", "mode", "family", "frequency_hz", "real_part", "partner_mode"}
    missing = sorted(need - set(modes.columns))
    if missing:
        raise ValueError(f"tracked modes lack columns {missing}; expected a TrackingResult.modes table")
    if band is not None and not (0 <= band[0] < band[1]):
        raise ValueError(f"band must be (fmin, fmax) with 0 <= fmin < fmax [Hz], got {band}")
    med = modes.groupby("family")["frequency_hz"].median()
    fams = med.index.to_numpy() if band is None else med.index[(med >= band[0]) & (med <= band[1])].to_numpy()
    out = pd.DataFrame(np.nan, index=pd.unique(modes["realisation"]), columns=fams.astype(int))
    keep = set(int(f) for f in fams)
    for rid, grp in modes.groupby("realisation", sort=False):
        fam = grp["family"].to_numpy(np.int64)
        if grp.shape[0] < 2 or not keep.intersection(fam.tolist()):
            continue
        freq = grp["frequency_hz"].to_numpy(float)
        sig = grp["real_part"].to_numpy(float)
        lam = sig + 2j * np.pi * freq
        lead = sig - tol * np.abs(lam)
        partner = grp["partner_mode"].to_numpy(np.int64)
        mode = grp["mode"].to_numpy(np.int64)
        for f in set(fam.tolist()) & keep:
            rows = np.flatnonzero(fam == f)
            a = int(rows[np.argmax(lead[rows])])
            b = _partner(a, lam, fam, partner, mode)
            if b >= 0:
                out.loc[rid, f] = float(pair_margin(lam[a], lam[b], tol))
    return out


def closest_families(margins: pd.DataFrame, k: int = MAX_FAMILIES) -> list:
    """The families worth a surrogate: every one unstable in some realisation, then those whose
    largest margin is nearest to instability, ``k`` in all (more only where more were unstable).

    Parameters
    ----------
    margins : pandas.DataFrame
        :func:`family_margins`.
    k : int

    Returns
    -------
    list
        Column labels of ``margins``, most critical first.
    """
    if k < 1:
        raise ValueError(f"at least one family must be kept, got k = {k}")
    top = margins.max(axis=0, skipna=True).dropna().sort_values(ascending=False)
    unstable = top[top > 0]
    return list(unstable.index) if unstable.size >= k else list(top.index[:k])


def fill_absent(margins: pd.DataFrame) -> pd.DataFrame:
    """Each family's margin where it is absent set to its most stable value seen (a family that is
    not there cannot be unstable): the surrogate of a family that lives only in part of the input
    space then learns "stable" outside it, instead of extrapolating its unstable side there.
    A family never seen stable is filled with minus its largest margin; realisations with no family
    at all stay NaN.

    Parameters
    ----------
    margins : pandas.DataFrame
        :func:`family_margins`.

    Returns
    -------
    pandas.DataFrame
        Same shape.
    """
    low = margins.min(axis=0, skipna=True)
    high = margins.max(axis=0, skipna=True)
    fill = low.where(low < 0, -high.abs())
    out = margins.fillna(fill)
    out[margins.isna().all(axis=1)] = np.nan
    return out


def reference_candidates(ids, k: int = REFERENCES) -> list:
    """``k`` reference candidates spread evenly through ``ids`` (all of them when fewer), first
    the middle one."""
    ids = list(ids)
    if k < 1:
        raise ValueError(f"at least one reference candidate is needed, got k = {k}")
    if len(ids) <= k:
        pos = list(range(len(ids)))
    else:
        pos = sorted({int(round(x)) for x in np.linspace(0, len(ids) - 1, k)})
    mid = len(ids) // 2
    order = [mid] + [p for p in pos if p != mid]
    return [ids[p] for p in order[:max(k, 1)]]


def best_tracking(track, candidates):
    """The tracking with the fewest families among ``track(reference)`` for each candidate
    (ties: the larger mean share of runs in which a family is present).

    Parameters
    ----------
    track : callable
        ``track(reference) -> TrackingResult``.
    candidates : sequence
        Reference ids (:func:`reference_candidates`).

    Returns
    -------
    TrackingResult
    """
    best, key = None, None
    for ref in candidates:
        tr = track(ref)
        m = tr.modes
        presence = m.groupby("family")["realisation"].nunique().to_numpy() / max(m["realisation"].nunique(), 1)
        k = (int(m["family"].nunique()), -float(presence.mean()))
        if key is None or k < key:
            best, key = tr, k
    if best is None:
        raise ValueError("no reference candidate to track against")
    return best


def family_components(track, candidates, *, band: tuple | None = None, max_families: int = MAX_FAMILIES) -> tuple:
    """The learner's components from its runs: the best tracking (:func:`best_tracking`), every
    family's margin (:func:`family_margins`) with absences filled (:func:`fill_absent`), and the
    families worth a surrogate (:func:`closest_families`).

    Parameters
    ----------
    track : callable
        ``track(reference) -> TrackingResult`` of the runs.
    candidates : sequence
        Reference ids.
    band : (float, float), optional
        [Hz]
    max_families : int

    Returns
    -------
    margins : pandas.DataFrame
        Rows: realisation ids; columns: the families kept, most critical first.
    tracking : TrackingResult
    """
    tracking = best_tracking(track, candidates)
    fm = fill_absent(family_margins(tracking.modes, band=band))
    cols = closest_families(fm, max_families) if fm.shape[1] else []
    return fm[cols], tracking
