"""NASTRAN Output4 (OP4) matrices in ASCII text, dense (non-sparse) records.

Each matrix is a header line ``NCOL NROW NF NTYPE NAME FORMAT`` (``4I8, A8``, then a Fortran
format such as ``1P,3E23.16``; form NF: 1 square, 2 rectangular, 6 symmetric; type NTYPE: 1 real
single, 2 real double), then one record per column that has non-zero entries:
``ICOL IROW NW`` (``3I8``: 1-based column, first row, number of words; a real double value is two
words, a real single value one), followed by the values of rows ``IROW, IROW + 1, ...``, so many
to a line in the stated width. A record of column ``NCOL + 1`` ends the matrix. Several matrices
may follow one another in a file. Sparse records (``IROW = 0``) and BIGMAT (``NROW < 0``) are
refused with a message saying so; complex types (3, 4) too.

Rows and columns are the matrix's own 1-based numbering (no DOF labels in OP4).

pyNastran (1.4.1, the newest on our package mirror) requires numpy < 2 while this project uses
numpy 2, so this small reader and writer is written for the project instead.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from oracle.formats.errors import FormatError, line_error
from oracle.formats.triangle import is_exactly_symmetric

__all__ = ["is_op4_header", "read_op4", "write_op4"]

_FORMAT = re.compile(r"(\d+)\s*[EDG]\s*(\d+)\.(\d+)", re.IGNORECASE)
_NO_E = re.compile(r"(?<=[0-9.])([+-]\d+)$")
_WORDS = {1: 1, 2: 2}


def _header(text: str):
    """``(ncol, nrow, form, ntype, name, per_line, width)`` or None."""
    try:
        ncol, nrow, form, ntype = (int(text[8 * k: 8 * k + 8]) for k in range(4))
    except ValueError:
        return None
    match = _FORMAT.search(text[40:]) or _FORMAT.search(text[32:])
    if match is None:
        return None
    return ncol, nrow, form, ntype, text[32:40].strip(), int(match.group(1)), int(match.group(2))


def is_op4_header(line: str) -> bool:
    """Whether ``line`` reads as an OP4 text header (four 8-wide integers, a name, a format)."""
    return _header(line.rstrip("\n")) is not None


def _value(text: str, path, line: int) -> float:
    text = text.strip().upper().replace("D", "E")
    if "E" not in text:
        text = _NO_E.sub(r"E\1", text)
    try:
        return float(text)
    except ValueError:
        raise line_error(path, line, f"value {text!r}; expected a real number") from None


def _column(lines, k: int, head, path):
    """``(icol, irow, count, values, next line index)`` of the column record at line ``k``."""
    ncol, nrow, _, ntype, name, per_line, width = head
    try:
        icol, irow, nw = (int(lines[k][8 * m: 8 * m + 8]) for m in range(3))
    except ValueError:
        raise line_error(path, k + 1, f"{name}: column record {lines[k]!r}; expected ICOL IROW NW (3I8)") from None
    k += 1
    count = nw // _WORDS[ntype]
    if icol > ncol:  # the end record and its dummy value(s)
        return icol, irow, count, [], k + -(-count // per_line)
    if irow == 0:
        raise line_error(path, k, f"{name}: sparse records (IROW = 0) are not supported; expected dense")
    if not (1 <= icol <= ncol and 1 <= irow and irow + count - 1 <= nrow):
        raise line_error(path, k, f"{name}: column {icol} rows {irow}..{irow + count - 1}; expected "
                         f"within {nrow} x {ncol}")
    got = []
    while len(got) < count:
        if k >= len(lines):
            raise FormatError(f"{path}: ends inside column {icol} of {name}; expected {count} values")
        text = lines[k]
        got += [_value(text[m: m + width], path, k + 1) for m in range(0, len(text.rstrip()), width)]
        k += 1
    if len(got) != count:
        raise line_error(path, k, f"{name}: column {icol} has {len(got)} values; expected {count}")
    return icol, irow, count, got, k


def read_op4(path: str | os.PathLike) -> dict[str, sp.csr_matrix]:
    """Read every matrix of an ASCII OP4 file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    dict of str to scipy.sparse.csr_matrix, shape (NROW, NCOL)
        In file order, keyed by the header's name.

    Raises
    ------
    FormatError
        Missing file, a header or column record that does not parse, sparse or BIGMAT records,
        complex types, rows outside the matrix, or a file that ends inside a matrix; the message
        names file and line.
    """
    path = Path(path)
    if not path.is_file():
        raise FormatError(f"{path}: not found; expected an ASCII OP4 file")
    with open(path, encoding="utf-8", errors="replace") as handle:
        lines = handle.read().splitlines()
    out, k = {}, 0
    while k < len(lines):
        if not lines[k].strip():
            k += 1
            continue
        head = _header(lines[k])
        if head is None:
            raise line_error(path, k + 1, "not an OP4 header; expected 'NCOL NROW NF NTYPE NAME FORMAT' (4I8, A8, "
                             "format such as 1P,3E23.16)")
        ncol, nrow, form, ntype, name, per_line, width = head
        if nrow < 0:
            raise line_error(path, k + 1, f"{name}: BIGMAT (NROW < 0) records are not supported; "
                             "expected dense records")
        if ntype not in _WORDS:
            raise line_error(path, k + 1, f"{name}: type {ntype}; expected 1 or 2 (real)")
        k += 1
        rows, cols, values = [], [], []
        while True:
            if k >= len(lines):
                raise FormatError(f"{path}: ends inside matrix {name}; expected a column {ncol + 1} record")
            icol, irow, count, got, k = _column(lines, k, head, path)
            if icol > ncol:
                break
            rows.extend(range(irow - 1, irow - 1 + count))
            cols.extend([icol - 1] * count)
            values.extend(got)
        A = sp.csr_matrix((values, (rows, cols)), shape=(nrow, ncol))
        A.eliminate_zeros()
        out[name] = A
    if not out:
        raise FormatError(f"{path}: no OP4 matrix; expected an OP4 text header line")
    return out


def _number(value: float) -> str:
    text = f"{value:23.16E}"
    if len(text) > 23:  # three-digit exponent of a negative number: Fortran drops the E
        text = text.replace("E", "")
    return text


def write_op4(path: str | os.PathLike, matrices) -> Path:
    """Write matrices as ASCII OP4, real double precision, format ``1P,3E23.16`` (exact).

    Parameters
    ----------
    path : str or path-like
    matrices : mapping of str to sparse or array_like, shape (m, n)
        Name (at most 8 characters, no blanks) to matrix; form 6 when it equals its transpose,
        1 when square, 2 otherwise. Each column is written from its first to its last non-zero
        row (zeros in between included); empty columns are skipped.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FormatError
        A bad name or non-finite values.
    """
    path = Path(path)
    parts = []
    for name, A in matrices.items():
        if not name or len(name) > 8 or " " in name:
            raise FormatError(f"{path}: OP4 name {name!r}; expected 1 to 8 characters without blanks")
        A = sp.csc_matrix(A, dtype=float)
        A.eliminate_zeros()
        A.sort_indices()
        if not np.isfinite(A.data).all():
            raise FormatError(f"{path}: OP4 {name} has non-finite values; expected finite values")
        nrow, ncol = A.shape
        form = 6 if nrow == ncol and is_exactly_symmetric(A) else (1 if nrow == ncol else 2)
        parts.append(f"{ncol:8d}{nrow:8d}{form:8d}{2:8d}{name:<8s}1P,3E23.16\n")
        for j in range(ncol):
            rows = A.indices[A.indptr[j]:A.indptr[j + 1]]
            if rows.size == 0:
                continue
            first, last = int(rows[0]), int(rows[-1])
            column = A[first:last + 1, j].toarray().ravel()
            parts.append(f"{j + 1:8d}{first + 1:8d}{2 * column.size:8d}\n")
            for m in range(0, column.size, 3):
                parts.append("".join(_number(v) for v in column[m:m + 3]) + "\n")
        parts.append(f"{ncol + 1:8d}{1:8d}{2:8d}\n{_number(1.0)}\n")
    path.write_text("".join(parts), encoding="ascii")
    return path
