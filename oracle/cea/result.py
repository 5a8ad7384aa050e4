"""The record every complex eigenvalue analysis (CEA) returns.

Sign convention
---------------
Solutions of :math:`(\\lambda^2 M + \\lambda C + K)\\,x = 0` are written

.. math::

    x(t) = \\hat x\\, e^{\\lambda t}, \\qquad \\lambda = \\sigma + i\\,\\omega,

so :math:`\\sigma` [1/s] is the growth rate and :math:`\\omega` [rad/s] the circular frequency.
A mode is *unstable* (may squeal) where :math:`\\sigma > \\tau\\,|\\lambda|` with a small
tolerance :math:`\\tau` (default :data:`UNSTABLE_TOL`), so that an undamped, stable system,
whose real parts are zero in exact arithmetic, is not flagged by round-off. The damping ratio
is :math:`\\zeta = -\\sigma / |\\lambda|` (negative for unstable modes). Only the
positive-frequency half (:math:`\\omega > 0`) of each conjugate pair is kept.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

__all__ = ["CEAResult", "UNSTABLE_TOL"]

#: Relative tolerance :math:`\tau` of the instability test :math:`\sigma > \tau |\lambda|`.
#: Round-off in a backward-stable eigensolver perturbs :math:`\lambda` by about
#: ``eps * cond * |lambda|`` (about 1e-13 |lambda| on the models here); 1e-8 sits well above
#: that and well below any growth rate that matters for squeal (sigma / |lambda| of an unstable
#: brake mode is 1e-4 to 1e-2).
UNSTABLE_TOL = 1e-8


def _frozen_array(a, dtype=None) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class CEAResult:
    """Eigenvalues, mode shapes and diagnostics of one complex eigenvalue analysis.

    Parameters
    ----------
    eigenvalues : ndarray of complex, shape (n_modes,) [1/s + i rad/s]
        :math:`\\lambda = \\sigma + i\\omega`, sorted by increasing frequency, all with
        :math:`\\omega > 0`.
    mode_shapes : ndarray of complex, shape (n_obs, n_modes)
        Right eigenvectors at the observation DOFs, unit 2-norm over all DOFs, phase fixed so that
        the largest component is real and positive.
    residuals : ndarray of float, shape (n_modes,)
        Relative backward error of each pair in the *full* space,
        :math:`\\|P(\\lambda)x\\| / ((|\\lambda|^2\\|M\\| + |\\lambda|\\|C\\| + \\|K\\|)\\|x\\|)`
        (Frobenius norms). For the projection method this measures the projection error too.
    method : str
        ``"dense"``, ``"full"`` or ``"projection"``.
    observation_dofs : ndarray of int, shape (n_obs,), optional
        Rows of the full DOF vector kept in ``mode_shapes``; ``None`` means all DOFs.
    diagnostics : mapping
        Solver facts: timings [s], band list, basis size, factorisation backend, ...
    unstable_tol : float
        :math:`\\tau` of the instability test.
    """

    eigenvalues: np.ndarray
    mode_shapes: np.ndarray
    residuals: np.ndarray
    method: str
    observation_dofs: np.ndarray | None = None
    diagnostics: Mapping[str, Any] = field(default_factory=dict)
    unstable_tol: float = UNSTABLE_TOL

    def __post_init__(self):
        lam = _frozen_array(self.eigenvalues, complex).reshape(-1)
        shapes = _frozen_array(self.mode_shapes, complex)
        if shapes.ndim != 2 or shapes.shape[1] != lam.size:
            raise ValueError(
                f"mode_shapes must have shape (n_obs, {lam.size}) to match {lam.size} eigenvalues, "
                f"got {shapes.shape}"
            )
        res = _frozen_array(self.residuals, float).reshape(-1)
        if res.size != lam.size:
            raise ValueError(f"residuals has {res.size} entries, expected {lam.size} (one per eigenvalue)")
        if lam.size and np.any(lam.imag <= 0):
            raise ValueError(
                f"eigenvalues must be the positive-frequency half (imag > 0); got min imag {lam.imag.min():.3g}"
            )
        if lam.size > 1 and np.any(np.diff(lam.imag) < 0):
            raise ValueError("eigenvalues must be sorted by increasing frequency")
        if self.method not in ("dense", "full", "projection"):
            raise ValueError(f"method must be 'dense', 'full' or 'projection', got {self.method!r}")
        if not (0 <= self.unstable_tol < 1):
            raise ValueError(f"unstable_tol must lie in [0, 1), got {self.unstable_tol}")
        obs = self.observation_dofs
        if obs is not None:
            obs = _frozen_array(obs, np.int64).reshape(-1)
            if obs.size != shapes.shape[0]:
                raise ValueError(
                    f"observation_dofs has {obs.size} entries but mode_shapes has {shapes.shape[0]} rows"
                )
        object.__setattr__(self, "eigenvalues", lam)
        object.__setattr__(self, "mode_shapes", shapes)
        object.__setattr__(self, "residuals", res)
        object.__setattr__(self, "observation_dofs", obs)
        object.__setattr__(self, "diagnostics", dict(self.diagnostics))

    # --- derived quantities ------------------------------------------------------------------
    @property
    def n_modes(self) -> int:
        """Number of eigenpairs kept."""
        return int(self.eigenvalues.size)

    @property
    def growth_rate(self) -> np.ndarray:
        """Real parts :math:`\\sigma`, shape (n_modes,) [1/s]."""
        return self.eigenvalues.real

    @property
    def omega(self) -> np.ndarray:
        """Circular frequencies :math:`\\omega`, shape (n_modes,) [rad/s]."""
        return self.eigenvalues.imag

    @property
    def frequency_hz(self) -> np.ndarray:
        """Frequencies :math:`\\omega / 2\\pi`, shape (n_modes,) [Hz]."""
        return self.eigenvalues.imag / (2 * np.pi)

    @property
    def damping_ratio(self) -> np.ndarray:
        """:math:`\\zeta = -\\sigma/|\\lambda|`, shape (n_modes,) [-]; negative when unstable."""
        return -self.eigenvalues.real / np.abs(self.eigenvalues)

    @property
    def unstable(self) -> np.ndarray:
        """Boolean mask :math:`\\sigma > \\tau|\\lambda|`, shape (n_modes,)."""
        return self.eigenvalues.real > self.unstable_tol * np.abs(self.eigenvalues)

    def select(self, mask) -> "CEAResult":
        """Copy keeping the modes where ``mask`` (bool or index array) selects."""
        idx = np.arange(self.n_modes)[mask]
        return replace(
            self,
            eigenvalues=self.eigenvalues[idx],
            mode_shapes=self.mode_shapes[:, idx],
            residuals=self.residuals[idx],
        )

    def to_dict(self) -> dict:
        """JSON-ready summary with stable keys (no mode shapes)."""
        return {
            "n_modes": self.n_modes,
            "method": self.method,
            "unstable_tol": self.unstable_tol,
            "eigenvalues": [
                {
                    "freq_hz": float(f),
                    "real": float(lam.real),
                    "imag": float(lam.imag),
                    "damping_ratio": float(z),
                    "unstable": bool(u),
                    "residual": float(r),
                }
                for lam, f, z, u, r in zip(
                    self.eigenvalues, self.frequency_hz, self.damping_ratio, self.unstable, self.residuals, strict=True
                )
            ],
        }
