"""Reading and writing user-supplied system matrices (exports from ABAQUS, NASTRAN, MATLAB, ...).

Accepted formats, chosen by the file name's ending (case-insensitive):

* ``.mtx`` / ``.mtx.gz`` — Matrix Market, coordinate (sparse) or array (dense), field ``real`` or
  ``integer``;
* ``.npz`` — a :func:`scipy.sparse.save_npz` archive;
* ``.mat`` — a MATLAB file (v4 to v7.2, as :func:`scipy.io.loadmat` reads them) holding exactly one
  matrix variable, sparse or dense 2-D numeric (1 x 1 scalars beside it are ignored).

Every matrix is returned as a real, square, finite :class:`scipy.sparse.csr_matrix`; anything else is
a :class:`MatrixInputError` (a :class:`ValueError`) naming the file and what was expected.

Sums of scaled matrices, such as the speed-dependent damping of a brake,
:math:`C = D_1 + D_R\\,W_\\mathrm{ref}/W + D_G\\,W/W_\\mathrm{ref}`, are written as terms
``FILE[:SCALE]`` (:func:`parse_term`) and assembled by :func:`sum_terms`.
"""

from __future__ import annotations

import ast
import gzip
import math
import operator
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

import numpy as np
import scipy.io as sio
import scipy.sparse as sp

__all__ = [
    "MatrixInputError",
    "MatrixTerm",
    "SUFFIXES",
    "read_matrix",
    "write_matrix",
    "parse_scale",
    "parse_term",
    "sum_terms",
]

#: File endings :func:`read_matrix` understands, in the order error messages list them.
SUFFIXES = (".mtx", ".mtx.gz", ".npz", ".mat")


class MatrixInputError(ValueError):
    """A matrix file or term that cannot be used: missing, unknown format, not square, not finite, ..."""


# --------------------------------------------------------------------------------------------
# reading and writing
# --------------------------------------------------------------------------------------------
def _suffix(path: Path) -> str | None:
    name = path.name.lower()
    for suffix in sorted(SUFFIXES, key=len, reverse=True):
        if name.endswith(suffix):
            return suffix
    return None


def _expected_formats() -> str:
    return ", ".join(SUFFIXES[:-1]) + " or " + SUFFIXES[-1]


def _mm_call(function, path: Path):
    """``function(path)`` of scipy.io's Matrix Market readers, gunzipping ``.gz`` whatever its case
    (scipy only checks a lower-case ``.gz``; passing it a plain file object aborts the process in
    scipy 1.17's mminfo, so plain files are passed by name)."""
    if path.name.lower().endswith(".gz"):
        with gzip.open(path, "rb") as handle:
            return function(handle)
    return function(str(path))


def _read_mtx(path: Path):
    try:
        info = _mm_call(sio.mminfo, path)
    except (ValueError, OSError, EOFError) as exc:
        raise MatrixInputError(f"{path}: not a readable Matrix Market file ({exc})") from exc
    field = info[4]
    if field == "complex":
        raise MatrixInputError(f"{path}: complex Matrix Market field; expected a real matrix")
    if field not in ("real", "integer"):
        raise MatrixInputError(
            f"{path}: Matrix Market field {field!r} holds no usable values; expected 'real' or 'integer'"
        )
    try:
        return _mm_call(sio.mmread, path)
    except (ValueError, OSError, EOFError) as exc:
        raise MatrixInputError(f"{path}: not a readable Matrix Market file ({exc})") from exc


def _read_npz(path: Path):
    try:
        return sp.load_npz(path)
    except (ValueError, KeyError, OSError) as exc:
        raise MatrixInputError(
            f"{path}: not a scipy.sparse.save_npz archive ({exc.__class__.__name__}: {exc}); "
            "expected a file written by scipy.sparse.save_npz"
        ) from exc


def _is_matrix_variable(value) -> bool:
    if sp.issparse(value):
        return True
    return (
        isinstance(value, np.ndarray)
        and value.ndim == 2
        and (np.issubdtype(value.dtype, np.number) or value.dtype == bool)
    )


