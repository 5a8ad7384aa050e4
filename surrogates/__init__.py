"""Surrogates of CEA outputs on plain arrays ``X (n, d)``, ``Y (n, m)`` (scikit-learn estimators).

* :mod:`.germ` — iso-probabilistic map from physical inputs to the PCE germ;
* :mod:`.basis` — orthonormal Legendre/Hermite polynomials, q-norm truncated multi-index sets;
* :mod:`.loo` — analytic (corrected) leave-one-out error;
* :mod:`.pce` — sparse PCE (LAR/OMP + OLS, degree and q-norm by LOO, bootstrap);
* :mod:`.sobol` — Sobol indices (first, total, group, second order) from PCE coefficients;
* :mod:`.scaling` — the GPs' input box scaling and output standardisation;
* :mod:`.draws` — joint posterior draws from a multivariate normal;
* :mod:`.gp` — scikit-learn Matérn GP per output; :mod:`.gp_torch` — all outputs batched in torch;
* :mod:`.coupling` — remedy for the square-root kink: surrogate of a coupling pair's invariants;
* :mod:`.classified` — second remedy: stable/unstable classifier plus one regressor per side;
* :mod:`.gpc_torch` — the Laplace GP classifier in torch, every output batched (large designs).
"""

from surrogates.basis import FAMILIES, design_matrix, multi_indices, univariate_table
from surrogates.classified import ClassifiedGrowthSurrogate
from surrogates.coupling import PairInvariantSurrogate, pair_invariants, pair_roots
from surrogates.draws import gaussian_draws
from surrogates.germ import InputMap, germ_family
from surrogates.gp import GPHyperparameters, GPRegressor
from surrogates.gp_torch import BatchedGPRegressor
from surrogates.gpc_torch import LaplaceGPClassifier
from surrogates.loo import loo_error, loo_residuals, nested_loo
from surrogates.pce import PCERegressor
from surrogates.scaling import BoxScaling
from surrogates.sobol import group_sobol_from_coefficients, second_order_from_coefficients, sobol_from_coefficients

__all__ = [
    "FAMILIES",
    "univariate_table",
    "multi_indices",
    "design_matrix",
    "InputMap",
    "germ_family",
    "loo_residuals",
    "loo_error",
    "nested_loo",
    "PCERegressor",
    "LaplaceGPClassifier",
    "sobol_from_coefficients",
    "group_sobol_from_coefficients",
    "second_order_from_coefficients",
    "BoxScaling",
    "gaussian_draws",
    "GPHyperparameters",
    "GPRegressor",
    "BatchedGPRegressor",
    "PairInvariantSurrogate",
    "pair_invariants",
    "pair_roots",
    "ClassifiedGrowthSurrogate",
]
