"""Sobol indices from the coefficients of an orthonormal polynomial chaos expansion.

With independent inputs and orthonormal terms, the variance splits over the terms,
:math:`D = \\sum_{\\alpha \\ne 0} c_\\alpha^2`, and for a set of variables :math:`u`
(Sudret 2008, doi:10.1016/j.ress.2007.04.002):

.. math::

    S_u^{\\text{closed}} = \\frac{1}{D}\\sum_{\\alpha \\ne 0,\\ \\mathrm{supp}\\,\\alpha \\subseteq u} c_\\alpha^2,
    \\qquad
    S_u^{T} = \\frac{1}{D}\\sum_{\\mathrm{supp}\\,\\alpha \\cap u \\ne \\emptyset} c_\\alpha^2,
    \\qquad
    S_{ij} = \\frac{1}{D}\\sum_{\\mathrm{supp}\\,\\alpha = \\{i, j\\}} c_\\alpha^2 .

A single variable's first-order index is its closed index; a group's first-order index
(e.g. all roughness latent variables) is its closed index, the variance of
:math:`E[y \\mid x_u]`. An output of zero variance gets indices ``nan``.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

__all__ = ["sobol_from_coefficients", "group_sobol_from_coefficients", "second_order_from_coefficients"]


def _prep(coef, multi_indices):
    c = np.asarray(coef, dtype=float)
    A = np.asarray(multi_indices)
    if c.ndim == 1:
        c = c[:, None]
    if A.ndim != 2 or A.shape[0] != c.shape[0]:
        raise ValueError(f"coef has {c.shape[0]} rows but multi_indices has shape {A.shape}")
    nz = A.any(axis=1)
    sq = c * c
    sq[~nz] = 0.0
    D = sq.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = np.where(D > 0, 1.0 / D, np.nan)
    return A > 0, sq, inv


def sobol_from_coefficients(coef, multi_indices) -> tuple[np.ndarray, np.ndarray]:
    """First-order and total indices of every variable.

    Parameters
    ----------
    coef : array_like, shape (P,) or (P, m)
        Coefficients on orthonormal terms.
    multi_indices : array_like of int, shape (P, d)

    Returns
    -------
    first, total : ndarray, shape (d, m)
    """
    S, sq, inv = _prep(coef, multi_indices)
    only = S & (S.sum(axis=1, keepdims=True) == 1)
    first = only.T.astype(float) @ sq * inv
    total = S.T.astype(float) @ sq * inv
    return first, total


def group_sobol_from_coefficients(coef, multi_indices, groups: Mapping[str, Sequence[int]]):
    """Closed (first-order) and total indices of groups of variables.

    Parameters
    ----------
    coef, multi_indices : as in :func:`sobol_from_coefficients`
    groups : mapping of name to sequence of int
        Column indices of the variables of each group.

    Returns
    -------
    dict of name to (first, total), each ndarray of shape (m,)
    """
    S, sq, inv = _prep(coef, multi_indices)
    d = S.shape[1]
    out = {}
    for name, members in groups.items():
        idx = np.asarray(list(members), dtype=int)
        if idx.size == 0 or idx.min() < 0 or idx.max() >= d:
            raise ValueError(f"group {name!r} has members {list(members)}; expected indices in [0, {d})")
        inside = np.zeros(d, dtype=bool)
        inside[idx] = True
        touches = S[:, inside].any(axis=1)
        closed = touches & ~S[:, ~inside].any(axis=1)
        out[name] = (closed.astype(float) @ sq * inv, touches.astype(float) @ sq * inv)
    return out


def second_order_from_coefficients(coef, multi_indices) -> np.ndarray:
    """Second-order interaction indices :math:`S_{ij}`, shape (d, d, m), symmetric, zero diagonal."""
    S, sq, inv = _prep(coef, multi_indices)
    d = S.shape[1]
    out = np.zeros((d, d, sq.shape[1]))
    pairs = np.flatnonzero(S.sum(axis=1) == 2)
    for t in pairs:
        i, j = np.flatnonzero(S[t])
        out[i, j] += sq[t]
        out[j, i] += sq[t]
    return out * inv
