"""Mode tracking: the modes of many realisations grouped into families by MAC.

Each realisation's modes are matched one-to-one to *candidate* modes by the Hungarian method
(:func:`scipy.optimize.linear_sum_assignment`) on the cost

.. math::

    c_{ij} = \\bigl(1 - \\mathrm{MAC}(\\phi_i, \\psi_j)\\bigr)
             + w_f\\,\\frac{|f_i - f_j|}{f_j},

where :math:`\\phi_i, f_i` are the realisation's shapes and frequencies [Hz], :math:`\\psi_j, f_j`
the candidates', and :math:`w_f` is :attr:`TrackerSettings.freq_weight` (default 1: a 5 %
frequency distance costs as much as a MAC deficit of 0.05; it breaks ties between shapes that MAC
alone cannot tell apart and keeps the assignment from jumping across the band). A matched mode whose
MAC with its candidate is below :attr:`TrackerSettings.mac_threshold` starts a new family instead,
unless its subspace MAC with a *cluster* of candidates at nearly the same frequency passes
(:attr:`TrackerSettings.cluster_rtol`): the two members of a rotor doublet ((m, 0) sine and cosine
modes) may come out in any rotation of their plane, each with MAC about 0.5 to both references.

Candidates come from one of two strategies:

* ``"reference"``: the reference realisation's modes (the nominal model, or one named by id),
  plus the first shape of every family started later (so the realisation order matters only
  through the families started before a realisation is visited). A veering pair whose shapes rotate by more than 45°
  is assigned by *shape* here: no single snapshot can tell veering from crossing.
* ``"continuation"``: realisations are visited along a minimum spanning tree of the (standardised)
  input parameters grown from the reference (Prim's order); each is matched to the modes of its
  nearest already-tracked realisation, plus the first shape of families that realisation lacks.
  Shapes then change little per step, so families follow *branches*: veering (shapes exchanged
  between two branches) does not swap identities, and crossings (shapes kept, frequency order
  swapped) do not either.

Mode coupling. Near the onset of mode-coupling (flutter) instability two modes coalesce: their
frequencies merge and their shapes become parallel (MAC -> 1), so MAC cannot tell them apart. Two
modes of one realisation whose frequencies differ by at most :attr:`TrackerSettings.coupling_rtol`
and whose mutual MAC is at least :attr:`TrackerSettings.coupling_mac` (at and just before onset),
or at least :attr:`TrackerSettings.coupling_mac_split` when one is unstable and the other stable
(past onset the frequencies stay locked while the shapes drift apart again: the mutual MAC falls to
0.5 in the undamped 2-dof model; distinct modes on many DOFs have MAC near 0) form a *coalescing pair*; such
a mode is accepted for its candidate when the subspace MAC (:func:`uqbrake.modes.mac.subspace_mac`) with
the span of both candidates assigned to the pair passes the threshold. When a coalescing pair has an
unstable member, the two families it was assigned to are merged into one *coupled family* (in every
realisation; from then on a mode is also accepted by its subspace MAC with all of a coupled family's
candidates, since past onset the pair's shapes need not resemble either member's first shape): its
members keep their own rows (column ``member``), and :func:`family_rows` gives one row per
realisation and family with the larger real part and that member's frequency.

Matching rows. :attr:`TrackerSettings.mac_rows` restricts every MAC of the matching (assignment,
threshold, subspace tests) to some rows of the shapes, e.g. the rotor's observation DOFs of the
FE brake, whose pads' observed shapes change with the random contact state; coalescing pairs are
found on all rows.

The settings and the result (:class:`TrackerSettings`, :class:`TrackingResult`, :class:`FamilyRecord`,
:func:`family_rows`, :func:`load_tracking`) live in :mod:`uqbrake.modes.tracking_result` and are
importable from here too; this module is the tracker, :func:`track_modes`, in its steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from uqbrake.modes.mac import auto_mac, mac_matrix, subspace_mac
from uqbrake.modes.tracking_result import (
    MODE_COLUMNS,
    FamilyRecord,
    TrackerSettings,
    TrackingResult,
    family_rows,
    load_tracking,
)

__all__ = [
    "TrackerSettings",
    "FamilyRecord",
    "TrackingResult",
    "track_modes",
    "family_rows",
    "continuation_order",
    "load_tracking",
    "MODE_COLUMNS",
]


# --- inputs ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Modes:
    lam: np.ndarray  # (n,) complex
    shapes: np.ndarray  # (n_obs, n) complex
    unstable: np.ndarray  # (n,) bool
    match: np.ndarray | None = None  # (n_rows, n): the shapes' TrackerSettings.mac_rows (None: all)

    @property
    def mshapes(self) -> np.ndarray:
        """Shapes compared in the assignment (the ``mac_rows`` of :attr:`shapes`)."""
        return self.shapes if self.match is None else self.match

    def with_rows(self, rows) -> "_Modes":
        if rows is None:
            return self
        match = self.shapes[list(rows)] if self.lam.size else np.zeros((len(rows), 0), complex)
        return _Modes(self.lam, self.shapes, self.unstable, match)

    @property
    def freq(self) -> np.ndarray:
        return self.lam.imag / (2 * np.pi)


def _as_modes(obj, rid) -> _Modes:
    lam = np.asarray(obj.eigenvalues, complex).reshape(-1)
    shapes = np.asarray(obj.mode_shapes, complex)
    if shapes.ndim != 2 or shapes.shape[1] != lam.size:
        raise ValueError(f"realisation {rid!r}: mode_shapes has shape {shapes.shape}, expected (n_obs, {lam.size})")
    if lam.size and shapes.shape[0] == 0:
        raise ValueError(f"realisation {rid!r} keeps no mode shapes; tracking needs shapes at observation DOFs")
    if np.any(lam.imag <= 0):
        raise ValueError(f"realisation {rid!r}: eigenvalues must have positive imaginary part "
                         "(positive-frequency half)")
    unstable = np.asarray(obj.unstable, bool).reshape(-1) if hasattr(obj, "unstable") else lam.real > 0
    return _Modes(lam, shapes, unstable)


def continuation_order(params, start: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Prim's order of a minimum spanning tree over standardised parameters.

    Parameters
    ----------
    params : array_like of float, shape (n, d)
        Inputs of each realisation; every column is scaled by its standard deviation (constant
        columns are left as they are).
    start : int
        Row of the root (the reference realisation).

    Returns
    -------
    order : ndarray of int, shape (n,)
        Visit order, ``order[0] == start``.
    parent : ndarray of int, shape (n,)
        Nearest earlier-visited row of each row (``-1`` for the root).
    """
    P = np.asarray(params, float)
    if P.ndim == 1:
        P = P[:, None]
    n = P.shape[0]
    if not (0 <= start < n):
        raise ValueError(f"start must index one of {n} realisations, got {start}")
    if not np.all(np.isfinite(P)):
        raise ValueError("params must be finite")
    sd = P.std(axis=0)
    P = P / np.where(sd > 0, sd, 1.0)
    best = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    done = np.zeros(n, bool)
    order = np.empty(n, np.int64)
    cur = start
    for step in range(n):
        order[step] = cur
        done[cur] = True
        d = np.einsum("ij,ij->i", P - P[cur], P - P[cur])
        closer = (~done) & (d < best)
        best[closer] = d[closer]
        parent[closer] = cur
        if step + 1 < n:
            cand = np.where(done, np.inf, best)
            cur = int(np.argmin(cand))
    parent[start] = -1
    return order, parent


