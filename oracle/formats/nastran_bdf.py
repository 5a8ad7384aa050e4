"""NASTRAN bulk data (``.bdf``, ``.dat``, ``.nas``): the grid points and their sets.

Read: ``GRID, ID, CP, X1, X2, X3, CD, ...`` in small-, large- or free-field format
(:mod:`oracle.formats.nastran_cards`); CP blank or 0 is the basic system, any other coordinate
system is refused (transforming it needs its ``CORDi`` cards, which are not read). ``SET1, SID,
G1, G2, ...`` (with ``G1 THRU G2``) becomes the node set named ``str(SID)``; ``SPOINT`` scalar
points, having no coordinates, are listed in the node set ``"SPOINT"``.

pyNastran (1.4.1, the newest on our package mirror) requires numpy < 2 while this project uses
numpy 2, so this small reader and writer is written for the project instead.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from oracle.formats.errors import FormatError, line_error
from oracle.formats.nastran_cards import format_card, format_real, parse_int, parse_real, read_cards
from oracle.formats.nodes import NodeTable

__all__ = ["read_nastran_grids", "write_nastran_grids"]

STYLES = {"free": None, "small": 8, "large": 16}


def _ids_with_thru(fields, path, line) -> list[int]:
    out, k = [], 0
    fields = [f for f in fields if f]
    while k < len(fields):
        if k + 2 < len(fields) and fields[k + 1].upper() == "THRU":
            lo, hi = parse_int(fields[k], path, line, "id"), parse_int(fields[k + 2], path, line, "id")
            if hi < lo:
                raise line_error(path, line, f"{lo} THRU {hi}; expected the second id >= the first")
            out.extend(range(lo, hi + 1))
            k += 3
        else:
            out.append(parse_int(fields[k], path, line, "id"))
            k += 1
    return out


def read_nastran_grids(path: str | os.PathLike) -> NodeTable:
    """Read the GRID points (and SET1, SPOINT sets) of a bulk data file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    NodeTable
        Grid ids in file order, coordinates in the basic system and the file's length unit;
        ``element_sets`` empty.

    Raises
    ------
    FormatError
        Missing file, a field that is not a number, a CP other than 0, duplicate grid ids, or no
        GRID card; the message names file and line.
    """
    path = Path(path)
    if not path.is_file():
        raise FormatError(f"{path}: not found; expected a NASTRAN bulk data file")
    ids, xyz, sets = [], [], {}
    for card in read_cards(path, {"GRID", "SET1", "SPOINT"}):
        f = list(card.fields) + [""] * 8
        if card.name == "GRID":
            ids.append(parse_int(f[0], path, card.line, "GRID id"))
            cp = parse_int(f[1] or "0", path, card.line, "GRID CP")
            if cp != 0:
                raise line_error(path, card.line, f"GRID {ids[-1]} in coordinate system CP={cp}; expected 0 or "
                                 "blank (basic): transform the grids to the basic system first")
            xyz.append([parse_real(f[k], path, card.line, f"GRID X{k - 1}") for k in (2, 3, 4)])
        elif card.name == "SET1":
            sid = str(parse_int(f[0], path, card.line, "SET1 SID"))
            sets.setdefault(sid, []).extend(_ids_with_thru(card.fields[1:], path, card.line))
        else:
            sets.setdefault("SPOINT", []).extend(_ids_with_thru(card.fields, path, card.line))
    if not ids:
        raise FormatError(f"{path}: no GRID card; expected 'GRID, ID, CP, X1, X2, X3'")
    ids = np.array(ids, dtype=np.int64)
    unique, counts = np.unique(ids, return_counts=True)
    if (counts > 1).any():
        raise FormatError(f"{path}: GRID {unique[counts > 1][0]} defined {counts.max()} times; expected unique ids")
    return NodeTable(ids, np.array(xyz, dtype=float),
                     {k: np.unique(np.array(v, dtype=np.int64)) for k, v in sets.items()}, {})


def write_nastran_grids(path: str | os.PathLike, nodes: NodeTable, node_sets=None, *, style: str = "free") -> Path:
    """Write GRID cards (CP and CD blank) and SET1 cards for integer-named node sets.

    Parameters
    ----------
    path : str or path-like
    nodes : NodeTable
    node_sets : mapping of str to array_like of int, optional
        Sets to write as SET1 (names must be positive integers, NASTRAN's set ids); default
        ``nodes.node_sets`` except ``"SPOINT"``.
    style : {"free", "small", "large"}
        Free field writes exact coordinates; small and large field as many digits as fit.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FormatError
        Unknown style or a set name that is not a positive integer.
    """
    path = Path(path)
    if style not in STYLES:
        raise FormatError(f"{path}: style {style!r}; expected one of {', '.join(STYLES)}")
    width = STYLES[style]
    out = []
    for i, row in zip(nodes.ids.tolist(), nodes.xyz.tolist(), strict=True):
        out.append(format_card("GRID", [str(i), ""] + [format_real(v, width) for v in row], style))
    sets = node_sets if node_sets is not None else {k: v for k, v in nodes.node_sets.items() if k != "SPOINT"}
    for name, members in sets.items():
        if not str(name).isdigit() or int(name) < 1:
            raise FormatError(f"{path}: node set name {name!r}; expected a positive integer SET1 id")
        out.append(format_card("SET1", [str(int(name))] + [str(int(m)) for m in members], style))
    path.write_text("".join(out), encoding="ascii")
    return path
