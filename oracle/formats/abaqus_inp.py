"""ABAQUS input files (``.inp``): nodes, elements' set membership, node and element sets.

Read: ``*NODE`` (``id, x, y[, z]``; an ``NSET=`` parameter adds the nodes to that set),
``*ELEMENT, TYPE=..., ELSET=...`` (the element ids go into the set; connectivity lines continued
by a trailing comma), ``*NSET, NSET=name`` and ``*ELSET, ELSET=name`` (ids or names of earlier
sets, or ``GENERATE``: ``start, stop, step``), ``*INCLUDE, INPUT=file`` (relative to the
including file). Other keywords and their data lines are skipped; ``**`` lines are comments;
keywords and set names are case-insensitive (set names are returned upper case). An assembly of
several ``*PART`` s or ``*INSTANCE`` s with their own numbering is not flattened: duplicate node
ids are refused.

meshio (installed) reads ``.inp`` files but renumbers nodes to 0-based point indices and drops the
original labels (checked with meshio 5.3.5: point sets come back as indices). The matrix files'
DOFs carry the ABAQUS labels, so this module reads the node table itself and keeps them.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from oracle.formats.errors import FormatError, line_error
from oracle.formats.nodes import NodeTable

__all__ = ["read_abaqus_inp", "write_abaqus_inp"]


def _keyword(text: str) -> tuple[str, dict]:
    parts = [p.strip() for p in text[1:].split(",")]
    params = {}
    for p in parts[1:]:
        if p:
            key, _, value = p.partition("=")
            params[key.strip().upper()] = value.strip()
    return parts[0].upper(), params


def _lines(path: Path, depth: int = 0):
    """``(path, line number, text)`` of the non-comment lines, ``*INCLUDE`` expanded."""
    if depth > 10:
        raise FormatError(f"{path}: *INCLUDE nested deeper than 10; expected no include cycle")
    if not path.is_file():
        raise FormatError(f"{path}: not found; expected an ABAQUS .inp file")
    with open(path, encoding="utf-8", errors="replace") as handle:
        for number, line in enumerate(handle, 1):
            text = line.strip()
            if not text or text.startswith("**"):
                continue
            if text.startswith("*") and _keyword(text)[0] == "INCLUDE":
                name = _keyword(text)[1].get("INPUT", "").strip('"')
                if not name:
                    raise line_error(path, number, "*INCLUDE without INPUT=; expected INPUT=file")
                yield from _lines(path.parent / name, depth + 1)
                continue
            yield path, number, text


def _ids(fields, sets, where, generate: bool) -> list[int]:
    path, number = where
    if generate:
        if len(fields) not in (2, 3):
            raise line_error(path, number, f"GENERATE line with {len(fields)} fields; expected start, stop[, step]")
        try:
            start, stop, step = (int(f) for f in (fields + ["1"])[:3])
        except ValueError:
            raise line_error(path, number, f"GENERATE line {fields}; expected integers") from None
        if step < 1 or stop < start:
            raise line_error(path, number, f"GENERATE {start}, {stop}, {step}; expected stop >= start and step >= 1")
        return list(range(start, stop + 1, step))
    out = []
    for f in fields:
        try:
            out.append(int(f))
        except ValueError:
            if f.upper() not in sets:
                raise line_error(path, number, f"{f!r} is neither an id nor a set defined before") from None
            out.extend(sets[f.upper()])
    return out


def read_abaqus_inp(path: str | os.PathLike) -> NodeTable:
    """Read the nodes and sets of an ABAQUS ``.inp`` file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    NodeTable
        Node ids as labelled in the file.

    Raises
    ------
    FormatError
        Missing file, a node line that is not ``id, x, y[, z]``, a duplicate node id, a set member
        that is neither an id nor an earlier set, a bad GENERATE line, or no nodes; the message
        names file and line.
    """
    path = Path(path)
    ids, xyz, nsets, esets = [], [], {}, {}
    block, params, continued = None, {}, False
    for where_path, number, text in _lines(path):
        if text.startswith("*"):
            block, params = _keyword(text)
            continued = False
            for key in ("NSET", "ELSET"):
                if key in params:
                    (nsets if (key == "NSET") else esets).setdefault(params[key].upper(), [])
            continue
        fields = [f.strip() for f in text.split(",")]
        ended_with_comma = fields[-1] == ""
        fields = [f for f in fields if f]
        where = (where_path, number)
        if block == "NODE":
            if len(fields) not in (3, 4):
                raise line_error(where_path, number, f"node line with {len(fields)} fields; expected id, x, y[, z]")
            try:
                ids.append(int(fields[0]))
                xyz.append([float(f) for f in fields[1:]] + [0.0] * (4 - len(fields)))
            except ValueError:
                raise line_error(where_path, number,
                                 f"node line {text!r}; expected an integer id and real coordinates") from None
            if "NSET" in params:
                nsets[params["NSET"].upper()].append(ids[-1])
        elif block == "ELEMENT":
            if not continued and "ELSET" in params:
                esets[params["ELSET"].upper()].append(_ids(fields[:1], {}, where, False)[0])
            continued = ended_with_comma
        elif block == "NSET" and "NSET" in params:
            nsets[params["NSET"].upper()].extend(_ids(fields, nsets, where, "GENERATE" in params))
        elif block == "ELSET" and "ELSET" in params:
            esets[params["ELSET"].upper()].extend(_ids(fields, esets, where, "GENERATE" in params))
    if not ids:
        raise FormatError(f"{path}: no *NODE data; expected node lines 'id, x, y[, z]'")
    ids = np.array(ids, dtype=np.int64)
    unique, counts = np.unique(ids, return_counts=True)
    if (counts > 1).any():
        raise FormatError(f"{path}: node id {unique[counts > 1][0]} defined {counts.max()} times; expected unique "
                          "ids (assemblies of parts with their own numbering are not flattened)")
    return NodeTable(ids, np.array(xyz, dtype=float),
                     {k: np.unique(np.array(v, dtype=np.int64)) for k, v in nsets.items()},
                     {k: np.unique(np.array(v, dtype=np.int64)) for k, v in esets.items()})


def _id_lines(ids) -> str:
    ids = [str(int(i)) for i in ids]
    return "".join(", ".join(ids[k:k + 16]) + "\n" for k in range(0, len(ids), 16))


def write_abaqus_inp(path: str | os.PathLike, nodes: NodeTable, node_sets=None, elements=None) -> Path:
    """Write nodes, optional elements and sets as an ABAQUS ``.inp`` file (coordinates exact).

    Parameters
    ----------
    path : str or path-like
    nodes : NodeTable
        Its ``node_sets`` and ``element_sets`` are written too.
    node_sets : mapping of str to array_like of int, optional
        More node sets (a name here replaces one of ``nodes``).
    elements : mapping of str to (str, array_like (m,), array_like (m, k)), optional
        Element set name to ``(ABAQUS element type, element ids, node ids per element)``.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    out = ["*HEADING\nwritten by oracle.formats.abaqus_inp\n*NODE\n"]
    out += [f"{i}, {x!r}, {y!r}, {z!r}\n"
            for i, (x, y, z) in zip(nodes.ids.tolist(), nodes.xyz.tolist(), strict=True)]
    for name, (kind, ids, conn) in (elements or {}).items():
        out.append(f"*ELEMENT, TYPE={kind}, ELSET={name}\n")
        for i, row in zip(np.asarray(ids).tolist(), np.asarray(conn).tolist(), strict=True):
            items = [str(i)] + [str(n) for n in row]
            out.append(",\n".join(", ".join(items[k:k + 16]) for k in range(0, len(items), 16)) + "\n")
    sets = dict(nodes.node_sets)
    sets.update(node_sets or {})
    for name, ids in sets.items():
        out.append(f"*NSET, NSET={name}\n" + _id_lines(ids))
    written = set(elements or {})
    for name, ids in nodes.element_sets.items():
        if name not in written:
            out.append(f"*ELSET, ELSET={name}\n" + _id_lines(ids))
    path.write_text("".join(out), encoding="ascii")
    return path