# --- matching ----------------------------------------------------------------------------------
def _coalescing_partners(m: _Modes, s: TrackerSettings) -> np.ndarray:
    n = m.lam.size
    partner = np.full(n, -1, np.int64)
    if n < 2:
        return partner
    amac = auto_mac(m.shapes)
    f = m.freq
    gap = np.abs(f[:, None] - f[None, :]) / (0.5 * (f[:, None] + f[None, :]))
    # parallel shapes (just before and at onset), or one unstable and one stable member (past onset,
    # where the pair's shapes drift apart again while their frequencies stay locked)
    split = (m.unstable[:, None] != m.unstable[None, :]) & (amac >= s.coupling_mac_split)
    ii, jj = np.nonzero(np.triu(((amac >= s.coupling_mac) | split) & (gap <= s.coupling_rtol), k=1))
    for k in np.argsort(-amac[ii, jj], kind="stable"):
        i, j = ii[k], jj[k]
        if partner[i] < 0 and partner[j] < 0:
            partner[i], partner[j] = j, i
    return partner


def _match(m: _Modes, cand_shapes: np.ndarray, cand_freq: np.ndarray, s: TrackerSettings,
           cand_group: np.ndarray | None = None):
    """Candidate index of every mode (-1: new), its MAC, and the coalescing partners.

    ``cand_shapes`` are on the matching rows (:attr:`_Modes.mshapes`).

    ``cand_group`` is the coupled family of each candidate: a mode failing the threshold with its
    candidate is still accepted when it passes with the span of all candidates of that family."""
    n = m.lam.size
    assign = np.full(n, -1, np.int64)
    mac_of = np.full(n, np.nan)
    partner = _coalescing_partners(m, s)
    if n == 0 or cand_shapes.shape[1] == 0:
        return assign, mac_of, partner
    mac = mac_matrix(m.mshapes, cand_shapes)
    cost = (1.0 - mac) + s.freq_weight * np.abs(m.freq[:, None] - cand_freq[None, :]) / cand_freq[None, :]
    rows, cols = linear_sum_assignment(cost)
    proposed = np.full(n, -1, np.int64)
    proposed[rows] = cols
    for i, c in zip(rows, cols, strict=True):
        if mac[i, c] >= s.mac_threshold or any(
                subspace_mac(m.mshapes[:, i], cand_shapes[:, span])[0] >= s.mac_threshold
                for span in _fallback_spans(c, partner[i], proposed, cand_freq, cand_group, s)):
            assign[i] = c
            mac_of[i] = mac[i, c]
    return assign, mac_of, partner


