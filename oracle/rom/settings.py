"""The settings of the online ROM (:class:`oracle.rom.online.RomOracle`) as one frozen record.

The acceptance test, tolerances and estimator are documented in :mod:`oracle.rom.online`; this
record only holds and checks them. Values that depend on the problem or the basis (a default
``indicator_tol``, ``min_modes`` or ``effectivity``, and whether the residuals can be ``"reduced"``)
are resolved by the oracle and kept on it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RomSettings", "ESTIMATORS", "CONTROLS", "RESIDUALS", "LOO_KEYS"]

#: error estimators of the online control: ``"scaled"`` (default), :math:`\|Dr\|\|Ds\|/|y^HP'x|`
#: over its effectivity; ``"product"``, :math:`\epsilon\eta` over its effectivity
#: (:mod:`oracle.rom.online`)
ESTIMATORS = ("scaled", "product")
#: acceptance tests: the backward error and the error estimate, or the first-order bound
CONTROLS = ("indicator", "bound")
#: how the full-space residuals are formed: offline reduced forms, or explicitly
RESIDUALS = ("reduced", "explicit")
#: the basis diagnostics key holding each estimator's leave-one-out effectivity
#: (:func:`oracle.rom.effectivity.loo_effectivity`)
LOO_KEYS = {"scaled": "loo_effectivity_scaled", "product": "loo_effectivity"}


@dataclass(frozen=True)
class RomSettings:
    """Band, acceptance test and error estimator of a :class:`~oracle.rom.online.RomOracle`.

    Parameters
    ----------
    fmin, fmax : float [Hz]
        Band of returned modes, ``0 <= fmin < fmax``.
    ftol : float [-]
        Frequency tolerance on :math:`\\epsilon/\\Im\\lambda` (``control="bound"``).
    rtol_real, real_floor : float [-]
        Real-part tolerance :math:`r_{tol}` and its floor :math:`\\phi`: a mode that may be unstable
        needs its error within :math:`r_{tol}\\max(|\\Re\\lambda|, \\phi|\\lambda|)`
        (:mod:`oracle.rom.online`).
    fallback : bool
        Call the full oracle when a mode fails (else return the ROM answer and record the failure).
    enrich : bool
        Add the fallback's eigenvectors to the basis.
    seed : int
        Start vectors of the default full solver.
    control : {"indicator", "bound"}
        Acceptance test (:mod:`oracle.rom.online`): backward error below ``indicator_tol`` (default),
        or the eigenvalue error bound within ``ftol`` / ``rtol_real`` (safe, falls back far more often).
    indicator_tol : float [-], optional
        Tolerance on the backward error :math:`\\eta`; default ``indicator_factor`` times the largest
        :math:`\\eta` of the ROM modes paired with the full solution at the basis' training points (its
        residual floor, stored in ``RomOracle.training_floor``): a realisation is accepted when its
        residuals stay within that factor of what the basis achieves where it is exact up to the POD
        truncation.
    indicator_factor : float [-]
        At least 1.
    min_modes : int, optional
        Fall back when the ROM finds fewer band modes (a mode the basis misses cannot be seen by
        residuals); default one less than the fewest in ``[fmin, fmax]`` at the training points.
    max_damping_ratio : float [-]
        Modes with :math:`|\\Re\\lambda| > \\zeta_{max}|\\lambda|` are dropped, as the full-space
        solver's search region does (its default 0.15); heavily damped Ritz values there are not
        squeal candidates and were never in the training snapshots. In (0, 1).
    effectivity : float, optional
        :math:`\\kappa` of the error estimate before the safety factor, > 0; default the basis'
        leave-one-out value for the estimator (``basis.diagnostics[LOO_KEYS[estimator]]``,
        :func:`oracle.rom.effectivity.loo_effectivity`), or 1 when the basis has none.
    safety : float [-]
        The effectivity used is ``effectivity / safety`` (``RomOracle.effectivity``); at least 1.
    residual : {"reduced", "explicit"}
        How the full-space residuals are formed: from offline reduced forms
        (:mod:`oracle.rom.residual`, default: no size-``n`` work per realisation; the forms cost one
        blocked QR of an ``n x (g r)`` matrix per basis, redone after an enrichment), or explicitly
        from the assembled full matrices and lifted vectors
        (:func:`oracle.rom.measures.eigenpair_errors`). A problem with a remainder but no
        ``remainder_dofs`` is always handled explicitly.
    estimator : {"scaled", "product"}
        The measure behind the error estimate (:data:`ESTIMATORS`): the scaled two-sided residuals
        (default) or the product of the first-order bound and the backward error.

    Raises
    ------
    ValueError
        A value outside its range (the message shows the value given).
    """

    fmin: float
    fmax: float
    ftol: float = 1e-3
    rtol_real: float = 0.05
    real_floor: float = 1e-4
    fallback: bool = True
    enrich: bool = True
    seed: int = 0
    control: str = "indicator"
    indicator_tol: float | None = None
    indicator_factor: float = 10.0
    min_modes: int | None = None
    max_damping_ratio: float = 0.15
    effectivity: float | None = None
    safety: float = 2.0
    residual: str = "reduced"
    estimator: str = "scaled"

    def __post_init__(self):
        if self.residual not in RESIDUALS:
            raise ValueError(f"residual must be 'reduced' or 'explicit', got {self.residual!r}")
        if self.control not in CONTROLS:
            raise ValueError(f"control must be 'indicator' or 'bound', got {self.control!r}")
        if self.indicator_tol is not None and not self.indicator_tol > 0:
            raise ValueError(f"indicator_tol must be > 0, got {self.indicator_tol}")
        if not self.indicator_factor >= 1:
            raise ValueError(f"indicator_factor must be >= 1, got {self.indicator_factor}")
        if not 0 < self.max_damping_ratio < 1:
            raise ValueError(f"max_damping_ratio must lie in (0, 1), got {self.max_damping_ratio}")
        if not (0 <= self.fmin < self.fmax):
            raise ValueError(f"need 0 <= fmin < fmax, got fmin={self.fmin} Hz, fmax={self.fmax} Hz")
        for name in ("ftol", "rtol_real", "real_floor"):
            v = getattr(self, name)
            if not v > 0:
                raise ValueError(f"{name} must be > 0, got {v}")
        if self.estimator not in ESTIMATORS:
            raise ValueError(f"estimator must be one of {ESTIMATORS}, got {self.estimator!r}")
        if not ((self.effectivity is None or self.effectivity > 0) and self.safety >= 1):
            raise ValueError(f"need effectivity > 0 and safety >= 1, got {self.effectivity}, {self.safety}")
