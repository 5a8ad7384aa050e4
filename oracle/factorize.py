"""Sparse factorisations behind the eigensolvers, chosen by measurement.

Measured on the project machine by ``benchmarks/factorization.py``
(``benchmarks/results/factorization.json``): on a 50,112-DOF matrix with the sparsity of trilinear-hex
elasticity, CHOLMOD (scikit-sparse) factorised in 12.4 s against 276 s for SuperLU with
``MMD_AT_PLUS_A`` ordering (22x), and a solve took 0.10 s against 0.26 s; SuperLU's default COLAMD
ordering is slower again on FE stiffnesses (``../shared/notes/fe-solver-stack-measured.md``). So
symmetric positive definite matrices go to CHOLMOD when it is installed (``pip install
"uqbrake[fast]"``), else to SuperLU with minimum-degree ordering on ``A^T + A``; general (complex,
non-symmetric) matrices always go to SuperLU with that ordering. Every factory returns a
:class:`Factor` whose ``solve`` accepts one or many right-hand sides.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["Factor", "spd_factor", "lu_factor", "cholmod_available", "cholmod_blas", "SPD_BACKENDS"]

SPD_BACKENDS = ("auto", "cholmod", "superlu")


def cholmod_available() -> bool:
    """Whether scikit-sparse's CHOLMOD can be imported."""
    try:
        import sksparse.cholmod  # noqa: F401
    except ImportError:
        return False
    return True


#: path fragments of optimised BLAS libraries; a ``libblas`` without one is taken as the reference BLAS
OPTIMISED_BLAS = ("openblas", "mkl", "blis", "atlas", "flexiblas", "accelerate")


def cholmod_blas(maps_file: str = "/proc/self/maps") -> dict | None:
    """The BLAS library CHOLMOD computes with, read from the process's memory map (Linux).

    Debian's CHOLMOD links ``libblas.so.3``, which the system's alternatives resolve to the
    reference (netlib) BLAS unless an optimised one is installed. On the project machine the
    reference BLAS made a CHOLMOD factorisation of the default mesh's shifted stiffness (80,922 DOF)
    2.8x slower (8.2 s against 3.0 s) and a solve of 128 right-hand sides 5.8x slower than OpenBLAS
    (``benchmarks/results/cholmod_blas_{reference,openblas}.json``): ``apt-get install libopenblas-dev`` fixes it.

    Parameters
    ----------
    maps_file : str
        The memory map to read (``/proc/self/maps``; another path in tests).

    Returns
    -------
    dict or None
        ``{"library": path, "reference": bool}``; ``None`` without CHOLMOD, or where the map
        cannot be read or names no ``libblas``.
    """
    if not cholmod_available():
        return None
    import sksparse.cholmod  # noqa: F401  (loads libcholmod and the BLAS it links)

    try:
        lines = Path(maps_file).read_text().splitlines()
    except OSError:
        return None
    libs = sorted({ln.split()[-1] for ln in lines if "/libblas.so" in ln})
    if not libs:
        return None
    lib = libs[0]
    return {"library": lib, "reference": not any(t in lib.lower() for t in OPTIMISED_BLAS)}


@dataclass(frozen=True)
class Factor:
    """A factorised square matrix.

    Attributes
    ----------
    solve : callable
        ``solve(b)`` returns ``A^{-1} b`` for ``b`` of shape (n,) or (n, k).
    backend : str
        ``"cholmod"`` or ``"superlu"``.
    n : int
        Size of the matrix.
    """

    solve: Callable[[np.ndarray], np.ndarray]
    backend: str
    n: int


class NotPositiveDefiniteError(ValueError):
    """Raised by :func:`spd_factor` when the matrix is not positive definite."""


def _superlu(A: sp.spmatrix) -> Callable[[np.ndarray], np.ndarray]:
    lu = spla.splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A")
    return lu.solve


def spd_factor(A, backend: str = "auto") -> Factor:
    """Factorise a symmetric positive definite sparse matrix.

    Parameters
    ----------
    A : sparse matrix, shape (n, n)
        Symmetric positive definite (only its symmetric part is used by CHOLMOD).
    backend : {"auto", "cholmod", "superlu"}
        ``"auto"`` takes CHOLMOD when installed, SuperLU otherwise.

    Returns
    -------
    Factor

    Raises
    ------
    NotPositiveDefiniteError
        CHOLMOD found a non-positive pivot (use a different shift, or ``backend="superlu"``).
    """
    if backend not in SPD_BACKENDS:
        raise ValueError(f"backend must be one of {SPD_BACKENDS}, got {backend!r}")
    A = sp.csc_matrix(A)
    n = A.shape[0]
    if backend == "auto":
        backend = "cholmod" if cholmod_available() else "superlu"
    if backend == "cholmod":
        if not cholmod_available():
            raise ValueError(
                "backend 'cholmod' needs scikit-sparse: apt-get install libsuitesparse-dev libopenblas-dev, then "
                "pip install 'uqbrake[fast]'; or use backend='superlu'"
            )
        from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky

        try:
            F = cholesky(A)
        except CholmodNotPositiveDefiniteError as exc:
            raise NotPositiveDefiniteError(
                f"matrix of size {n} is not positive definite ({exc}); choose a more negative shift "
                "or backend='superlu'"
            ) from exc
        return Factor(solve=F, backend="cholmod", n=n)
    return Factor(solve=_superlu(A), backend="superlu", n=n)


def lu_factor(A) -> Factor:
    """LU factorisation (SuperLU, ``MMD_AT_PLUS_A`` ordering) of a general sparse matrix.

    Parameters
    ----------
    A : sparse matrix, shape (n, n), real or complex

    Raises
    ------
    ValueError
        The matrix is exactly singular (e.g. the shift is an eigenvalue).
    """
    A = sp.csc_matrix(A)
    try:
        solve = _superlu(A)
    except RuntimeError as exc:  # SuperLU reports "Factor is exactly singular"
        raise ValueError(
            f"sparse LU of a {A.shape[0]}x{A.shape[0]} matrix failed ({exc}); the shift may be an "
            "eigenvalue or the pencil singular: move the shift or check for unconstrained DOFs"
        ) from exc
    return Factor(solve=solve, backend="superlu", n=A.shape[0])


__all__.append("NotPositiveDefiniteError")
