r"""Right-hand sides of the static corrections behind the fixed static basis.

Both builds of :mod:`oracle.fe.static_basis` (in RAM, and out of core in :mod:`oracle.fe.static_ooc`)
solve :math:`A X = F` with :math:`A = K_0 - sM` for the same

.. math:: F = [B,\ c_1 K^{(1)}_{lin}\Phi,\ \dots,\ c_k K^{(k)}_{lin}\Phi],

``B`` the unit normal-difference loads of the contact pairs (``+1`` on the pad's z DOF, ``-1`` on
the rotor's), :math:`K^{(j)}_{lin}` the lining stiffness per unit Voigt coefficient
(``BrakeModel.K_lining``) and :math:`c_j` the nominal coefficients, so each block is the load of a
unit relative change of one modulus term on the nominal modes :math:`\Phi`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["correction_rhs", "n_corrections"]


def n_corrections(model, n_modes: int) -> int:
    """Columns of ``F``: one per contact pair plus ``n_modes`` per lining matrix."""
    return model.pairs.n + len(model.K_lining) * int(n_modes)


def correction_rhs(model, Phi: np.ndarray, c0, j0: int, j1: int) -> np.ndarray:
    """Columns ``j0:j1`` of ``F`` (module docstring).

    Parameters
    ----------
    model : BrakeModel
    Phi : ndarray, shape (n_free, m)
        Nominal modes (mass-normalised).
    c0 : sequence of float, length ``len(model.K_lining)`` [Pa]
        Nominal lining Voigt coefficients.
    j0, j1 : int
        Column range, ``0 <= j0 <= j1 <= n_corrections(model, m)``.

    Returns
    -------
    ndarray, shape (n_free, j1 - j0)
        Pair columns [-] and lining columns [N/m per unit modal amplitude].
    """
    n, m = Phi.shape
    pairs = model.pairs
    npair = pairs.n
    F = np.zeros((n, j1 - j0))
    jp = np.arange(j0, min(j1, npair))
    F[pairs.pad_dof[jp], jp - j0] = 1.0
    F[pairs.rotor_dof[jp], jp - j0] = -1.0
    for k, (ck, Kk) in enumerate(zip(c0, model.K_lining, strict=True)):
        a, b = max(j0, npair + k * m), min(j1, npair + (k + 1) * m)
        if a < b:
            i0, i1 = a - npair - k * m, b - npair - k * m
            F[:, a - j0:b - j0] = ck * np.asarray(sp.csr_matrix(Kk) @ Phi[:, i0:i1])
    return F
