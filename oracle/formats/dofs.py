"""DOF bookkeeping shared by the matrix readers: a DOF is a pair of integers ``(node, dof)``
(ABAQUS node label and degree of freedom 1-6, NASTRAN grid or scalar point and component 0-6).

The DOF order of every matrix this package returns is **ascending by node, then by dof**
(lexicographic on the pair, negative node labels first when they are kept). Matrices of one model
read from several files are mapped onto the sorted union of their DOF sets (:func:`union`,
:func:`embed`), so that M, K and C of one model align row for row.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["dof_keys", "embed", "locate", "union"]

_SHIFT = np.int64(2**32)


def dof_keys(dofs) -> np.ndarray:
    """One int64 key per DOF whose order is the ``(node, dof)`` order.

    Parameters
    ----------
    dofs : array_like of int, shape (n, 2)
        ``(node, dof)`` pairs; nodes within +-2**31, dofs in ``[0, 2**31)``.

    Returns
    -------
    numpy.ndarray of int64, shape (n,)
        ``node * 2**32 + dof``.
    """
    dofs = np.asarray(dofs, dtype=np.int64).reshape(-1, 2)
    if dofs.size and (dofs[:, 1].min() < 0 or dofs[:, 1].max() >= 2**31
                      or np.abs(dofs[:, 0]).max() >= 2**31):
        raise ValueError("DOF pairs out of range: expected |node| < 2**31 and 0 <= dof < 2**31")
    return dofs[:, 0] * _SHIFT + dofs[:, 1]


def union(*dof_lists) -> np.ndarray:
    """The sorted union of DOF lists.

    Parameters
    ----------
    *dof_lists : array_like of int, shape (n_i, 2)

    Returns
    -------
    numpy.ndarray of int64, shape (n, 2)
        Unique ``(node, dof)`` pairs, ascending by node then dof.
    """
    keys = np.unique(np.concatenate([dof_keys(d) for d in dof_lists] or [np.zeros(0, np.int64)]))
    nodes = np.floor_divide(keys, _SHIFT)
    return np.column_stack([nodes, keys - nodes * _SHIFT]).astype(np.int64)


def locate(pairs, dofs) -> np.ndarray:
    """Positions of ``pairs`` in the sorted DOF list ``dofs``.

    Parameters
    ----------
    pairs : array_like of int, shape (k, 2)
    dofs : array_like of int, shape (n, 2)
        Sorted and unique, as :func:`union` returns them.

    Returns
    -------
    numpy.ndarray of int64, shape (k,)
        0-based rows of ``dofs``; ``ValueError`` naming the first pair that is not there.
    """
    keys, table = dof_keys(pairs), dof_keys(dofs)
    at = np.searchsorted(table, keys)
    bad = (at >= table.size) | (table[np.minimum(at, max(table.size - 1, 0))] != keys) if table.size \
        else np.ones(keys.shape, bool)
    if bad.any():
        node, dof = np.asarray(pairs).reshape(-1, 2)[np.flatnonzero(bad)[0]]
        raise ValueError(f"DOF (node {node}, dof {dof}) is not in the DOF list; expected one of its pairs")
    return at.astype(np.int64)


def embed(A, dofs, onto) -> sp.csr_matrix:
    """``A`` (rows and columns in the order ``dofs``) as a matrix on the DOF list ``onto``.

    Parameters
    ----------
    A : sparse or array_like, shape (n, n)
    dofs : array_like of int, shape (n, 2)
        The DOFs of ``A``'s rows and columns, each of them in ``onto``.
    onto : array_like of int, shape (N, 2)
        Sorted unique DOF list (:func:`union`).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (N, N)
        Zero rows and columns at the DOFs ``A`` does not have.
    """
    where = locate(dofs, onto)
    coo = sp.coo_matrix(A)
    N = len(np.asarray(onto).reshape(-1, 2))
    return sp.csr_matrix((coo.data, (where[coo.row], where[coo.col])), shape=(N, N))
