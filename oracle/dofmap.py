"""DOF maps: which node and which direction every row of a model's matrices is, and where the nodes are.

A :class:`DofMap` describes the rows of a model's ``n x n`` matrices: row ``i`` is DOF ``dof[i]``
(1..6 = ux, uy, uz, rx, ry, rz, as in ABAQUS and NASTRAN) of node ``node[i]`` (an integer label,
not an index). Nodes carry coordinates ``xyz`` in the model's length unit (whatever unit the
coordinates were written in; metres for our FE brake) and belong to named node sets (components,
node sets of the mesh files). Labels, MAC on chosen DOFs, rotor ``(m, n)`` and mode-shape files
read only this map, so a user's matrices get them as our own FE brake does.

Components. A DOF's component is the first set of an ordered list of component sets that holds its
node (*first match wins*, so overlapping sets are resolved by the order the spec lists them);
DOFs of nodes in none of them get :data:`UNASSIGNED`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

__all__ = ["DofMap", "DofMapError", "DOF_NAMES", "UNASSIGNED", "from_brake_model", "from_node_table",
           "BRAKE_COMPONENTS"]

#: DOF numbers 1..6 and their names.
DOF_NAMES = {1: "ux", 2: "uy", 3: "uz", 4: "rx", 5: "ry", 6: "rz"}

#: Component of a DOF whose node is in none of the component sets.
UNASSIGNED = "other"

#: Component sets of :func:`from_brake_model`'s map in the order that reproduces the FE brake's
#: energy groups (``oracle.fe.model.ENERGY_GROUPS``): top-hat nodes before the rest of the rotor;
#: a lumped body's rotation node counts as the body.
BRAKE_COMPONENTS = ("top_hat", "rotor", "inner_pad", "outer_pad", "calliper", "bracket")

#: How many offending items a message lists.
_SHOWN = 5


class DofMapError(ValueError):
    """A DOF map that is not consistent (duplicate DOFs, bad DOF numbers, nodes without coordinates)."""


def _listed(items) -> str:
    items = list(items)
    more = f" ... ({len(items)} in all)" if len(items) > _SHOWN else ""
    return ", ".join(str(i) for i in items[:_SHOWN]) + more


def _frozen(a, dtype, name: str, ndim: int) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    if out.ndim != ndim:
        raise DofMapError(f"{name} must be {ndim}-dimensional, got shape {out.shape}")
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class DofMap:
    """Node and direction of every matrix row, node coordinates and node sets.

    Parameters
    ----------
    node : array_like of int, shape (n_dof,)
        Node label of each DOF row.
    dof : array_like of int, shape (n_dof,)
        Direction of each row, 1..6 (ux, uy, uz, rx, ry, rz).
    node_ids : array_like of int, shape (n_nodes,)
        Labels of the nodes with coordinates (unique; may include nodes without DOFs).
    xyz : array_like of float, shape (n_nodes, 3) [model length unit]
    sets : dict str -> array_like of int
        Named node sets (components, mesh node sets): node labels, each among ``node_ids``.

    Raises
    ------
    DofMapError
        A duplicate ``(node, dof)``, a DOF outside 1..6, a DOF node or set member without
        coordinates, duplicate node ids, non-finite coordinates or a bad set name (offenders listed).
    """

    node: np.ndarray
    dof: np.ndarray
    node_ids: np.ndarray
    xyz: np.ndarray
    sets: dict = field(default_factory=dict)

    def __post_init__(self):
        node = _frozen(self.node, np.int64, "node", 1)
        dof = _frozen(self.dof, np.int64, "dof", 1)
        ids = _frozen(self.node_ids, np.int64, "node_ids", 1)
        xyz = _frozen(self.xyz, float, "xyz", 2)
        if node.size != dof.size:
            raise DofMapError(f"node and dof must have one entry per DOF row, got {node.size} and {dof.size}")
        if xyz.shape != (ids.size, 3):
            raise DofMapError(f"xyz must have shape ({ids.size}, 3) for {ids.size} node ids, got {xyz.shape}")
        bad = np.flatnonzero((dof < 1) | (dof > 6))
        if bad.size:
            raise DofMapError(f"dof must lie in 1..6 (ux, uy, uz, rx, ry, rz); rows {_listed(bad)} have "
                              f"{_listed(dof[bad])}")
        uniq, counts = np.unique(ids, return_counts=True)
        if (counts > 1).any():
            raise DofMapError(f"node ids must be unique; repeated: {_listed(uniq[counts > 1])}")
        if not np.isfinite(xyz).all():
            rows = np.flatnonzero(~np.isfinite(xyz).all(axis=1))
            raise DofMapError(f"coordinates must be finite; nodes {_listed(ids[rows])} are not")
        pairs, counts = np.unique(np.column_stack([node, dof]), axis=0, return_counts=True)
        if (counts > 1).any():
            raise DofMapError(f"each (node, dof) may appear once; repeated: "
                              f"{_listed(tuple(map(int, p)) for p in pairs[counts > 1])}")
        missing = np.setdiff1d(node, ids)
        if missing.size:
            raise DofMapError(f"every DOF's node needs coordinates; nodes without: {_listed(missing)}")
        sets = {}
        for name, members in dict(self.sets).items():
            if not isinstance(name, str) or not name.strip() or any(c in name for c in ";,\n"):
                raise DofMapError(f"set names must be non-empty strings without ';' or ',', got {name!r}")
            m = np.unique(np.asarray(members, np.int64).reshape(-1))
            out = np.setdiff1d(m, ids)
            if out.size:
                raise DofMapError(f"set {name!r} holds nodes without coordinates: {_listed(out)}")
            m.setflags(write=False)
            sets[name] = m
        for name, a in (("node", node), ("dof", dof), ("node_ids", ids), ("xyz", xyz), ("sets", sets)):
            object.__setattr__(self, name, a)

    @property
    def n_dof(self) -> int:
        """Number of DOF rows (the size of the matrices)."""
        return int(self.node.size)

    def node_index(self) -> np.ndarray:
        """Index into ``node_ids`` (and ``xyz``) of each DOF row's node, shape (n_dof,)."""
        order = np.argsort(self.node_ids, kind="stable")
        return order[np.searchsorted(self.node_ids, self.node, sorter=order)]

    def dof_xyz(self) -> np.ndarray:
        """Coordinates of each DOF row's node, shape (n_dof, 3) [model length unit]."""
        return self.xyz[self.node_index()]

    def _check_sets(self, names: Sequence[str]) -> list:
        names = [names] if isinstance(names, str) else list(names)
        unknown = [n for n in names if n not in self.sets]
        if unknown:
            raise DofMapError(f"unknown node sets {unknown}; the map has {sorted(self.sets)}")
        return names

    def rows_of(self, set_names: str | Sequence[str], dofs: Sequence[int] | None = None) -> np.ndarray:
        """DOF rows whose node is in any of ``set_names`` (and, when given, whose dof is in ``dofs``).

        Returns
        -------
        ndarray of int64, shape (k,)
            Increasing row indices.

        Raises
        ------
        DofMapError
            A set name the map does not have (the known ones listed).
        """
        names = self._check_sets(set_names)
        members = np.concatenate([self.sets[n] for n in names]) if names else np.zeros(0, np.int64)
        sel = np.isin(self.node, members)
        if dofs is not None:
            sel &= np.isin(self.dof, np.asarray(list(dofs), np.int64))
        return np.flatnonzero(sel)

    def component_codes(self, components: Sequence[str] | None = None) -> np.ndarray:
        """Index into ``components`` of each DOF row's component (first match wins), -1 for none.

        Parameters
        ----------
        components : sequence of str, optional
            Component sets in order of precedence (default: every set, in the map's order).

        Returns
        -------
        ndarray of int64, shape (n_dof,)
        """
        comps = list(self.sets) if components is None else self._check_sets(components)
        code = np.full(self.n_dof, -1, np.int64)
        for i, name in reversed(list(enumerate(comps))):  # earlier sets overwrite later ones
            code[np.isin(self.node, self.sets[name])] = i
        return code

    def component_names(self, components: Sequence[str] | None = None) -> np.ndarray:
        """Component name of each DOF row (:meth:`component_codes`; :data:`UNASSIGNED` for none).

        Returns
        -------
        ndarray of str (object), shape (n_dof,)
        """
        comps = list(self.sets) if components is None else self._check_sets(components)
        names = np.array([*comps, UNASSIGNED], dtype=object)
        return names[self.component_codes(comps)]

    def node_rows(self, dofs: Sequence[int]) -> np.ndarray:
        """DOF row of each node and each of ``dofs``, -1 where the node lacks it.

        Returns
        -------
        ndarray of int64, shape (n_nodes, len(dofs))
        """
        out = np.full((self.node_ids.size, len(dofs)), -1, np.int64)
        idx = self.node_index()
        for j, d in enumerate(dofs):
            rows = np.flatnonzero(self.dof == int(d))
            out[idx[rows], j] = rows
        return out

    def translations(self) -> np.ndarray:
        """Rows of ux, uy, uz per node (for shapes), -1 where missing, shape (n_nodes, 3)."""
        return self.node_rows((1, 2, 3))

    def rotations(self) -> np.ndarray:
        """Rows of rx, ry, rz per node, -1 where missing, shape (n_nodes, 3)."""
        return self.node_rows((4, 5, 6))

    def subset(self, rows) -> "DofMap":
        """The map of some DOF rows (e.g. a study's observation DOFs), in the order given; nodes and
        sets are kept."""
        rows = np.asarray(rows, np.int64).reshape(-1)
        if rows.size and (rows.min() < 0 or rows.max() >= self.n_dof):
            raise DofMapError(f"rows must lie in [0, {self.n_dof}); got range [{rows.min()}, {rows.max()}]")
        return DofMap(self.node[rows], self.dof[rows], self.node_ids, self.xyz, self.sets)


