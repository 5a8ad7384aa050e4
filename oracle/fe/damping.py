"""Structural damping of the brake model: modal ratios from a table, or Rayleigh.

* ``modal_table``: real mode :math:`j` (frequency :math:`f_j`) gets the ratio
  :math:`\\zeta_j = \\zeta(f_j)` interpolated linearly in the table (paper Table 1: measured
  frequencies and modal damping of the assembled brake), constant beyond its ends. In modal
  coordinates of mass-normalised modes the damping is :math:`\\mathrm{diag}(2\\zeta_j\\omega_j)`;
  in physical coordinates :math:`C = M\\Phi\\,\\mathrm{diag}(2\\zeta_j\\omega_j)\\,\\Phi^T M`, a dense
  low-rank matrix, so it is only ever applied through the basis.
* ``rayleigh``: :math:`C = \\alpha M + \\beta K_s` (sparse; usable by the full-space solver).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["modal_damping_ratios", "rayleigh_damping"]


def modal_damping_ratios(frequency_hz, table_frequency_hz, table_ratio) -> np.ndarray:
    """Damping ratio of each real mode from a frequency table.

    Parameters
    ----------
    frequency_hz : array_like, shape (m,) [Hz]
        Undamped frequencies of the real modes.
    table_frequency_hz : array_like, shape (k,) [Hz]
        Table frequencies (sorted here; need not be given in order).
    table_ratio : array_like, shape (k,) [-]
        Damping ratios (fractions, not percent), each in [0, 1).

    Returns
    -------
    ndarray, shape (m,) [-]
    """
    tf = np.asarray(table_frequency_hz, float)
    tr = np.asarray(table_ratio, float)
    if tf.shape != tr.shape or tf.size == 0:
        raise ValueError(f"damping table needs equal, non-empty frequency and ratio arrays, got {tf.shape} "
                         f"and {tr.shape}")
    if np.any(tr < 0) or np.any(tr >= 1):
        raise ValueError(f"damping ratios must lie in [0, 1) (fractions, not percent), got {tr.min()}..{tr.max()}")
    order = np.argsort(tf)
    return np.interp(np.asarray(frequency_hz, float), tf[order], tr[order])


def rayleigh_damping(M, K, alpha: float, beta: float) -> sp.csr_matrix:
    """:math:`C = \\alpha M + \\beta K` [N s/m] with ``alpha`` [1/s] and ``beta`` [s] (both >= 0)."""
    if alpha < 0 or beta < 0:
        raise ValueError(f"Rayleigh coefficients must be non-negative, got alpha={alpha}, beta={beta}")
    return (alpha * sp.csr_matrix(M) + beta * sp.csr_matrix(K)).tocsr()
