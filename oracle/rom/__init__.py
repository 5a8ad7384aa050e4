"""Parametric reduced-order CEA oracle with error control.

* :mod:`~oracle.rom.parametric` — the declared affine interface :class:`ParametricQEP`
  (named sparse terms, coefficient map, non-affine remainder);
* :mod:`~oracle.rom.basis` — M-orthonormal POD (:func:`pod_basis`), its extension, the modes below
  the band, the full-space reference (:func:`full_oracle`);
* :mod:`~oracle.rom.offline` — full CEA at training points and the POD basis (:func:`train_basis`);
* :mod:`~oracle.rom.settings` — the online settings (:class:`RomSettings`);
* :mod:`~oracle.rom.measures` — backward errors, first-order bound and the second-order measure of
  approximate eigentriplets;
* :mod:`~oracle.rom.online` — :class:`RomOracle`: reduced solve, full-space error indicator,
  first-order bound and second-order error estimate, fallback to the full oracle with basis
  enrichment, :class:`RomRecord`;
* :mod:`~oracle.rom.effectivity` — the estimate's effectivity by leave-one-out
  (:func:`loo_effectivity`);
* :mod:`~oracle.rom.residual` — full-space residual norms from offline reduced forms
  (:func:`residual_forms`, :func:`reduced_errors`), no size-``n`` work per realisation;
* :mod:`~oracle.rom.fe` — the FE brake as a :class:`ParametricQEP` (:func:`fe_parametric_qep`).
"""

from oracle.rom.basis import ReducedBasis, full_oracle, m_orthonormal_extend, modes_below, pod_basis
from oracle.rom.effectivity import LOO_NOISE_FLOOR, loo_effectivity
from oracle.rom.measures import eigenpair_errors, reduced_eigentriplets, second_order_measure
from oracle.rom.offline import train_basis
from oracle.rom.online import RomOracle, RomRecord, RomSolve
from oracle.rom.parametric import TARGETS, AffineTerm, ParametricQEP, ProjectedTerms
from oracle.rom.residual import ResidualForms, jacobi_weights, reduced_errors, residual_forms, term_groups
from oracle.rom.settings import CONTROLS, ESTIMATORS, LOO_KEYS, RESIDUALS, RomSettings

__all__ = [
    "AffineTerm", "ParametricQEP", "ProjectedTerms", "TARGETS",
    "ReducedBasis", "pod_basis", "m_orthonormal_extend", "train_basis", "full_oracle", "modes_below",
    "RomSettings", "ESTIMATORS", "CONTROLS", "RESIDUALS", "LOO_KEYS",
    "RomOracle", "RomRecord", "RomSolve", "eigenpair_errors", "reduced_eigentriplets", "loo_effectivity",
    "second_order_measure", "LOO_NOISE_FLOOR", "jacobi_weights",
    "ResidualForms", "residual_forms", "reduced_errors", "term_groups",
]