def _fallback_spans(c: int, p: int, proposed: np.ndarray, cand_freq: np.ndarray, cand_group, s: TrackerSettings):
    """Candidate spans by whose subspace MAC a mode proposed for candidate ``c`` is still accepted
    when its MAC with ``c`` fails the threshold, tried in turn (lazily: the first pass wins):
    ``c`` with the candidate proposed for its coalescing partner ``p``; all candidates of ``c``'s
    coupled family (``cand_group``); the cluster of candidates within
    :attr:`TrackerSettings.cluster_rtol` of ``c``'s frequency. Spans of one candidate are skipped."""
    if p >= 0 and proposed[p] >= 0:
        yield [c, proposed[p]]
    if cand_group is not None:
        group = np.flatnonzero(cand_group == cand_group[c])
        if group.size > 1:
            yield group
    if s.cluster_rtol > 0:
        cluster = np.flatnonzero(np.abs(cand_freq - cand_freq[c]) <= s.cluster_rtol * cand_freq[c])
        if cluster.size > 1:
            yield cluster


class _UnionFind:
    """Disjoint sets of members, with the lowest and highest member frequency of each set."""

    def __init__(self):
        self.parent: list[int] = []
        self.lo: list[float] = []
        self.hi: list[float] = []

    def add(self, freq: float = float("nan")) -> int:
        self.parent.append(len(self.parent))
        self.lo.append(freq)
        self.hi.append(freq)
        return len(self.parent) - 1

    def span(self, a: int, b: int) -> float:
        """Relative frequency span ``(max - min) / min`` of the union of the sets of ``a`` and ``b``."""
        ra, rb = self.find(a), self.find(b)
        lo, hi = min(self.lo[ra], self.lo[rb]), max(self.hi[ra], self.hi[rb])
        return (hi - lo) / lo

    def find(self, a: int) -> int:
        while self.parent[a] != a:
            self.parent[a] = self.parent[self.parent[a]]
            a = self.parent[a]
        return a

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            keep, gone = min(ra, rb), max(ra, rb)
            self.parent[gone] = keep
            self.lo[keep] = min(self.lo[keep], self.lo[gone])
            self.hi[keep] = max(self.hi[keep], self.hi[gone])