def _read_mat(path: Path):
    try:
        contents = sio.loadmat(str(path))
    except NotImplementedError as exc:  # scipy's message for MATLAB v7.3 (HDF5) files
        raise MatrixInputError(
            f"{path}: MATLAB v7.3 (HDF5) files are not supported; save with `save(..., '-v7')`"
        ) from exc
    except (ValueError, TypeError, OSError, sio.matlab.MatReadError) as exc:
        raise MatrixInputError(f"{path}: not a readable MATLAB .mat file ({exc})") from exc
    variables = {k: v for k, v in contents.items() if not k.startswith("__")}
    matrices = {k: v for k, v in variables.items() if _is_matrix_variable(v)}
    if len(matrices) > 1:  # scalars saved beside the matrix (e.g. a speed W) are not matrices
        matrices = {k: v for k, v in matrices.items() if v.shape != (1, 1)}
    if len(matrices) != 1:
        found = ", ".join(
            f"{k} {getattr(v, 'shape', '')} {'sparse' if sp.issparse(v) else type(v).__name__}".strip()
            for k, v in variables.items()
        )
        raise MatrixInputError(
            f"{path}: expected exactly one matrix variable, found {len(matrices)} "
            f"(variables: {found or 'none'})"
        )
    return next(iter(matrices.values()))


def _validated(A, source: str) -> sp.csr_matrix:
    """``A`` as a real, square, finite CSR matrix of floats, or a MatrixInputError naming ``source``."""
    if not sp.issparse(A):
        A = np.asarray(A)
        if A.ndim != 2:
            raise MatrixInputError(f"{source}: expected a 2-D matrix, got an array of shape {A.shape}")
    if np.iscomplexobj(A):
        raise MatrixInputError(f"{source}: complex entries (dtype {A.dtype}); expected a real matrix")
    if not (np.issubdtype(A.dtype, np.number) or A.dtype == bool):
        raise MatrixInputError(f"{source}: non-numeric entries (dtype {A.dtype}); expected a real matrix")
    if A.shape[0] != A.shape[1]:
        raise MatrixInputError(f"{source}: shape {A.shape[0]} x {A.shape[1]}; expected a square matrix")
    if A.shape[0] == 0:
        raise MatrixInputError(f"{source}: empty matrix (0 x 0); expected at least one DOF")
    A = sp.csr_matrix(A, dtype=float)
    bad = ~np.isfinite(A.data)
    if bad.any():
        rows = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))
        i, j = int(rows[bad][0]), int(A.indices[bad][0])
        raise MatrixInputError(
            f"{source}: {int(bad.sum())} NaN or infinite entries (first at row {i}, column {j}, "
            f"0-based); expected finite values"
        )
    A.sum_duplicates()
    return A


_READERS = {".mtx": _read_mtx, ".mtx.gz": _read_mtx, ".npz": _read_npz, ".mat": _read_mat}


def read_matrix(path: str | os.PathLike) -> sp.csr_matrix:
    """Read one square system matrix from a file.

    Parameters
    ----------
    path : str or path-like
        ``.mtx``, ``.mtx.gz`` (Matrix Market), ``.npz`` (:func:`scipy.sparse.save_npz`) or ``.mat``
        (MATLAB, exactly one matrix variable; ``__header__`` and friends are ignored).

    Returns
    -------
    scipy.sparse.csr_matrix of float, shape (n, n)
        Duplicate entries summed; explicit zeros kept as stored.

    Raises
    ------
    MatrixInputError
        Missing file, unknown ending, unreadable content, not exactly one matrix in a ``.mat``,
        non-square, empty, complex, non-numeric, or NaN/Inf entries. The message starts with the
        file name and says what was expected.
    """
    path = Path(path)
    if not path.is_file():
        what = "is a directory" if path.is_dir() else "not found"
        hint = ""
        if ":" in path.name:
            hint = (" (a scale after ':' must be a number or an expression of pi, + - * / ** and "
                    "parentheses)")
        raise MatrixInputError(f"{path}: {what}; expected an existing matrix file{hint}")
    suffix = _suffix(path)
    if suffix is None:
        raise MatrixInputError(
            f"{path}: unknown matrix format {''.join(path.suffixes) or '(no extension)'!r}; "
            f"expected {_expected_formats()}"
        )
    return _validated(_READERS[suffix](path), str(path))


