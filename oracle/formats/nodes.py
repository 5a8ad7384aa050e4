"""The node table of an FE mesh as ABAQUS and NASTRAN files give it: original node (grid) ids,
coordinates, and named sets."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["NodeTable"]


@dataclass(frozen=True)
class NodeTable:
    """Nodes with their file ids.

    Attributes
    ----------
    ids : numpy.ndarray of int64, shape (n,)
        The node labels (ABAQUS) or grid ids (NASTRAN) as in the file, in file order; they are the
        node part of the matrix files' ``(node, dof)`` pairs.
    xyz : numpy.ndarray of float, shape (n, 3)
        Coordinates in the file's length unit (basic/global Cartesian system); 2-D files get z = 0.
    node_sets : dict of str to numpy.ndarray of int64
        Set name to node ids, ascending and unique.
    element_sets : dict of str to numpy.ndarray of int64
        Set name to element ids, ascending and unique (ABAQUS; empty for NASTRAN).
    """

    ids: np.ndarray
    xyz: np.ndarray
    node_sets: dict = field(default_factory=dict)
    element_sets: dict = field(default_factory=dict)

    def coordinates(self, ids) -> np.ndarray:
        """Coordinates of the nodes ``ids``, shape (k, 3); ``ValueError`` naming an unknown id."""
        ids = np.asarray(ids, dtype=np.int64).ravel()
        order = np.argsort(self.ids, kind="stable")
        at = np.searchsorted(self.ids[order], ids)
        at = np.minimum(at, len(order) - 1)
        bad = self.ids[order][at] != ids
        if bad.any():
            raise ValueError(f"node {ids[bad][0]} is not in the node table; expected one of its {len(self.ids)} ids")
        return self.xyz[order[at]]