# --- the tracker -------------------------------------------------------------------------------
class _Members:
    """Member families found so far: first shape of each (all rows and matching rows), its
    frequency [Hz] and origin, and the coupling merges between them (:class:`_UnionFind`)."""

    def __init__(self):
        self.uf = _UnionFind()
        self.shape: list[np.ndarray] = []  # first shape of each member, all rows
        self.mshape: list[np.ndarray] = []  # the same on the matching rows
        self.freq: list[float] = []
        self.origin: list[str] = []

    def __len__(self) -> int:
        return len(self.shape)

    def add(self, m: _Modes, i: int, origin: str) -> int:
        """Start a member with mode ``i`` of ``m``; returns its id."""
        k = self.uf.add(float(m.freq[i]))
        self.shape.append(m.shapes[:, i])
        self.mshape.append(m.mshapes[:, i])
        self.freq.append(float(m.freq[i]))
        self.origin.append(origin)
        return k


@dataclass(frozen=True)
class _Step:
    """One realisation's modes after matching: member of each mode, MAC with its candidate,
    coalescing partner, whether it started a member, and whose modes it was matched to."""

    members: np.ndarray  # (n,) int
    mac_of: np.ndarray  # (n,) float, nan for a new member
    partner: np.ndarray  # (n,) int, -1 if none
    new: np.ndarray  # (n,) bool
    matched_to: Any


def _ids_and_objects(realisations) -> tuple[list, list]:
    """Realisation ids (a mapping's keys, else positions) and the CEA results, in order."""
    if isinstance(realisations, Mapping):
        return list(realisations.keys()), list(realisations.values())
    objs = list(realisations)
    return list(range(len(objs))), objs


def _reference(modes: list, ids: list, reference):
    """``(position or None, modes, id)`` of the reference: the first realisation, a separate
    result (id ``"reference"``), or the realisation with id ``reference``."""
    if reference is None:
        return 0, modes[0], ids[0]
    if hasattr(reference, "eigenvalues"):
        return None, _as_modes(reference, "reference"), "reference"
    if reference not in ids:
        raise ValueError(f"reference {reference!r} is not a realisation id (ids run {ids[:3]}...)")
    pos = ids.index(reference)
    return pos, modes[pos], reference


def _check_rows(modes: list, ids: list, n_obs: int, mac_rows) -> None:
    """Every realisation's shapes have the reference's ``n_obs`` rows, and ``mac_rows`` lie among them."""
    for m, rid in zip(modes, ids, strict=True):
        if m.lam.size and m.shapes.shape[0] != n_obs:
            raise ValueError(
                f"realisation {rid!r} has shapes at {m.shapes.shape[0]} DOFs, the reference at {n_obs}"
            )
    if mac_rows is not None and max(mac_rows) >= n_obs:
        raise ValueError(f"mac_rows reach row {max(mac_rows)}; the shapes have {n_obs} rows")


