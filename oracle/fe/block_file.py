r"""A tall float64 array on disk in row blocks, read and written by explicit positioned I/O.

The out-of-core static basis (:mod:`oracle.fe.static_ooc`) passes over tall arrays (``n`` rows,
a few thousand columns, ``n`` up to ~500k) two ways: *column chunks* (a sparse solve or product
fills ``n x c``) and *row blocks* (a Gram accumulates ``b x N`` rows). A memory map stored one
column per row serves the first and makes the second read ``N`` short runs per block; on the fine
mesh, with maps larger than the page cache, the kernel's read-around on each page fault pulled in
70x the data it used (2.76 TB read for 40 GB of maps, ``benchmarks/results/oracle_speed_static_fine_logs``).

Here the file is block-major: row block ``k`` (rows ``k b .. (k+1) b - 1``) is one contiguous
region, stored column by column inside (``N x b_k``, C order). A row block is then one read of
``N b_k`` values, and a column chunk ``j0:j1`` of a block is one contiguous run of ``(j1 - j0)
b_k`` values, so both passes read and write long runs. Reads and writes go through ``os.preadv``
and ``os.pwrite`` into arrays the caller owns (no memory map): the page cache stays the kernel's
and the process's resident memory holds only the arrays in use. The file is unlinked as soon as
it is open; its space is freed when the object is closed or collected.
"""

from __future__ import annotations

import os
import tempfile
import weakref

import numpy as np

__all__ = ["BlockFile"]

_ITEM = 8  # float64


def _write_all(fd: int, buf: np.ndarray, offset: int) -> None:
    view = memoryview(np.ascontiguousarray(buf)).cast("B")
    done = 0
    while done < view.nbytes:
        done += os.pwrite(fd, view[done:], offset + done)


def _read_all(fd: int, out: np.ndarray, offset: int) -> None:
    view = memoryview(out).cast("B")
    done = 0
    while done < view.nbytes:
        got = os.preadv(fd, [view[done:]], offset + done)
        if got <= 0:
            raise OSError(f"short read of a block file: {done} of {view.nbytes} bytes at offset {offset}")
        done += got


class BlockFile:
    """An ``(n, ncol)`` float64 array in a temporary block-major file (module docstring).

    Parameters
    ----------
    n, ncol : int
        Rows and columns.
    row_block : int
        Rows per block (the last block may be shorter).
    directory : str, optional
        Where the (immediately unlinked) file is created; default the system temp dir.
    """

    def __init__(self, n: int, ncol: int, row_block: int, directory: str | None = None):
        if n < 1 or ncol < 1 or row_block < 1:
            raise ValueError(f"block file shape: need n, ncol, row_block >= 1, got {n}, {ncol}, {row_block}")
        self.n, self.ncol, self.row_block = int(n), int(ncol), int(row_block)
        fd, path = tempfile.mkstemp(prefix="uqbrake-block-", suffix=".f64", dir=directory)
        os.unlink(path)
        os.ftruncate(fd, self.n * self.ncol * _ITEM)
        self._fd = fd
        self._close = weakref.finalize(self, os.close, fd)

    @property
    def n_blocks(self) -> int:
        return -(-self.n // self.row_block)

    def rows(self, k: int) -> slice:
        """Rows of block ``k``."""
        r0 = k * self.row_block
        return slice(r0, min(r0 + self.row_block, self.n))

    def _offset(self, k: int) -> int:
        return k * self.row_block * self.ncol * _ITEM

    def write_columns(self, j0: int, X: np.ndarray) -> None:
        """Store ``X`` (shape ``(n, c)``) as columns ``j0 : j0 + c``."""
        X = np.asarray(X, dtype=np.float64)
        c = X.shape[1]
        if X.shape[0] != self.n or not 0 <= j0 <= self.ncol - c:
            raise ValueError(f"columns {j0}:{j0 + c} of shape {X.shape}: expected ({self.n}, c) "
                             f"within {self.ncol} columns")
        for k in range(self.n_blocks):
            r = self.rows(k)
            b = r.stop - r.start
            _write_all(self._fd, X[r].T, self._offset(k) + j0 * b * _ITEM)

    def read_columns(self, j0: int, j1: int) -> np.ndarray:
        """Columns ``j0:j1`` as an ``(n, j1 - j0)`` array."""
        out = np.empty((j1 - j0, self.n))
        for k in range(self.n_blocks):
            r = self.rows(k)
            b = r.stop - r.start
            piece = np.empty((j1 - j0, b))
            _read_all(self._fd, piece, self._offset(k) + j0 * b * _ITEM)
            out[:, r] = piece
        return out.T

    def read_block(self, k: int) -> np.ndarray:
        """Rows of block ``k`` as a ``(b_k, ncol)`` array (Fortran order)."""
        r = self.rows(k)
        buf = np.empty((self.ncol, r.stop - r.start))
        _read_all(self._fd, buf, self._offset(k))
        return buf.T

    def write_block(self, k: int, A: np.ndarray) -> None:
        """Store ``A`` (shape ``(b_k, ncol)``) as the rows of block ``k``."""
        r = self.rows(k)
        if A.shape != (r.stop - r.start, self.ncol):
            raise ValueError(f"block {k}: expected shape ({r.stop - r.start}, {self.ncol}), got {A.shape}")
        _write_all(self._fd, np.asarray(A, dtype=np.float64).T, self._offset(k))

    def close(self) -> None:
        """Free the file (also done when the object is collected)."""
        self._close()
