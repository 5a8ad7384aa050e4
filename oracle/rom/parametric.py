"""Parameter-affine QEP matrices: the declared interface of the reduced-order oracle.

A parametric QEP is written

.. math::

    M(\\theta) = \\sum_i \\theta_i M_i,\\quad C(\\theta) = \\sum_i \\theta_i C_i + \\Delta C(p),\\quad
    K(\\theta) = \\sum_i \\theta_i K_i + \\Delta K(p),

with a declared list of named sparse terms (an :class:`AffineTerm` each, with target ``"M"``,
``"C"`` or ``"K"``), a function mapping the user's parameters :math:`p` to the coefficients
:math:`\\theta(p)` (which may be non-linear in :math:`p`: the lining Voigt coefficients are
non-linear in ``E_x, E_z, G_xz``, the matrices are linear in them) and an optional non-affine
*remainder* :math:`\\Delta C(p), \\Delta K(p)` (e.g. a contact state changed by roughness) that is
projected directly per realisation. The affine terms are projected on a basis once
(:meth:`ParametricQEP.project`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable, Mapping

import numpy as np
import scipy.sparse as sp

__all__ = ["AffineTerm", "ParametricQEP", "ProjectedTerms", "TARGETS"]


#: matrices a term can belong to
TARGETS = ("M", "C", "K")


@dataclass(frozen=True)
class AffineTerm:
    """One named sparse term :math:`\\theta_{name} A` of ``M``, ``C`` or ``K``.

    Attributes
    ----------
    name : str
        Key of its coefficient in ``ParametricQEP.coefficients(params)``.
    target : {"M", "C", "K"}
    matrix : csr_matrix, shape (n, n)
    """

    name: str
    target: str
    matrix: sp.csr_matrix

    def __post_init__(self):
        if self.target not in TARGETS:
            raise ValueError(f"term {self.name!r}: target must be one of {TARGETS}, got {self.target!r}")
        A = sp.csr_matrix(self.matrix, dtype=float, copy=True)
        A.sum_duplicates()  # canonical: sorted, no duplicate entries
        if A.shape[0] != A.shape[1]:
            raise ValueError(f"term {self.name!r}: matrix must be square, got shape {A.shape}")
        object.__setattr__(self, "matrix", A)


@dataclass(frozen=True)
class ProjectedTerms:
    """:math:`V^T A_i V` of every affine term, shape (r, r) each, keyed like the terms."""

    matrices: Mapping[str, np.ndarray]
    basis_size: int


@dataclass(frozen=True)
class ParametricQEP:
    """Affine terms + coefficient map + optional remainder (see the module docstring).

    Attributes
    ----------
    terms : tuple of AffineTerm
        Same size ``n`` for all; unique names.
    coefficients : callable
        ``coefficients(params) -> {term name: float}`` for every term.
    remainder : callable or None
        ``remainder(params) -> None or {"C": sparse, "K": sparse}`` (missing keys: zero); the
        non-affine part at ``params``.
    remainder_dofs : array_like of int or None
        DOFs outside whose rows and columns the remainder is zero (the FE brake: the contact-pair
        DOFs). With it the reduced-order oracle forms the remainder's share of the full-space
        residual on these rows only (:mod:`oracle.rom.residual`); ``None`` with a remainder: the
        residual is computed in the full space.
    """

    terms: tuple
    coefficients: Callable[[Mapping[str, float]], Mapping[str, float]]
    remainder: Callable[[Mapping[str, float]], Mapping[str, sp.spmatrix] | None] | None = None
    remainder_dofs: np.ndarray | None = None

    def __post_init__(self):
        terms = tuple(self.terms)
        if not terms:
            raise ValueError("a ParametricQEP needs at least one affine term")
        names = [t.name for t in terms]
        if len(set(names)) != len(names):
            raise ValueError(f"term names must be unique, got {names}")
        sizes = {t.matrix.shape[0] for t in terms}
        if len(sizes) != 1:
            raise ValueError(f"all terms must have the same size, got sizes {sorted(sizes)}")
        if not any(t.target == "M" for t in terms):
            raise ValueError("no term targets the mass matrix M")
        object.__setattr__(self, "terms", terms)
        if self.remainder_dofs is not None:
            d = np.unique(np.asarray(self.remainder_dofs, np.int64))
            if d.size and (d[0] < 0 or d[-1] >= self.n):
                raise ValueError(f"remainder_dofs must lie in [0, {self.n}), got range [{d[0]}, {d[-1]}]")
            d.setflags(write=False)
            object.__setattr__(self, "remainder_dofs", d)

    @property
    def n(self) -> int:
        """Number of DOFs."""
        return self.terms[0].matrix.shape[0]

    def theta(self, params: Mapping[str, float]) -> dict:
        """Coefficients of every term at ``params``, checked complete and finite."""
        th = dict(self.coefficients(params))
        missing = [t.name for t in self.terms if t.name not in th]
        if missing:
            raise ValueError(f"coefficients(params) gave no value for term(s) {missing}")
        bad = {k: v for k, v in th.items() if not np.isfinite(v)}
        if bad:
            raise ValueError(f"non-finite coefficients {bad}")
        return th

    @cached_property
    def sum_patterns(self) -> dict:
        """Union sparsity pattern of the terms of each target, for summing them in :meth:`matrices`.

        Computed on first use and kept on the instance (the terms are fixed).

        Returns
        -------
        dict of str -> (csr_matrix, dict)
            Per target of :data:`TARGETS`: the union pattern ``U`` (n, n) with zero values, and
            per term name ``(positions in U.data, the term's values)``.
        """
        n = self.n
        patterns = {}
        for tgt in TARGETS:
            mats = [t for t in self.terms if t.target == tgt]
            if not mats:
                patterns[tgt] = (sp.csr_matrix((n, n)), {})
                continue
            U = sp.csr_matrix((n, n))
            for t in mats:
                U = U + abs(t.matrix).astype(bool).astype(float)
            U = U.tocsr()
            U.sort_indices()
            ukeys = np.repeat(np.arange(n, dtype=np.int64), np.diff(U.indptr)) * n + U.indices
            pos = {}
            for t in mats:
                A = t.matrix.tocoo()
                pos[t.name] = (np.searchsorted(ukeys, A.row.astype(np.int64) * n + A.col), A.data.copy())
            U.data[:] = 0.0
            patterns[tgt] = (U, pos)
        return patterns

    def matrices(self, params: Mapping[str, float], theta=None, remainder="compute"):
        """Full sparse ``(M, C, K)`` at ``params`` (affine part plus remainder).

        The affine part is summed on a precomputed union pattern (one vector operation per term).
        ``theta`` / ``remainder`` may be passed when already computed (``remainder=None``: none).
        """
        th = self.theta(params) if theta is None else theta
        if isinstance(remainder, str):
            if remainder != "compute":
                raise ValueError(f"remainder must be 'compute', None or a mapping, got {remainder!r}")
            rem = self.remainder(params) if self.remainder is not None else None
        else:
            rem = remainder
        out = {}
        for tgt, (U, pos) in self.sum_patterns.items():
            data = np.zeros(U.nnz)
            for name, (idx, vals) in pos.items():
                if th[name] != 0.0:
                    data[idx] += th[name] * vals  # canonical terms: no duplicate positions
            out[tgt] = sp.csr_matrix((data, U.indices, U.indptr), shape=U.shape)
        for k, A in (rem or {}).items():
            if k not in ("C", "K"):
                raise ValueError(f"remainder keys must be 'C' or 'K', got {k!r}")
            out[k] = (out[k] + A).tocsr()
        return tuple(out[k] for k in TARGETS)

    def project(self, V: np.ndarray) -> ProjectedTerms:
        """:math:`V^T A_i V` of every term (done once per basis)."""
        V = np.asarray(V, float)
        if V.ndim != 2 or V.shape[0] != self.n:
            raise ValueError(f"basis must have shape ({self.n}, r), got {V.shape}")
        return ProjectedTerms({t.name: V.T @ (t.matrix @ V) for t in self.terms}, int(V.shape[1]))

    def reduced(self, projected: ProjectedTerms, theta: Mapping[str, float], V=None, remainder=None):
        """Reduced ``(Mr, Cr, Kr)`` from projected terms plus the directly projected remainder.

        The remainder is projected through the rows of ``V`` at its non-zero rows and columns only
        (no size-``n`` product).
        """
        r = projected.basis_size
        out = {k: np.zeros((r, r)) for k in TARGETS}
        for t in self.terms:
            out[t.target] += theta[t.name] * projected.matrices[t.name]
        for k, A in (remainder or {}).items():
            A = sp.csr_matrix(A)
            A.eliminate_zeros()
            if A.nnz == 0:
                continue
            rows = np.flatnonzero(np.diff(A.indptr))
            cols = np.unique(A.indices)
            out[k] += V[rows].T @ (A[rows][:, cols] @ V[cols])
        return out["M"], out["C"], out["K"]
