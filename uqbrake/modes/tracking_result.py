"""What the mode tracker is set up with and what it returns: :class:`TrackerSettings`, the
:class:`TrackingResult` of tracked families (one row per realisation and mode, one per family,
the members' first shapes), :class:`FamilyRecord`, :func:`family_rows`, and the result's files
(:meth:`TrackingResult.save`, :func:`load_tracking`). The tracker itself is
:func:`uqbrake.modes.tracking.track_modes`, whose module docstring explains every setting.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "TrackerSettings",
    "FamilyRecord",
    "TrackingResult",
    "family_rows",
    "load_tracking",
    "MODE_COLUMNS",
]

#: Columns of :attr:`TrackingResult.modes`, one row per realisation and mode.
MODE_COLUMNS = (
    "realisation",  # realisation id (position, or the id given)
    "mode",  # index of the mode in its realisation (by frequency)
    "family",  # tracked family (coupled families merged), 0.. by reference frequency
    "member",  # family before coupling merges (a coupled family has several members)
    "frequency_hz",  # [Hz]
    "real_part",  # sigma [1/s]
    "damping_ratio",  # -sigma/|lambda| [-]
    "mac_ref",  # MAC with the candidate it was matched to (nan for a mode starting a family)
    "unstable",  # sigma > tol |lambda|
    "new_family",  # this mode started its member family
    "coupled",  # member of a coalescing pair with an unstable member in this realisation
    "partner_mode",  # mode index of its coalescing partner, -1 if none
    "matched_to",  # realisation id whose mode it was matched to (the reference in "reference" mode)
)

_STRATEGIES = ("reference", "continuation")


def _in_unit_interval(v) -> bool:
    return 0 < v <= 1


def _finite_nonnegative(v) -> bool:
    return v >= 0 and np.isfinite(v)


def _finite_positive_or_none(v) -> bool:
    return v is None or (v > 0 and np.isfinite(v))


#: ``(field, predicate, what it must be)`` of the numeric :class:`TrackerSettings`.
_SETTING_CHECKS = (
    ("mac_threshold", _in_unit_interval, "lie in (0, 1]"),
    ("freq_weight", _finite_nonnegative, "be finite and >= 0"),
    ("coupling_mac", _in_unit_interval, "lie in (0, 1]"),
    ("coupling_mac_split", _in_unit_interval, "lie in (0, 1]"),
    ("coupling_rtol", _finite_nonnegative, "be finite and >= 0"),
    ("cluster_rtol", _finite_nonnegative, "be finite and >= 0"),
    ("coupled_span_rtol", _finite_positive_or_none, "be finite and > 0 (or None)"),
)


def _row_indices(mac_rows) -> tuple:
    """``mac_rows`` as a tuple of distinct ints >= 0."""
    rows = np.asarray(mac_rows).reshape(-1)
    if rows.size == 0 or not np.issubdtype(rows.dtype, np.integer) or rows.min() < 0 \
            or np.unique(rows).size != rows.size:
        raise ValueError(f"mac_rows must be distinct row indices >= 0 (or None for all rows), got "
                         f"{rows.size} entries of dtype {rows.dtype}")
    return tuple(int(r) for r in rows)


@dataclass(frozen=True)
class TrackerSettings:
    """Settings of :func:`uqbrake.modes.tracking.track_modes`.

    Parameters
    ----------
    mac_threshold : float in (0, 1]
        A matched mode with lower MAC to its candidate starts a new family.
    freq_weight : float >= 0
        :math:`w_f` of the relative frequency distance in the assignment cost.
    coupling_mac : float in (0, 1]
        Mutual MAC above which two modes of one realisation may form a coalescing pair.
    coupling_mac_split : float in (0, 1]
        Mutual MAC above which an unstable and a stable mode of one realisation may form a pair.
    coupling_rtol : float >= 0
        Largest relative frequency gap ``|f_i - f_j| / mean(f_i, f_j)`` of a coalescing pair.
    cluster_rtol : float >= 0
        Candidates within this relative frequency distance of a mode's candidate form a cluster
        (e.g. the two members of a rotor doublet, any rotation of which is an eigenbasis); a mode
        whose MAC with its candidate fails the threshold is still accepted when its subspace MAC
        with the cluster passes. 0 switches this off.
    strategy : {"reference", "continuation"}
        Where candidates come from (module docstring).
    coupled_span_rtol : float > 0 or None
        Largest relative frequency span ``(f_max - f_min) / f_min`` of the first shapes of a coupled
        family's members: a coalescing pair whose two families would together exceed it is flagged
        ``coupled`` in that realisation but its families are not merged. With random contact a
        flutter mode coalesces with different neighbours in different realisations, and without a
        bound the merges chain across a whole band. ``None``: no bound.
    mac_rows : tuple of int or None
        Rows of the mode shapes (observation DOFs) on which shapes are compared in the assignment,
        the threshold and the cluster/coupled-family subspace tests; ``None``: all rows. Coalescing
        pairs are still found on all rows, and families keep their full shapes. For the FE brake,
        the rotor's rows: its shape is defined by the same structure in every realisation, while
        the pads' shapes at the observed points change with the random contact state.
    """

    mac_threshold: float = 0.6
    freq_weight: float = 1.0
    coupling_mac: float = 0.8
    coupling_mac_split: float = 0.3
    coupling_rtol: float = 0.02
    cluster_rtol: float = 0.01
    strategy: str = "reference"
    coupled_span_rtol: float | None = None
    mac_rows: tuple | None = None

    def __post_init__(self):
        for name, ok, expected in _SETTING_CHECKS:
            if not ok(getattr(self, name)):
                raise ValueError(f"{name} must {expected}, got {getattr(self, name)}")
        if self.strategy not in _STRATEGIES:
            raise ValueError(f"strategy must be one of {_STRATEGIES}, got {self.strategy!r}")
        if self.mac_rows is not None:
            object.__setattr__(self, "mac_rows", _row_indices(self.mac_rows))

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["mac_rows"] = None if self.mac_rows is None else list(self.mac_rows)
        return d


@dataclass(frozen=True)
class FamilyRecord:
    """One tracked family (a row of :attr:`TrackingResult.families`).

    Parameters
    ----------
    family : int
    members : tuple of int
        Member families before coupling merges; more than one for a coupled family.
    ref_frequency_hz : float [Hz]
        Frequency of the first shape of its lowest member.
    origin : {"reference", "new"}
        Whether a member is a reference mode, or all started in later realisations.
    n_present : int
        Realisations in which it has a mode.
    n_coupled : int
        Realisations in which its members coalesce with an unstable member.
    freq_hz_median : float [Hz]
        Median frequency of its per-realisation rows (:func:`family_rows`); nan if never present.
    mac_ref_median : float [-]
        Median MAC of those rows with their candidates.
    """

    family: int
    members: tuple
    ref_frequency_hz: float
    origin: str
    n_present: int
    n_coupled: int
    freq_hz_median: float
    mac_ref_median: float

    def __post_init__(self):
        if self.origin not in ("reference", "new"):
            raise ValueError(f"origin must be 'reference' or 'new', got {self.origin!r}")
        if not self.members:
            raise ValueError(f"family {self.family} has no members")
        if self.n_coupled > self.n_present or self.n_present < 0:
            raise ValueError(f"need 0 <= n_coupled <= n_present, got {self.n_coupled}, {self.n_present}")
        object.__setattr__(self, "members", tuple(int(k) for k in self.members))

    @property
    def coupled(self) -> bool:
        """Whether it merges a mode-coupling pair."""
        return len(self.members) > 1


@dataclass(frozen=True)
class TrackingResult:
    """Tracked families of a set of realisations.

    Parameters
    ----------
    modes : pandas.DataFrame
        One row per realisation and mode, columns :data:`MODE_COLUMNS`, in the order of the
        realisations given and by mode index.
    families : pandas.DataFrame
        One row per family: ``family, members`` ("+"-joined member ids), ``n_members``,
        ``ref_frequency_hz`` (first shape's frequency of its lowest member) [Hz], ``origin``
        (``"reference"`` or ``"new"``), ``n_present`` (realisations in which it has a mode),
        ``n_coupled`` (realisations where its members coalesce with an unstable member),
        ``freq_hz_median`` [Hz] and ``mac_ref_median`` of its :func:`family_rows`.
    member_shapes : ndarray of complex, shape (n_obs, n_members)
        First shape of each member (the reference mode, or the mode that started it).
    member_family : ndarray of int, shape (n_members,)
        Family of each member.
    reference : Any
        Id of the reference realisation.
    settings : TrackerSettings
    """

    modes: Any
    families: Any
    member_shapes: np.ndarray
    member_family: np.ndarray
    reference: Any
    settings: TrackerSettings = field(default_factory=TrackerSettings)

    def __post_init__(self):
        missing = [c for c in MODE_COLUMNS if c not in self.modes.columns]
        if missing:
            raise ValueError(f"modes table lacks columns {missing}")
        shapes = np.asarray(self.member_shapes, complex)
        fam = np.asarray(self.member_family, np.int64).reshape(-1)
        if shapes.ndim != 2 or shapes.shape[1] != fam.size:
            raise ValueError(
                f"member_shapes must have shape (n_obs, {fam.size}) for {fam.size} members, got {shapes.shape}"
            )
        object.__setattr__(self, "member_shapes", shapes)
        object.__setattr__(self, "member_family", fam)

    @property
    def n_families(self) -> int:
        return int(len(self.families))

    def family_records(self) -> list[FamilyRecord]:
        """:attr:`families` as :class:`FamilyRecord` s, by family."""
        return [
            FamilyRecord(int(r.family), tuple(int(k) for k in str(r.members).split("+")), float(r.ref_frequency_hz),
                         str(r.origin), int(r.n_present), int(r.n_coupled), float(r.freq_hz_median),
                         float(r.mac_ref_median))
            for r in self.families.itertuples(index=False)
        ]

    def family_rows(self):
        """One row per realisation and family (:func:`family_rows`)."""
        return family_rows(self.modes)

    def family_shapes(self) -> np.ndarray:
        """Representative shape of each family (its lowest member's first shape), (n_obs, n_families)."""
        first = [int(np.flatnonzero(self.member_family == f)[0]) for f in range(self.n_families)]
        return self.member_shapes[:, first]

    def save(self, folder) -> Path:
        """Write ``modes.parquet``, ``families.parquet``, ``member_shapes.npz`` and ``tracking.json``."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        modes = self.modes.copy()
        # Parquet columns need one type: ids of mixed types (ints and a separate "reference") are
        # written as strings
        for col in ("realisation", "matched_to"):
            if modes[col].dtype == object and len({type(v) for v in modes[col]}) > 1:
                modes[col] = modes[col].astype(str)
        modes.to_parquet(folder / "modes.parquet", index=False)
        self.families.to_parquet(folder / "families.parquet", index=False)
        np.savez(folder / "member_shapes.npz", member_shapes=self.member_shapes, member_family=self.member_family)
        meta = {"settings": self.settings.to_dict(), "reference": _jsonable(self.reference)}
        (folder / "tracking.json").write_text(json.dumps(meta, indent=2) + "\n")
        return folder


def _jsonable(v):
    if isinstance(v, np.generic):
        return v.item()
    return v


def load_tracking(folder) -> TrackingResult:
    """Read a :class:`TrackingResult` written by :meth:`TrackingResult.save`."""
    import pandas as pd

    folder = Path(folder)
    for name in ("modes.parquet", "families.parquet", "member_shapes.npz", "tracking.json"):
        if not (folder / name).is_file():
            raise FileNotFoundError(f"{folder} holds no tracking result ({name} missing)")
    meta = json.loads((folder / "tracking.json").read_text())
    with np.load(folder / "member_shapes.npz") as z:
        shapes, fam = z["member_shapes"], z["member_family"]
    return TrackingResult(
        modes=pd.read_parquet(folder / "modes.parquet"),
        families=pd.read_parquet(folder / "families.parquet"),
        member_shapes=shapes,
        member_family=fam,
        reference=meta["reference"],
        settings=TrackerSettings(**meta["settings"]),
    )


def family_rows(modes):
    """One row per realisation and family: the member with the largest real part.

    Parameters
    ----------
    modes : pandas.DataFrame
        :attr:`TrackingResult.modes` (columns :data:`MODE_COLUMNS`, extra columns are carried).

    Returns
    -------
    pandas.DataFrame
        The row of the member with the largest ``real_part`` of each (realisation, family), with
        ``unstable`` = any member unstable, ``coupled`` = any member coupled and ``n_members`` =
        member modes present in that realisation; sorted by family, then realisation order of
        first appearance.
    """
    import pandas as pd

    if len(modes) == 0:
        out = modes.copy()
        out["n_members"] = np.zeros(0, np.int64)
        return out
    df = modes.reset_index(drop=True)
    key = ["realisation", "family"]
    grp = df.groupby(key, sort=False)
    idx = grp["real_part"].idxmax()
    out = df.loc[idx.to_numpy()].copy()
    agg = grp.agg(unstable_any=("unstable", "any"), coupled_any=("coupled", "any"), n_members=("mode", "size"))
    out = out.merge(agg, left_on=key, right_index=True, how="left")
    out["unstable"] = out.pop("unstable_any").astype(bool)
    out["coupled"] = out.pop("coupled_any").astype(bool)
    out["n_members"] = out["n_members"].astype("int64")
    first = {r: k for k, r in enumerate(pd.unique(df["realisation"]))}
    out["_r"] = out["realisation"].map(first)
    out = out.sort_values(["family", "_r"], kind="stable").drop(columns="_r").reset_index(drop=True)
    return out
