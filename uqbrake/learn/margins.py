"""Limit states ``g`` of one realisation from its modes (unstable where ``g > 0``).

* ``growth``: the largest growth rate beyond the instability threshold,
  :math:`\\max_j (\\mathrm{Re}\\,\\lambda_j - \\tau |\\lambda_j|)` [1/s] (the CEA's relative
  tolerance :math:`\\tau`, :data:`oracle.cea.result.UNSTABLE_TOL`): the raw quantity, flat at
  zero on the stable side of an undamped model (a surrogate of it cannot tell how far from the
  boundary a stable point is, so learning on it converges slowly or to a wrong P: the baseline).
* ``invariant``: the discriminant of the coupled pair. With :math:`\\lambda_a` the least stable
  mode and :math:`\\lambda_b` its nearest neighbour in frequency (its coupling partner),
  :math:`g = -\\mathrm{Re}[(\\lambda_a^2 - \\lambda_b^2)^2] / \\bar\\omega^4` with
  :math:`\\bar\\omega^2 = (|\\lambda_a|^2 + |\\lambda_b|^2)/2`. For an undamped pair the squared
  frequencies are the roots of one quadratic: real and apart when stable,
  :math:`g = -(\\omega_a^2 - \\omega_b^2)^2/\\bar\\omega^4 < 0`; merged into a complex pair at
  flutter, :math:`g = 16\\sigma^2\\omega^2/\\bar\\omega^4 > 0`. A polynomial in the matrix
  entries, smooth through the onset; :math:`16\\tau^2` is subtracted, so that a flutter pair counts
  where its growth rate passes the CEA's threshold :math:`\\sigma > \\tau|\\lambda|` (and two
  degenerate stable modes, whose discriminant is zero to round-off, do not). With damping the
  pair is first shifted by its mean real part :math:`\\bar\\sigma = (\\sigma_a + \\sigma_b)/2`
  (half the trace of the pair's 2 x 2 system, which friction coupling does not change):
  :math:`\\mu = \\lambda - \\bar\\sigma` is an undamped-like pair, merged into
  :math:`\\pm s + i\\omega` at flutter, and the pair is unstable where its growth splitting
  ``s`` passes :math:`s^* = \\tau\\bar\\omega - \\bar\\sigma`; so
  :math:`g = -\\mathrm{Re}[(\\mu_a^2 - \\mu_b^2)^2]/\\bar\\omega^4 - 16\\,s^*|s^*|/\\bar\\omega^2`
  (:func:`pair_margin`). Undamped (:math:`\\bar\\sigma = 0`) this is the expression above; its
  sign is the instability's exactly for a merged pair and for any pair at equal frequencies, and
  approximately otherwise (a mode unstable on its own, far in frequency from every other, can read
  stable; the learner's runs use the exact flag).
* ``pairs``: the series system over pairs: the largest of the same discriminant over every two
  modes adjacent in frequency (at least one of them in the band). Where several pairs can couple
  (a grid of oscillators, a brake) the least stable mode of an undamped model is any of the
  stable ones, and its partner with it; the largest pair discriminant is the pair closest to
  merging when all are stable and the merged pair when one flutters, so its sign is the
  instability's. Degenerate pairs (symmetric doublets with equal frequencies and no growth,
  :data:`DEGENERATE`) are left out: their discriminant is zero whatever the inputs. It has kinks
  where the governing pair changes.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from oracle.cea.result import UNSTABLE_TOL

__all__ = ["MARGINS", "realisation_margins", "pair_margin", "DEGENERATE"]

MARGINS = ("invariant", "pairs", "growth")

#: relative gap :math:`|\\lambda_a^2 - \\lambda_b^2| / \\bar\\omega^2` below which two adjacent modes
#: count as a degenerate pair (a symmetric doublet) and are left out of ``pairs``; a flutter pair
#: has the gap :math:`4\\sigma/\\omega`, so only growth rates below 2.5e-7 of the frequency are
#: left out with them
DEGENERATE = 1e-6


def pair_margin(a, b, tol: float = UNSTABLE_TOL) -> np.ndarray:
    """The damped pair's discriminant margin of pairs ``(a, b)`` of eigenvalues [1/s] (module docstring):
    :math:`-\\mathrm{Re}[(\\mu_a^2 - \\mu_b^2)^2]/\\bar\\omega^4 - 16\\,s^*|s^*|/\\bar\\omega^2`
    with :math:`\\mu = \\lambda - \\bar\\sigma`, :math:`s^* = \\tau\\bar\\omega - \\bar\\sigma`;
    shape of the broadcast."""
    a, b = np.asarray(a, complex), np.asarray(b, complex)
    w2 = 0.5 * (np.abs(a) ** 2 + np.abs(b) ** 2)
    sig = 0.5 * (a.real + b.real)       # half the pair's trace: unchanged by the coupling
    ma, mb = a - sig, b - sig
    s_star = tol * np.sqrt(w2) - sig    # the growth splitting the pair needs to pass the threshold
    return -np.real((ma * ma - mb * mb) ** 2) / w2 ** 2 - 16.0 * s_star * np.abs(s_star) / w2


def _upper(lam: np.ndarray, in_band: np.ndarray):
    """The positive-frequency modes and their band flags, or ``None`` when no pair can be formed."""
    up = np.imag(lam) > 0
    lam, in_band = lam[up], in_band[up]
    return None if lam.size < 2 or not in_band.any() else (lam, in_band)


def _pair_invariant(lam: np.ndarray, in_band: np.ndarray, tol: float = UNSTABLE_TOL) -> float:
    kept = _upper(lam, in_band)
    if kept is None:
        return float("nan")
    lam, in_band = kept
    cand = np.flatnonzero(in_band)
    a = int(cand[np.argmax(lam[cand].real)])
    others = np.delete(np.arange(lam.size), a)
    b = int(others[np.argmin(np.abs(lam[others].imag - lam[a].imag))])
    return float(pair_margin(lam[a], lam[b], tol))


def _pairs_invariant(lam: np.ndarray, in_band: np.ndarray, tol: float = UNSTABLE_TOL) -> float:
    kept = _upper(lam, in_band)
    if kept is None:
        return float("nan")
    lam, in_band = kept
    o = np.argsort(lam.imag, kind="stable")
    lam, in_band = lam[o], in_band[o]
    a, b = lam[:-1], lam[1:]
    g = pair_margin(a, b, tol)
    # a degenerate pair (equal frequencies by symmetry, no growth) says nothing about coupling
    degenerate = np.abs(a * a - b * b) <= DEGENERATE * 0.5 * (np.abs(a) ** 2 + np.abs(b) ** 2)
    near = (in_band[:-1] | in_band[1:]) & ~degenerate
    return float(np.max(g[near])) if near.any() else float(-16.0 * tol**2)


def realisation_margins(modes: pd.DataFrame, kind: str = "invariant", tol: float = UNSTABLE_TOL,
                        band: tuple | None = None) -> pd.Series:
    """``g`` per realisation of a store's ``results.parquet`` rows (columns ``index``, ``eig_real``,
    ``eig_imag``).

    Parameters
    ----------
    modes : pandas.DataFrame
        One row per mode and realisation.
    kind : {"invariant", "pairs", "growth"}
    tol : float
        Relative growth rate above which a mode counts as unstable.
    band : (float, float), optional
        Frequencies [Hz] of the modes whose instability is the event ("squeal near 9.4 kHz"):
        the least stable mode is sought among them (its partner among all modes); default every mode.

    Returns
    -------
    pandas.Series
        Indexed by realisation ``index``; NaN where a realisation has too few modes, or none in ``band``.
    """
    if kind not in MARGINS:
        raise ValueError(f"margin must be one of {MARGINS}, got {kind!r}")
    if band is not None and not (0 <= band[0] < band[1]):
        raise ValueError(f"band must be (fmin, fmax) with 0 <= fmin < fmax [Hz], got {band}")
    out = {}
    for idx, grp in modes.groupby("index", sort=True):
        lam = grp["eig_real"].to_numpy() + 1j * grp["eig_imag"].to_numpy()
        f = np.abs(lam.imag) / (2 * np.pi)
        in_band = np.ones(lam.size, bool) if band is None else (f >= band[0]) & (f <= band[1])
        if kind == "growth":
            out[int(idx)] = (float(np.max(lam.real[in_band] - tol * np.abs(lam[in_band]))) if in_band.any()
                             else float("nan"))
        elif kind == "pairs":
            out[int(idx)] = _pairs_invariant(lam, in_band, tol)
        else:
            out[int(idx)] = _pair_invariant(lam, in_band, tol)
    return pd.Series(out, dtype=float)
