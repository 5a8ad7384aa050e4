"""Symmetric matrices stored as one triangle: detection and mirroring, shared by the ABAQUS and
NASTRAN readers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["Completed", "complete", "is_exactly_symmetric", "one_triangle"]


@dataclass(frozen=True)
class Completed:
    """A matrix assembled from ``(row, column, value)`` entries.

    Attributes
    ----------
    matrix : scipy.sparse.csr_matrix of float, shape (n, n)
    mirrored : bool
        Entries whose mirror image was missing were copied across the diagonal (the file held a
        triangle, lower or upper, of a symmetric matrix, or a mix of both).
    """

    matrix: sp.csr_matrix
    mirrored: bool


def complete(rows, cols, values, n: int, symmetric: bool | None) -> Completed:
    """Assemble entries into a square matrix, mirroring a stored triangle of a symmetric one.

    Parameters
    ----------
    rows, cols : array_like of int, shape (k,)
        0-based positions; a position given twice is an error (files list each entry once).
    values : array_like of float, shape (k,)
    n : int
        Matrix size.
    symmetric : bool or None
        ``False``: the entries are the full matrix, nothing is mirrored. ``True``: the matrix is
        symmetric; every off-diagonal entry without its mirror image gets it, and an entry whose
        mirror is given with another value is an error. ``None`` (detect): as ``True`` unless some
        ``(i, j)`` and ``(j, i)`` are both given with different values, then as ``False``.

    Returns
    -------
    Completed

    Raises
    ------
    ValueError
        A position given twice, or ``symmetric=True`` with a mirrored pair that differs; the
        message names the first such position (0-based).
    """
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    values = np.asarray(values, dtype=float)
    key = rows * n + cols
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    twice = np.flatnonzero(sorted_key[1:] == sorted_key[:-1])
    if twice.size:
        k = order[twice[0] + 1]
        raise ValueError(f"entry (row {rows[k]}, column {cols[k]}) given twice; expected each entry once")
    mirror_key = cols * n + rows
    at = np.searchsorted(sorted_key, mirror_key)
    found = at < key.size
    found[found] = sorted_key[at[found]] == mirror_key[found]
    off = rows != cols
    paired = found & off
    differs = paired.copy()
    differs[paired] = values[order[at[paired]]] != values[paired]
    if symmetric is None:
        symmetric = not differs.any()
    elif symmetric and differs.any():
        k = np.flatnonzero(differs)[0]
        raise ValueError(
            f"entries (row {rows[k]}, column {cols[k]}) and its mirror differ "
            f"({values[k]!r} vs {values[order[at[k]]]!r}); expected a symmetric matrix"
        )
    lonely = off & ~found if symmetric else np.zeros(key.shape, bool)
    r = np.concatenate([rows, cols[lonely]])
    c = np.concatenate([cols, rows[lonely]])
    v = np.concatenate([values, values[lonely]])
    matrix = sp.csr_matrix((v, (r, c)), shape=(n, n))
    return Completed(matrix, bool(lonely.any()))


def is_exactly_symmetric(A) -> bool:
    """Whether the sparse matrix ``A`` equals its transpose entry for entry."""
    A = sp.csr_matrix(A)
    return (A != A.T).nnz == 0


def one_triangle(A, lower: bool = True) -> sp.coo_matrix:
    """The lower (``row >= column``) or upper triangle of ``A``, diagonal included, with entries
    sorted row by row."""
    A = sp.csr_matrix(A)
    A.sum_duplicates()
    T = sp.tril(A, format="csr") if lower else sp.triu(A, format="csr")
    T.sort_indices()
    return T.tocoo()
