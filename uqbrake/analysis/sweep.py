"""Stability maps: every mode's growth rate and frequency against one parameter, by continuation.

The mode-coupling diagram brake engineers draw: the CEA is run at a grid of values of one
parameter (the friction coefficient, the pressure, the speed: any parameter the oracle takes),
and the modes are followed from each step to the next as *branches* by the Hungarian assignment
on :math:`1 - \\mathrm{MAC}` of the observed shapes plus the relative eigenvalue change
(:func:`track_branches`). A mode entering the band starts a branch, one leaving it ends its branch.

For each branch that goes unstable, :func:`onsets` gives the critical value (the first step where
:math:`\\sigma` crosses from :math:`\\le 0` to :math:`> 0`, linearly interpolated between the two
steps and, with ``refine``, bisected with further CEAs) and its **coupling partner**: the branch
whose growth rate fell meanwhile by at least a ``share`` of the unstable branch's rise, nearest in
frequency at the onset and within ``window`` (relative) of it. Friction changes the stiffness only,
so the sum of the eigenvalues is fixed: mode coupling hands damping from one mode to its partner
while moving their frequencies together (they merge where damping is light; with unequal damping
the onset comes before they merge, the destabilisation paradox, and with gyroscopic terms they may
not merge at all, so a closing gap is reported, not asked for). A mode destabilised on its own (negative
damping of a falling friction law) has no partner and is reported so.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from uqbrake.modes.mac import mac_matrix

__all__ = ["Branches", "Onset", "sweep", "track_branches", "onsets"]


@dataclass(frozen=True)
class Branches:
    """Modes followed across the steps of a sweep.

    Attributes
    ----------
    values : ndarray, shape (n_steps,)
        The swept parameter's values.
    lam : ndarray of complex, shape (n_steps, n_branches) [1/s + i rad/s]
        Eigenvalue of each branch at each step (nan where the branch is not in the band).
    shapes : list of ndarray or None, length n_steps
        Each step's observed shapes, ``(n_obs, n_modes)``.
    mode_index : ndarray of int, shape (n_steps, n_branches)
        Column of each branch in its step's result (-1 where absent).
    mac_step : ndarray, shape (n_steps, n_branches)
        MAC of each branch's shape with its shape at the step before (nan at the first step or a start).
    """

    values: np.ndarray
    lam: np.ndarray
    shapes: list
    mode_index: np.ndarray
    mac_step: np.ndarray

    @property
    def n_branches(self) -> int:
        return int(self.lam.shape[1])

    @property
    def sigma(self) -> np.ndarray:
        """Growth rates [1/s], shape (n_steps, n_branches)."""
        return self.lam.real

    @property
    def freq_hz(self) -> np.ndarray:
        """Frequencies [Hz], shape (n_steps, n_branches)."""
        return self.lam.imag / (2.0 * np.pi)


@dataclass(frozen=True)
class Onset:
    """Where a branch goes unstable.

    Attributes
    ----------
    branch : int
    value : float
        Critical value of the swept parameter (interpolated, or bisected with ``refine``).
    freq_hz : float [Hz]
        The branch's frequency at the onset step.
    partner : int or None
        Coupling partner branch (module docstring), None if the branch destabilises alone.
    partner_gap_hz : tuple of float or None
        Frequency gap to the partner at the first step and at the onset [Hz].
    max_sigma : float [1/s]
        Largest growth rate of the branch over the sweep.
    """

    branch: int
    value: float
    freq_hz: float
    partner: int | None
    partner_gap_hz: tuple | None
    max_sigma: float


def sweep(oracle: Callable, base: Mapping[str, float], name: str, values: Sequence[float], *, seed=None,
          progress=None) -> list:
    """CEA results of ``oracle`` at ``base`` with ``name`` set to each of ``values``.

    Parameters
    ----------
    oracle : callable ``(params, seed=None) -> CEAResult``
    base : mapping of str to float
        Every other parameter.
    name : str
        The swept parameter (it must be one the oracle takes).
    values : sequence of float
    seed : numpy.random.SeedSequence, optional
        Passed at every step, so an oracle's own randomness (roughness) is the same draw throughout.
    progress : callable, optional
        ``progress(iterable) -> iterable`` (e.g. ``tqdm``).

    Returns
    -------
    list of CEAResult, one per value
    """
    vals = [float(v) for v in values]
    if len(vals) < 2:
        raise ValueError(f"a sweep needs at least 2 values of {name!r}, got {len(vals)}")
    if np.any(np.diff(vals) <= 0):
        raise ValueError(f"the values of {name!r} must increase, got {vals}")
    it = progress(vals) if progress is not None else vals
    return [oracle({**base, name: v}, seed=seed) for v in it]


def track_branches(values, results, *, freq_weight: float = 1.0, min_mac: float = 0.3,
                   max_rel_jump: float = 0.1) -> Branches:
    """Follow modes across the steps of a sweep (module docstring).

    Parameters
    ----------
    values : sequence of float, length n_steps
    results : sequence of CEAResult, length n_steps
    freq_weight : float
        Weight of :math:`|\\Delta\\lambda| / |\\lambda|` beside :math:`1 - \\mathrm{MAC}` in the cost.
    min_mac : float
        A match with a lower MAC (where shapes exist) starts a new branch instead.
    max_rel_jump : float
        A match whose eigenvalue moves by more than this (relative) starts a new branch instead.

    Returns
    -------
    Branches
    """
    values = np.asarray(values, float)
    if len(results) != values.size:
        raise ValueError(f"{len(results)} results for {values.size} values")
    rows_lam, rows_idx, rows_mac, shapes = [], [], [], []
    prev_branch: list = []  # branch id of each mode of the previous step
    prev_lam, prev_X = np.zeros(0, complex), None
    n_br = 0
    for res in results:
        lam = np.asarray(res.eigenvalues)
        X = np.asarray(res.mode_shapes) if res.mode_shapes.size else None
        shapes.append(X)
        branch_of = [-1] * lam.size
        mac_of = [np.nan] * lam.size
        if lam.size and prev_lam.size:
            rel = np.abs(lam[None, :] - prev_lam[:, None]) / np.maximum(np.abs(prev_lam[:, None]), 1e-300)
            mac = mac_matrix(prev_X, X) if (X is not None and prev_X is not None) else np.ones_like(rel)
            cost = (1.0 - mac) + freq_weight * rel
            r, c = linear_sum_assignment(cost)
            for i, j in zip(r, c, strict=True):
                if mac[i, j] >= min_mac and rel[i, j] <= max_rel_jump:
                    branch_of[j] = prev_branch[i]
                    mac_of[j] = float(mac[i, j])
        for j in range(lam.size):
            if branch_of[j] < 0:
                branch_of[j] = n_br
                n_br += 1
        rows_lam.append(dict(zip(branch_of, lam, strict=True)))
        rows_idx.append(dict(zip(branch_of, range(lam.size), strict=True)))
        rows_mac.append(dict(zip(branch_of, mac_of, strict=True)))
        prev_branch, prev_lam, prev_X = branch_of, lam, X
    L = np.full((values.size, n_br), np.nan, complex)
    idx = np.full((values.size, n_br), -1, int)
    M = np.full((values.size, n_br), np.nan)
    for s in range(values.size):
        for b, v in rows_lam[s].items():
            L[s, b], idx[s, b], M[s, b] = v, rows_idx[s][b], rows_mac[s][b]
    return Branches(values, L, shapes, idx, M)


def _crossing(values, sigma, tol):
    """First step pair (a, a+1) with sigma[a] <= tol[a] and tol[a+1] < sigma[a+1], and the interpolated value."""
    for a in range(values.size - 1):
        s0, s1 = sigma[a], sigma[a + 1]
        if np.isfinite(s0) and np.isfinite(s1) and s0 <= tol[a] and tol[a + 1] < s1:
            t = (0.0 - s0) / (s1 - s0) if s1 != s0 else 0.0
            return a, float(values[a] + np.clip(t, 0.0, 1.0) * (values[a + 1] - values[a]))
    return None, None


def onsets(branches: Branches, *, sigma_tol: float = 0.0, rel_tol: float = 0.0, refine: Callable | None = None,
           refine_steps: int = 30, share: float = 0.25, window: float = 0.1) -> list:
    """Critical value and coupling partner of every branch that goes unstable (module docstring).

    Parameters
    ----------
    branches : Branches
    sigma_tol : float [1/s]
        Growth rates up to this count as stable (round-off of undamped coupled pairs).
    rel_tol : float
        ... and so do growth rates up to ``rel_tol * |lambda|`` (a damping ratio of ``-rel_tol``).
    refine : callable, optional
        ``refine(value) -> CEAResult`` at the other parameters of the sweep: the onset is then bisected
        between the two bracketing steps, following the branch by MAC (or nearest eigenvalue).
    refine_steps : int
        Bisection steps.
    share : float
        A partner's growth rate must fall by at least this fraction of the unstable branch's rise.
    window : float
        A partner's frequency at the onset lies within this fraction of the unstable branch's.

    Returns
    -------
    list of Onset, by increasing critical value
    """
    v = branches.values
    sig, frq = branches.sigma, branches.freq_hz
    out = []
    tol = np.maximum(sigma_tol, rel_tol * np.abs(branches.lam))
    for b in range(branches.n_branches):
        a, crit = _crossing(v, sig[:, b], tol[:, b])
        if a is None:
            continue
        if refine is not None:
            crit = _bisect(branches, b, a, refine, refine_steps, sigma_tol, rel_tol)
        f_on = frq[a + 1, b]
        first = int(np.flatnonzero(np.isfinite(frq[:, b]))[0])
        partner, gaps = None, None
        best = np.inf
        rise = sig[a + 1, b] - sig[first, b]
        for c in range(branches.n_branches):
            if c == b or not (np.isfinite(frq[a + 1, c]) and np.isfinite(frq[first, c])):
                continue
            g0, g1 = abs(frq[first, c] - frq[first, b]), abs(frq[a + 1, c] - f_on)
            drop = sig[first, c] - sig[a + 1, c]
            if g1 <= window * f_on and drop >= share * rise and g1 < best:
                best, partner, gaps = g1, c, (float(g0), float(g1))
        out.append(Onset(b, float(crit), float(f_on), partner, gaps, float(np.nanmax(sig[:, b]))))
    return sorted(out, key=lambda o: o.value)


def _bisect(branches: Branches, b: int, a: int, refine: Callable, steps: int, tol: float, rel_tol: float) -> float:
    lo, hi = float(branches.values[a]), float(branches.values[a + 1])
    ref_lam = branches.lam[a, b]
    X = branches.shapes[a]
    ref_x = None if X is None else X[:, branches.mode_index[a, b]]
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        res = refine(mid)
        lam = np.asarray(res.eigenvalues)
        if not lam.size:
            break
        score = np.abs(lam - ref_lam) / abs(ref_lam)
        if ref_x is not None and res.mode_shapes.size:
            score = score + (1.0 - mac_matrix(ref_x[:, None], np.asarray(res.mode_shapes))[0])
        # at a merging point the branch and its partner match the reference equally well: either
        # of them growing means the pair has gone unstable
        near = score <= score.min() + 0.1
        if np.any(lam[near].real > np.maximum(tol, rel_tol * np.abs(lam[near]))):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)
