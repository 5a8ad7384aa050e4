"""Complex eigenvalue analysis (CEA) of :math:`(\\lambda^2 M + \\lambda C + K)x = 0`.

Solvers, all returning a :class:`CEAResult`:

* :func:`solve_dense` — QZ on the companion pencil, for lumped and small models;
* :func:`solve_full` — full-space shift-invert Arnoldi in frequency bands (the reference);
* :func:`solve_projection` — real modes of the symmetrised problem, projected QEP (commercial
  practice), with :func:`projection_convergence` judging convergence on real parts;
* :func:`solve_cea` — one entry point that dispatches on ``method``.
"""

from oracle.cea.dense import solve_dense
from oracle.cea.full import make_bands, solve_full
from oracle.cea.projection import (ConvergenceRow, enrich_basis, match_eigenvalues, projection_convergence,
                         solve_projection)
from oracle.cea.qep import QEP, as_qep, backward_errors
from oracle.cea.realmodes import ModalBasis, real_modes, symmetric_part
from oracle.cea.result import UNSTABLE_TOL, CEAResult
from oracle.cea.solve import METHODS, solve_cea

__all__ = [
    "CEAResult", "UNSTABLE_TOL", "QEP", "as_qep", "backward_errors",
    "solve_dense", "solve_full", "make_bands", "solve_projection", "enrich_basis",
    "projection_convergence", "ConvergenceRow", "match_eigenvalues",
    "ModalBasis", "real_modes", "symmetric_part", "solve_cea", "METHODS",
]
