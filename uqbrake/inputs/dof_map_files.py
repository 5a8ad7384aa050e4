"""A DOF map from a user's solver files: the DOF labels of ABAQUS MATRIX INPUT or DMIG matrices and
the nodes and sets of an ABAQUS ``.inp`` or a NASTRAN bulk-data file (``GRID``, ``SET1``).

ABAQUS set names are case-insensitive; they are written in lower case (``ROTOR`` -> ``rotor``).
NASTRAN ``SET1`` sets keep their ids as names.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

from uqbrake.errors import UqbrakeError

__all__ = ["NODE_FILE_SUFFIXES", "dof_map_from_files", "read_node_file"]

#: Node files by ending: ABAQUS input, NASTRAN bulk data.
NODE_FILE_SUFFIXES = {".inp": "abaqus", ".bdf": "nastran", ".dat": "nastran", ".nas": "nastran", ".blk": "nastran"}


def read_node_file(path: str | os.PathLike):
    """The :class:`oracle.formats.nodes.NodeTable` of an ABAQUS ``.inp`` (set names in lower case) or
    NASTRAN bulk-data file, chosen by its ending (:data:`NODE_FILE_SUFFIXES`)."""
    path = Path(path)
    kind = NODE_FILE_SUFFIXES.get(path.suffix.lower())
    if kind is None:
        raise UqbrakeError(f"{path}: unknown node file ending {path.suffix!r}; expected one of "
                           f"{sorted(NODE_FILE_SUFFIXES)} (ABAQUS .inp or NASTRAN bulk data)")
    if kind == "abaqus":
        from oracle.formats.abaqus_inp import read_abaqus_inp
        from oracle.formats.nodes import NodeTable

        t = read_abaqus_inp(path)
        return NodeTable(t.ids, t.xyz, {k.lower(): v for k, v in t.node_sets.items()}, t.element_sets)
    from oracle.formats.nastran_bdf import read_nastran_grids

    return read_nastran_grids(path)


def dof_map_from_files(matrices: Sequence[str | os.PathLike], nodes: str | os.PathLike):
    """The :class:`oracle.dofmap.DofMap` of labelled matrix files and a node file.

    Parameters
    ----------
    matrices : sequence of path
        ABAQUS MATRIX INPUT or single-matrix DMIG files of one model; the map's rows are the sorted
        union of their ``(node, dof)`` labels, the order the matrices oracle reads them in.
    nodes : path
        ABAQUS ``.inp`` or NASTRAN bulk data with the nodes' coordinates and sets.

    Raises
    ------
    UqbrakeError
        A matrix file without DOF labels, an unknown node file, or nodes missing from it (named).
    """
    from oracle.dofmap import DofMapError, from_node_table
    from oracle.labelled_matrices import is_labelled, read_aligned

    paths = [Path(p) for p in matrices]
    for p in paths + [Path(nodes)]:
        if not p.is_file():
            raise UqbrakeError(f"{p}: no such file")
    unlabelled = [str(p) for p in paths if not is_labelled(p)]
    if unlabelled:
        raise UqbrakeError(f"{unlabelled}: no DOF labels; expected ABAQUS MATRIX INPUT or DMIG files (Matrix Market "
                           f"and ABAQUS COORDINATE files need a DOF map written by hand)")
    try:
        _, dofs = read_aligned(paths)
        return from_node_table(dofs, read_node_file(nodes))
    except (DofMapError, ValueError) as exc:
        raise UqbrakeError(str(exc)) from None
