"""Parametric reduced-order CEA oracle with error control (issue 9).

* :mod:`~oracle.rom.parametric` — the declared affine interface :class:`ParametricQEP`
  (named sparse terms, coefficient map, non-affine remainder);
* :mod:`~oracle.rom.offline` — full CEA at training points and M-orthonormal POD (:func:`train_basis`);
* :mod:`~oracle.rom.online` — :class:`RomOracle`: reduced solve, full-space error indicator,
  first-order bound and second-order error estimate (leave-one-out effectivity,
  :func:`loo_effectivity`), fallback to the full oracle with basis enrichment, :class:`RomRecord`;
* :mod:`~oracle.rom.residual` — full-space residual norms from offline reduced forms
  (:func:`residual_forms`, :func:`reduced_errors`), no size-``n`` work per realisation;
* :mod:`~oracle.rom.fe` — the FE brake as a :class:`ParametricQEP` (:func:`fe_parametric_qep`).
"""

from oracle.rom.offline import ReducedBasis, full_oracle, m_orthonormal_extend, modes_below, pod_basis, train_basis
from oracle.rom.online import (ESTIMATORS, LOO_KEYS, LOO_NOISE_FLOOR, RomOracle, RomRecord, RomSolve, eigenpair_errors, loo_effectivity,
                     reduced_eigentriplets, second_order_measure)
from oracle.rom.parametric import TARGETS, AffineTerm, ParametricQEP, ProjectedTerms
from oracle.rom.residual import ResidualForms, jacobi_weights, reduced_errors, residual_forms, term_groups

__all__ = [
    "AffineTerm", "ParametricQEP", "ProjectedTerms", "TARGETS",
    "ReducedBasis", "pod_basis", "m_orthonormal_extend", "train_basis", "full_oracle", "modes_below",
    "RomOracle", "RomRecord", "RomSolve", "eigenpair_errors", "reduced_eigentriplets", "loo_effectivity",
    "second_order_measure", "ESTIMATORS", "LOO_KEYS", "LOO_NOISE_FLOOR", "jacobi_weights",
    "ResidualForms", "residual_forms", "reduced_errors", "term_groups",
]