def from_brake_model(model) -> DofMap:
    """The DOF map of an ``oracle.fe`` brake model (rows = its free DOFs, coordinates in m).

    Free DOF ``i`` is the model's DOF ``g = free[i] = 3 * k + d`` of node index ``k``: its node label
    is ``k + 1`` and its dof ``d + 1`` (ux, uy, uz), except for the rotation nodes of the lumped
    bodies, whose three DOFs are rotations (dof ``d + 4``: rx, ry, rz).

    Sets: one per ``oracle.fe.model.COMPONENTS`` name (from ``node_component``), plus ``top_hat``
    (rotor nodes of top-hat elements only, ``dof_group`` 2); ``calliper`` and ``bracket`` also hold
    their body's rotation node. With :data:`BRAKE_COMPONENTS` as components (first match wins),
    a DOF's component is its energy group's (``rotor`` being both rotor groups).
    """
    from oracle.fe.model import COMPONENTS, ENERGY_GROUPS, LUMPED_BODIES

    free = np.asarray(model.free, np.int64)
    comp = np.asarray(model.node_component, np.int64)
    coords = np.asarray(model.coords, float)
    k, d = free // 3, free % 3
    rot_codes = [rc for _tc, rc in LUMPED_BODIES.values()]
    dof = d + 1 + 3 * np.isin(comp[k], rot_codes)
    labels = np.arange(coords.shape[0], dtype=np.int64) + 1
    sets = {name: labels[comp == c] for c, name in enumerate(COMPONENTS)}
    for name, (tc, rc) in LUMPED_BODIES.items():
        sets[name] = labels[(comp == tc) | (comp == rc)]
    group = np.asarray(model.dof_group, np.int64)
    hat = np.unique(k[group == ENERGY_GROUPS.index("top_hat")]) + 1
    sets["top_hat"] = hat
    return DofMap(k + 1, dof, labels, coords, sets)


def from_node_table(dofs, node_table) -> DofMap:
    """The DOF map of a DOF list and a node table read from ABAQUS / NASTRAN files.

    Parameters
    ----------
    dofs : array_like of int, shape (n_dof, 2)
        ``(node label, dof 1..6)`` of each matrix row, in row order (as an ABAQUS matrix-output
        reader returns it).
    node_table
        Any object with ``ids`` (n_nodes,) int, ``xyz`` (n_nodes, 3) float [model length unit] and
        ``node_sets`` (dict name -> array of node ids).

    Raises
    ------
    DofMapError
        ``dofs`` not of shape (n, 2), or any :class:`DofMap` inconsistency.
    """
    d = np.asarray(dofs)
    if d.ndim != 2 or d.shape[1] != 2:
        raise DofMapError(f"dofs must have shape (n_dof, 2) of (node label, dof 1..6), got {d.shape}")
    if d.size and not np.all(np.mod(d, 1) == 0):
        raise DofMapError("dofs must hold integers (node label, dof 1..6)")
    sets = {str(k): v for k, v in dict(getattr(node_table, "node_sets", None) or {}).items()}
    return DofMap(d[:, 0].astype(np.int64), d[:, 1].astype(np.int64), node_table.ids, node_table.xyz, sets)