def _visit_order(s: TrackerSettings, params, n: int, ref_pos) -> tuple[np.ndarray, np.ndarray]:
    """Order in which the ``n`` realisations are matched, and the position whose modes each is
    matched to (``-1``: the reference's modes; only the ``"continuation"`` strategy uses it)."""
    if s.strategy == "continuation":
        if params is None:
            raise ValueError("strategy 'continuation' needs params (n_realisations, d)")
        P = np.asarray(params, float)
        P = P[:, None] if P.ndim == 1 else P
        if P.shape[0] != n:
            raise ValueError(f"params has {P.shape[0]} rows for {n} realisations")
        if ref_pos is not None:
            return continuation_order(P, ref_pos)
        # a separate reference sits at the mean of the inputs: row 0, dropped again
        order, parent = continuation_order(np.vstack([P.mean(axis=0, keepdims=True), P]), 0)
        return order[1:] - 1, (parent - 1)[1:]
    if ref_pos is None:
        return np.arange(n), np.full(n, -1, np.int64)
    order = np.r_[ref_pos, np.delete(np.arange(n), ref_pos)]
    parent = np.full(n, ref_pos, np.int64)
    parent[ref_pos] = -1
    return order, parent


def _candidates(nb_modes: _Modes, nb_members: np.ndarray, members: _Members, n_match: int):
    """Candidates of a realisation: the neighbour's modes, then the first shape of every member the
    neighbour lacks. Returns their shapes on the matching rows (n_match, k), frequencies [Hz] (k,),
    member ids (k,) and coupled family (union-find root) (k,)."""
    absent = np.setdiff1d(np.arange(len(members)), nb_members)
    shapes = np.column_stack([nb_modes.mshapes.reshape(n_match, -1)] + [members.mshape[a][:, None] for a in absent])
    freq = np.r_[nb_modes.freq, np.array([members.freq[a] for a in absent])]
    member = np.r_[nb_members, absent].astype(np.int64)
    group = np.array([members.uf.find(int(k)) for k in member], np.int64)
    return shapes, freq, member, group


def _reference_step(m: _Modes, ref_members: np.ndarray, ref_id, s: TrackerSettings) -> _Step:
    """The reference realisation itself: each mode is its own reference member, MAC 1."""
    return _Step(ref_members.copy(), np.ones(m.lam.size), _coalescing_partners(m, s), np.zeros(m.lam.size, bool),
                 ref_id)


def _matched_step(m: _Modes, nb_modes: _Modes, nb_members: np.ndarray, matched_to, members: _Members,
                  n_match: int, s: TrackerSettings) -> _Step:
    """Match ``m`` to the candidates of its neighbour; a mode left unmatched starts a member."""
    cand_shapes, cand_freq, cand_member, cand_group = _candidates(nb_modes, nb_members, members, n_match)
    assign, mac_of, partner = _match(m, cand_shapes, cand_freq, s, cand_group)
    mem = np.where(assign >= 0, cand_member[np.maximum(assign, 0)], -1)
    new = mem < 0
    for i in np.flatnonzero(new):
        mem[i] = members.add(m, int(i), "new")
    return _Step(mem, mac_of, partner, new, matched_to)


def _merge_coupled(m: _Modes, step: _Step, uf: _UnionFind, s: TrackerSettings) -> np.ndarray:
    """Flag the coalescing pairs of ``m`` with an unstable member, and merge their members' families
    (unless their span would exceed :attr:`TrackerSettings.coupled_span_rtol`); returns the flags."""
    coupled = np.zeros(m.lam.size, bool)
    for i in np.flatnonzero(step.partner >= 0):
        p = step.partner[i]
        if p > i and (m.unstable[i] or m.unstable[p]):
            mi, mp = int(step.members[i]), int(step.members[p])
            if s.coupled_span_rtol is None or uf.span(mi, mp) <= s.coupled_span_rtol:
                uf.union(mi, mp)
            coupled[i] = coupled[p] = True
    return coupled


