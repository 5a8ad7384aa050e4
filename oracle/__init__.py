"""oracle: the physics of uqbrake — CEA solvers, friction laws, lumped verification models,
matrix I/O and (in :mod:`oracle.fe`) the finite-element brake model.

Sub-packages, in the order a user walks through them:

* :mod:`oracle.matrix_io` — read/write M, C, K from ``.mtx``, ``.npz``, ``.mat``;
* :mod:`oracle.friction` — Coulomb, velocity-dependent (paper eq. 2) and LuGre laws;
* :mod:`oracle.lumped` — Hoffmann 2-dof model, friction-oscillator grid;
* :mod:`oracle.factorize` — sparse factorisations (CHOLMOD or SuperLU);
* :mod:`oracle.cea` — complex eigenvalue analysis (dense, full-space, projection);
* :mod:`oracle.fe` — the FE brake model (imported on demand: it is large);
* :mod:`oracle.rom` — parametric reduced-order CEA with error control.
"""

from oracle import cea, factorize, friction, lumped, matrix_io, rom
from oracle.cea import CEAResult, solve_cea

__all__ = ["cea", "factorize", "friction", "lumped", "matrix_io", "rom", "CEAResult", "solve_cea"]
