"""NASTRAN ``DMIG`` bulk data: direct matrix input at grid and scalar points.

A header card ``DMIG, NAME, 0, IFO, TIN, TOUT, POLAR, , NCOL`` (form IFO: 1 square, 6 symmetric;
type TIN: 1 real single, 2 real double) is followed by one card per column
``DMIG, NAME, GJ, CJ, , G1, C1, A1, B1, G2, C2, A2, B2, ...`` (entries in groups of four fields,
B blank for real matrices), in small-field, large-field (``DMIG*``) or free-field format
(:mod:`oracle.formats.nastran_cards`). Square (1) and symmetric (6) real matrices are read;
a symmetric matrix given as one triangle is mirrored. Rectangular forms (2, 9) and complex types
(3, 4) are refused.

**DOF order.** Rows and columns follow the ``(grid, component)`` pairs of the matrix, sorted
ascending by grid, then component (0 for a scalar point); see :mod:`oracle.formats.dofs`.

pyNastran (1.4.1, the newest on our package mirror) requires numpy < 2 while this project uses
numpy 2, so this small reader and writer is written for the project instead.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from oracle.formats.dofs import locate, union
from oracle.formats.errors import FormatError, line_error
from oracle.formats.nastran_cards import format_card, format_real, parse_int, parse_real, read_cards
from oracle.formats.triangle import complete, is_exactly_symmetric, one_triangle

__all__ = ["DmigMatrix", "read_dmig", "write_dmig"]

STYLES = {"free": None, "small": 8, "large": 16}
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,7}$")


@dataclass(frozen=True)
class DmigMatrix:
    """One DMIG matrix.

    Attributes
    ----------
    name : str
    matrix : scipy.sparse.csr_matrix of float, shape (n, n)
    dofs : numpy.ndarray of int64, shape (n, 2)
        ``(grid, component)`` of each row and column, ascending by grid then component.
    form : int
        1 (square) or 6 (symmetric).
    symmetric_triangle : bool
        A triangle was given and mirrored.
    """

    name: str
    matrix: sp.csr_matrix
    dofs: np.ndarray
    form: int
    symmetric_triangle: bool


def read_dmig(path: str | os.PathLike) -> dict[str, DmigMatrix]:
    """Read every DMIG matrix of a bulk data file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    dict of str to DmigMatrix
        In the order of the header cards.

    Raises
    ------
    FormatError
        Missing file, no DMIG header, a column card before its header, a form other than 1 or 6,
        a complex type, a field that is not a number, or an entry given twice; the message names
        file and line.
    """
    path = Path(path)
    if not path.is_file():
        raise FormatError(f"{path}: not found; expected a NASTRAN bulk data file with DMIG cards")
    headers, columns = {}, {}
    for card in read_cards(path, {"DMIG"}):
        f = list(card.fields) + [""] * 8
        name = f[0].upper()
        if f[1] in ("0", ""):
            form = parse_int(f[2], path, card.line, "DMIG form IFO")
            kind = parse_int(f[3], path, card.line, "DMIG type TIN")
            if form not in (1, 6):
                raise line_error(path, card.line, f"DMIG {name} form {form}; expected 1 (square) or 6 (symmetric)")
            if kind not in (1, 2):
                raise line_error(path, card.line, f"DMIG {name} type {kind} (complex); expected 1 or 2 (real)")
            headers[name] = (form, card.line)
            columns[name] = []
            continue
        if name not in headers:
            raise line_error(path, card.line, f"DMIG {name} column card before its header card; "
                             "expected the header (field 3 = 0) first")
        gj = parse_int(f[1], path, card.line, "column grid GJ")
        cj = parse_int(f[2] or "0", path, card.line, "column component CJ")
        entries = list(card.fields[4:])
        entries += [""] * (-len(entries) % 4)
        for k in range(0, len(entries), 4):
            g, c, a, _ = entries[k:k + 4]
            if g == "" and a == "":
                continue
            columns[name].append((parse_int(g, path, card.line, "row grid G"),
                                  parse_int(c or "0", path, card.line, "row component C"), gj, cj,
                                  parse_real(a, path, card.line, "value A")))
    if not headers:
        raise FormatError(f"{path}: no DMIG header card; expected 'DMIG, NAME, 0, IFO, TIN, ...'")
    out = {}
    for name, (form, line) in headers.items():
        data = np.array(columns[name], dtype=float).reshape(-1, 5)
        if not len(data):
            raise line_error(path, line, f"DMIG {name} has no column cards; expected at least one entry")
        rows, cols = data[:, :2].astype(np.int64), data[:, 2:4].astype(np.int64)
        dofs = union(rows, cols)
        try:
            done = complete(locate(rows, dofs), locate(cols, dofs), data[:, 4], len(dofs), form == 6)
        except ValueError as exc:
            raise line_error(path, line, f"DMIG {name}: {exc}") from None
        out[name] = DmigMatrix(name, done.matrix, dofs, form, done.mirrored)
    return out


def write_dmig(path: str | os.PathLike, matrices, dofs, *, style: str = "free") -> Path:
    """Write matrices of one DOF list as DMIG bulk data.

    Parameters
    ----------
    path : str or path-like
    matrices : mapping of str to sparse or array_like, each shape (n, n)
        Name (a letter then up to 7 letters, digits or ``_``) to matrix. A matrix that equals its
        transpose exactly is written as form 6, its lower triangle only (rows >= column in each
        column card); any other as form 1, every stored entry.
    dofs : array_like of int, shape (n, 2)
        ``(grid, component)`` of each row and column.
    style : {"free", "small", "large"}
        Free field writes the shortest exact repr of each value (read back bit for bit); small
        field (8 characters) keeps about 5 significant digits and large field (16) about 12.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FormatError
        Unknown style, bad name, mis-shaped ``dofs`` or matrix, non-finite values.
    """
    path = Path(path)
    if style not in STYLES:
        raise FormatError(f"{path}: style {style!r}; expected one of {', '.join(STYLES)}")
    width = STYLES[style]
    dofs = np.asarray(dofs, dtype=np.int64)
    parts = []
    for name, A in matrices.items():
        if not _NAME.match(name):
            raise FormatError(f"{path}: DMIG name {name!r}; expected a letter then up to 7 letters, digits or _")
        A = sp.csr_matrix(A, dtype=float)
        if A.shape != (len(dofs), len(dofs)) or dofs.shape != (len(dofs), 2):
            raise FormatError(f"{path}: DMIG {name} of shape {A.shape} with dofs {dofs.shape}; "
                              "expected (n, n) and (n, 2)")
        if not np.isfinite(A.data).all():
            raise FormatError(f"{path}: DMIG {name} has non-finite values; expected finite values")
        symmetric = is_exactly_symmetric(A)
        C = (one_triangle(A, lower=True) if symmetric else sp.coo_matrix(A)).tocsc()
        C.sort_indices()
        parts.append(format_card("DMIG", [name.upper(), "0", "6" if symmetric else "1", "2", "2", "", "",
                                          str(len(dofs))], style))
        for j in range(C.shape[1]):
            lo, hi = C.indptr[j], C.indptr[j + 1]
            if lo == hi:
                continue
            fields = [name.upper(), str(dofs[j, 0]), str(dofs[j, 1]), ""]
            for i, v in zip(C.indices[lo:hi], C.data[lo:hi], strict=True):
                fields += [str(dofs[i, 0]), str(dofs[i, 1]), format_real(v, width), ""]
            parts.append(format_card("DMIG", fields, style))
    path.write_text("".join(parts), encoding="ascii")
    return path