def _append_rows(rows: dict, rid, m: _Modes, step: _Step, coupled: np.ndarray) -> None:
    """Add one realisation's modes to the columns :data:`MODE_COLUMNS` (members not yet renumbered)."""
    n = m.lam.size
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = -m.lam.real / np.abs(m.lam)
    rows["realisation"].extend([rid] * n)
    rows["mode"].extend(range(n))
    rows["family"].extend(step.members)  # roots resolved by _renumber
    rows["member"].extend(step.members)
    rows["frequency_hz"].extend(m.freq)
    rows["real_part"].extend(m.lam.real)
    rows["damping_ratio"].extend(zeta)
    rows["mac_ref"].extend(np.where(step.new, np.nan, step.mac_of))
    rows["unstable"].extend(m.unstable)
    rows["new_family"].extend(step.new)
    rows["coupled"].extend(coupled)
    rows["partner_mode"].extend(step.partner)
    rows["matched_to"].extend([step.matched_to] * n)


def _renumber(members: _Members, n_obs: int):
    """Members numbered by first frequency, families by their lowest member.

    Returns
    -------
    mem_new : ndarray of int, shape (n_members,)
        New number of each member (by id).
    fam_of_old : ndarray of int, shape (n_members,)
        Family of each member (by id).
    mem_order : ndarray of int, shape (n_members,)
        Member ids in the new order.
    member_family : ndarray of int, shape (n_members,)
        Family of each member (new order).
    member_shapes : ndarray of complex, shape (n_obs, n_members)
        First shapes (new order).
    """
    n_mem = len(members)
    mem_order = np.argsort(np.asarray(members.freq), kind="stable")
    mem_new = np.empty(n_mem, np.int64)
    mem_new[mem_order] = np.arange(n_mem)
    roots = np.array([members.uf.find(k) for k in range(n_mem)], np.int64)
    fam_min: dict = {}
    for k in mem_order:  # ascending frequency: first member seen per root is the lowest
        fam_min.setdefault(int(roots[k]), len(fam_min))
    fam_of_old = np.array([fam_min[int(r)] for r in roots], np.int64)
    member_family = np.empty(n_mem, np.int64)
    member_family[mem_new] = fam_of_old
    member_shapes = (np.column_stack([members.shape[k] for k in mem_order]) if n_mem
                     else np.zeros((n_obs, 0), complex))
    return mem_new, fam_of_old, mem_order, member_family, member_shapes


def _modes_table(rows: dict, mem_new: np.ndarray, fam_of_old: np.ndarray, ids: list, ref_id):
    """:attr:`TrackingResult.modes` from the collected columns: members renumbered, families
    resolved, rows in the order of the realisations given (a separate reference first) and by mode."""
    import pandas as pd

    old_member = np.asarray(rows["member"], np.int64)
    table = pd.DataFrame({c: rows[c] for c in MODE_COLUMNS})
    table["member"] = mem_new[old_member] if old_member.size else old_member
    table["family"] = fam_of_old[old_member] if old_member.size else old_member
    pos_of = {rid: k for k, rid in enumerate(ids)}
    pos_of.setdefault(ref_id, -1)
    table["_pos"] = table["realisation"].map(pos_of)
    table = table.sort_values(["_pos", "mode"], kind="stable").drop(columns="_pos").reset_index(drop=True)
    return table.astype({"mode": "int64", "family": "int64", "member": "int64", "unstable": bool,
                         "new_family": bool, "coupled": bool, "partner_mode": "int64"})