def write_matrix(path: str | os.PathLike, A) -> Path:
    """Write a square real matrix so that :func:`read_matrix` reads it back bit for bit.

    Parameters
    ----------
    path : str or path-like
        ``.mtx``, ``.mtx.gz``, ``.npz`` or ``.mat`` (the variable is named after the file stem,
        made a valid MATLAB identifier).
    A : array_like or sparse, shape (n, n)
        Real, finite matrix.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    path = Path(path)
    suffix = _suffix(path)
    if suffix is None:
        raise MatrixInputError(
            f"{path}: unknown matrix format {''.join(path.suffixes) or '(no extension)'!r}; "
            f"expected {_expected_formats()}"
        )
    A = _validated(A, str(path))
    if suffix == ".mtx":
        sio.mmwrite(str(path), A.tocoo(), precision=17)
    elif suffix == ".mtx.gz":
        with gzip.open(path, "wb") as handle:
            sio.mmwrite(handle, A.tocoo(), precision=17)
    elif suffix == ".npz":
        sp.save_npz(path, A, compressed=True)
    else:
        name = re.sub(r"\W", "_", path.name[: -len(suffix)]) or "A"
        if not name[0].isalpha():
            name = "A_" + name
        sio.savemat(str(path), {name[:63]: A.tocsc()}, do_compression=True)
    return path


# --------------------------------------------------------------------------------------------
# scaled terms FILE[:SCALE]
# --------------------------------------------------------------------------------------------
_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg}
_NAMES = {"pi": math.pi}
_MAX_SCALE_CHARS = 200


def _evaluate(node) -> float:
    if isinstance(node, ast.Expression):
        return _evaluate(node.body)
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return float(node.value)  # floats only: 10**10**10 overflows at once instead of hanging
    if isinstance(node, ast.Name) and node.id in _NAMES:
        return _NAMES[node.id]
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        return _BINARY[type(node.op)](_evaluate(node.left), _evaluate(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        return _UNARY[type(node.op)](_evaluate(node.operand))
    raise ValueError(f"{ast.unparse(node)[:40]!r} is not allowed")


def parse_scale(text: str) -> float:
    """Value of a scale expression: a number, ``pi``, ``+ - * / **`` and parentheses.

    Evaluated by walking the :mod:`ast` tree (no :func:`eval`); all arithmetic is in floats.

    Examples
    --------
    >>> parse_scale("2")
    2.0
    >>> round(parse_scale("(2*pi)**2"), 6)
    39.478418
    >>> round(parse_scale("1/(2*pi)"), 9)
    0.159154943

    Raises
    ------
    ValueError
        Anything else (names other than ``pi``, calls, attributes, ...), division by zero,
        overflow, or a non-finite result.
    """
    text = text.strip()
    if not text:
        raise ValueError("empty scale")
    if len(text) > _MAX_SCALE_CHARS:
        raise ValueError(f"scale expression longer than {_MAX_SCALE_CHARS} characters")
    try:
        value = _evaluate(ast.parse(text, mode="eval"))
    except SyntaxError as exc:
        raise ValueError(f"scale {text!r} is not an arithmetic expression") from exc
    except (ZeroDivisionError, OverflowError) as exc:
        raise ValueError(f"scale {text!r} cannot be evaluated ({exc})") from exc
    except (ValueError, RecursionError, MemoryError) as exc:
        raise ValueError(
            f"scale {text!r} may only use numbers, pi, + - * / ** and parentheses ({exc})"
        ) from exc
    if isinstance(value, complex) or not math.isfinite(value):
        raise ValueError(f"scale {text!r} evaluates to {value!r}; expected a finite real number")
    return float(value)


@dataclass(frozen=True)
class MatrixTerm:
    """One term ``scale * matrix(path)`` of a sum of matrices.

    Parameters
    ----------
    path : pathlib.Path
        Matrix file (see :func:`read_matrix`).
    scale : float [-]
        Factor applied to the matrix.
    text : str
        The term as the user wrote it (for messages and provenance); defaults to ``str(path)``.
    """

    path: Path
    scale: float = 1.0
    text: str = ""

    def __post_init__(self):
        object.__setattr__(self, "path", Path(self.path))
        scale = float(self.scale)
        if not math.isfinite(scale):
            raise MatrixInputError(f"{self.path}: scale {self.scale!r} is not a finite number")
        object.__setattr__(self, "scale", scale)
        if not self.text:
            object.__setattr__(self, "text", str(self.path))


def parse_term(text: str | os.PathLike | MatrixTerm | tuple) -> MatrixTerm:
    """Split a command-line term ``FILE[:SCALE]`` into a :class:`MatrixTerm`.

    A :class:`MatrixTerm` is returned as is, a path-like object gets scale 1 and a tuple
    ``(path, scale)`` is taken literally; only strings are split.

    The split is at the *last* colon, and only when what follows is a valid scale expression
    (:func:`parse_scale`), so paths that contain colons still work. Example terms for the TUB brake
    at :math:`W = 2\\pi`: ``BWLL00.mat:(2*pi)**2``, ``BDIWLL00.mat:1/(2*pi)``, ``BYLL00.mat:2*pi``.

    Raises
    ------
    MatrixInputError
        When the text before the last colon is an existing file but the text after it is not a
        valid scale (so a mistyped scale is reported as such, not as a missing file).
    """
    if isinstance(text, MatrixTerm):
        return text
    if isinstance(text, tuple):
        path, scale = text
        return MatrixTerm(Path(path), scale)
    if isinstance(text, os.PathLike):
        return MatrixTerm(Path(text), 1.0, os.fspath(text))
    text = str(text)
    head, colon, tail = text.rpartition(":")
    if colon and head:
        try:
            return MatrixTerm(Path(head), parse_scale(tail), text)
        except ValueError as exc:
            if Path(head).is_file() and not Path(text).exists():
                raise MatrixInputError(
                    f"{text}: bad scale after ':' ({exc}); expected FILE[:SCALE] with SCALE a number "
                    "or an expression of pi, + - * / ** and parentheses, e.g. FILE:(2*pi)**2"
                ) from exc
    return MatrixTerm(Path(text), 1.0, text)


def sum_terms(
    terms: Iterable[MatrixTerm | str | os.PathLike | tuple],
    *,
    read: Callable[[Path], sp.csr_matrix] = read_matrix,
) -> sp.csr_matrix:
    """Assemble :math:`\\sum_j s_j A_j` from matrix files.

    Parameters
    ----------
    terms : iterable of MatrixTerm, str ``FILE[:SCALE]``, path-like or ``(path, scale)``
        At least one term. The same file may appear more than once.
    read : callable, optional
        ``read(path) -> csr_matrix``; default :func:`read_matrix`. Pass a caching or timing reader
        to read each file once.

    Returns
    -------
    scipy.sparse.csr_matrix of float, shape (n, n)

    Raises
    ------
    MatrixInputError
        No terms, or a term whose shape differs from the first one (both files and shapes named),
        or any reading error of :func:`read_matrix`.
    """
    terms = [parse_term(t) for t in terms]
    if not terms:
        raise MatrixInputError("no matrix terms to sum; expected at least one FILE[:SCALE]")
    total = None
    first = terms[0]
    for term in terms:
        A = read(term.path)
        if total is None:
            total = term.scale * A
            continue
        if A.shape != total.shape:
            raise MatrixInputError(
                f"{term.path}: shape {A.shape[0]} x {A.shape[1]} does not match {first.path} "
                f"({total.shape[0]} x {total.shape[1]}); all terms of a sum must have the same size"
            )
        total = total + term.scale * A
    return sp.csr_matrix(total)
