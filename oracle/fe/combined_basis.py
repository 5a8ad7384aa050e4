r"""A tall basis held as its factors: :math:`T = \Phi A + S B`, with ``S`` in a block file.

The out-of-core static basis (:mod:`oracle.fe.static_ooc`) is :math:`T = [\Phi, S]\hat W`: the
nominal modes ``Phi`` (``n x m``, in RAM), the static corrections ``S`` (``n x n_corr``, on disk
in row blocks) and a small coefficient matrix. No realisation reads ``T``; full mode shapes and
design terms read it as products ``T a`` and as rows ``T[i]``. Forming ``T`` would cost ``2 n
(m + n_corr) N`` flops and an ``n x N`` file written once (8 Tflop and 10.8 GB on the fine mesh,
the largest stage of its warm-up); kept as factors, each product reads ``S`` once instead of
``T`` (the same bytes to within the rank cut) and applies the coefficients on the small side.

:meth:`CombinedBasis.write_npy` writes the formed ``T`` to a ``.npy`` file row block by row
block, for a cache that stores it (the model's warm cache, :mod:`uqbrake.oracles.fe_warm`).
"""

from __future__ import annotations

import numpy as np

from oracle.fe.block_file import BlockFile

__all__ = ["CombinedBasis"]


class CombinedBasis:
    r""":math:`T = \Phi A + S B` of shape ``(n, N)``, never formed whole.

    Parameters
    ----------
    Phi : ndarray, shape (n, m)
        Nominal modes (in RAM).
    A : ndarray, shape (m, N)
        Their coefficients.
    S : BlockFile, shape (n, c)
        Static corrections, on disk in row blocks; owned by this object from now on.
    B : ndarray, shape (c, N)
        Their coefficients.

    Notes
    -----
    ``T @ a`` (``a`` of shape ``(N,)`` or ``(N, k)``) and ``T[rows]`` (an integer, a slice or an
    integer array) return ndarrays; ``np.asarray(T)`` forms the whole ``n x N`` array in RAM
    (small models, tests). Pickling stores the formed array.
    """

    ndim = 2
    dtype = np.dtype(np.float64)

    def __init__(self, Phi: np.ndarray, A: np.ndarray, S: BlockFile, B: np.ndarray):
        n, m = Phi.shape
        if A.shape[0] != m or B.shape != (S.ncol, A.shape[1]) or S.n != n:
            raise ValueError(f"combined basis: Phi {Phi.shape}, A {A.shape}, S ({S.n}, {S.ncol}), B {B.shape}; "
                             "expected Phi (n, m), A (m, N), S (n, c), B (c, N)")
        self.Phi, self.A, self.S, self.B = Phi, np.ascontiguousarray(A), S, np.ascontiguousarray(B)

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.Phi.shape[0]), int(self.A.shape[1]))

    def __len__(self) -> int:
        return self.shape[0]

    def __matmul__(self, a) -> np.ndarray:
        a = np.asarray(a)
        if a.shape[0] != self.shape[1] or a.ndim not in (1, 2):
            raise ValueError(f"combined basis of shape {self.shape} times an array of shape {a.shape}: "
                             f"expected ({self.shape[1]},) or ({self.shape[1]}, k)")
        A2 = a.reshape(self.shape[1], -1)
        out = self.Phi @ (self.A @ A2)
        Bk = self.B @ A2
        for k in range(self.S.n_blocks):
            r = self.S.rows(k)
            out[r] += self.S.read_block(k) @ Bk
        return out[:, 0] if a.ndim == 1 else out

    def __getitem__(self, rows) -> np.ndarray:
        if isinstance(rows, tuple):
            raise TypeError("a combined basis is indexed by rows only (an int, a slice or an integer array)")
        idx = np.arange(self.shape[0])[rows]
        scalar = idx.ndim == 0
        idx = np.atleast_1d(idx)
        out = self.Phi[idx] @ self.A
        blocks = idx // self.S.row_block
        for k in np.unique(blocks):
            sel = np.flatnonzero(blocks == k)
            out[sel] += self.S.read_block(int(k))[idx[sel] - self.S.rows(int(k)).start] @ self.B
        return out[0] if scalar else out

    def row_blocks(self):
        """Yield ``(rows, T[rows])`` over the row blocks of ``S`` (a slice and a ``(b, N)`` array)."""
        for k in range(self.S.n_blocks):
            r = self.S.rows(k)
            yield r, self.Phi[r] @ self.A + self.S.read_block(k) @ self.B

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        out = np.empty(self.shape)
        for r, block in self.row_blocks():
            out[r] = block
        return out if dtype is None else out.astype(dtype)

    def __reduce__(self):
        return (np.asarray, (np.asarray(self),))

    def write_npy(self, path) -> None:
        """Write the formed ``T`` to ``path`` as a ``.npy`` file (Fortran order), one row block at a time."""
        mm = np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=self.shape, fortran_order=True)
        for r, block in self.row_blocks():
            mm[r] = block
        mm.flush()
        del mm

    def close(self) -> None:
        """Free the corrections' file (also done when the object is collected)."""
        self.S.close()