def track_modes(
    realisations: Sequence | Mapping,
    *,
    reference=None,
    settings: TrackerSettings | None = None,
    params=None,
) -> TrackingResult:
    """Group the modes of many realisations into families.

    Parameters
    ----------
    realisations : sequence or mapping of CEA results
        Objects with ``eigenvalues`` (complex, shape (n_modes,), positive frequencies [1/s + i rad/s]),
        ``mode_shapes`` (complex, shape (n_obs, n_modes), the same observation DOFs in all) and
        ``unstable`` (bool, shape (n_modes,)), e.g. :class:`oracle.cea.CEAResult` or
        :class:`uqbrake.run.store.RealisationRecord`. A mapping's keys are the realisation ids; a
        sequence's ids are positions.
    reference : id, CEA result or None
        The realisation whose modes are the reference families: an id of ``realisations``, or a
        separate result (e.g. the nominal model, id ``"reference"``, not itself a row of the table);
        ``None`` takes the first realisation.
    settings : TrackerSettings, optional
    params : array_like of float, shape (n_realisations, d), optional
        Inputs of each realisation, in the order of ``realisations``; required by the
        ``"continuation"`` strategy (a separate ``reference`` result sits at the mean of ``params``).

    Returns
    -------
    TrackingResult
    """
    s = settings or TrackerSettings()
    ids, objs = _ids_and_objects(realisations)
    if not objs and reference is None:
        raise ValueError("no realisations to track")
    modes = [_as_modes(o, rid) for o, rid in zip(objs, ids, strict=True)]
    ref_pos, ref_modes, ref_id = _reference(modes, ids, reference)
    n_obs = ref_modes.shapes.shape[0]
    _check_rows(modes, ids, n_obs, s.mac_rows)
    if s.mac_rows is not None:
        modes = [m.with_rows(s.mac_rows) for m in modes]
        ref_modes = modes[ref_pos] if ref_pos is not None else ref_modes.with_rows(s.mac_rows)
    n_match = n_obs if s.mac_rows is None else len(s.mac_rows)
    order, parent = _visit_order(s, params, len(objs), ref_pos)

    members = _Members()
    ref_members = np.array([members.add(ref_modes, j, "reference") for j in range(ref_modes.lam.size)], np.int64)
    tracked: dict[int, np.ndarray] = {}  # realisation position -> member of each mode
    rows: dict[str, list] = {c: [] for c in MODE_COLUMNS}
    for pos in order:
        m = modes[pos]
        if ref_pos is not None and pos == ref_pos:
            step = _reference_step(m, ref_members, ref_id, s)
        elif s.strategy == "continuation" and parent[pos] >= 0:
            par = parent[pos]
            step = _matched_step(m, modes[par], tracked[par], ids[par], members, n_match, s)
        else:
            step = _matched_step(m, ref_modes, ref_members, ref_id, members, n_match, s)
        tracked[pos] = step.members
        coupled = _merge_coupled(m, step, members.uf, s)
        _append_rows(rows, ids[pos], m, step, coupled)

    mem_new, fam_of_old, mem_order, member_family, member_shapes = _renumber(members, n_obs)
    table = _modes_table(rows, mem_new, fam_of_old, ids, ref_id)
    fam_summary = _family_summary(table, member_family, np.asarray(members.freq)[mem_order],
                                  np.asarray(members.origin)[mem_order])
    return TrackingResult(table, fam_summary, member_shapes, member_family, ref_id, s)


def _family_summary(table, member_family, member_freq, member_origin):
    import pandas as pd

    fr = family_rows(table)
    n_fam = int(member_family.max()) + 1 if member_family.size else 0
    out = {k: [] for k in ("family", "members", "n_members", "ref_frequency_hz", "origin", "n_present",
                           "n_coupled", "freq_hz_median", "mac_ref_median")}
    g = fr.groupby("family")
    for f in range(n_fam):
        mem = np.flatnonzero(member_family == f)
        out["family"].append(f)
        out["members"].append("+".join(str(int(k)) for k in mem))
        out["n_members"].append(int(mem.size))
        out["ref_frequency_hz"].append(float(member_freq[mem[0]]))
        out["origin"].append("reference" if "reference" in set(member_origin[mem]) else "new")
        if f in g.groups:
            sub = g.get_group(f)
            out["n_present"].append(int(len(sub)))
            out["n_coupled"].append(int(sub["coupled"].sum()))
            out["freq_hz_median"].append(float(sub["frequency_hz"].median()))
            out["mac_ref_median"].append(float(sub["mac_ref"].median()))
        else:
            out["n_present"].append(0)
            out["n_coupled"].append(0)
            out["freq_hz_median"].append(float("nan"))
            out["mac_ref_median"].append(float("nan"))
    return pd.DataFrame(out)
