"""What a brake model computes once and reuses for every realisation: one slot per quantity.

A :class:`~oracle.fe.model.BrakeModel` is frozen, but some quantities that no realisation changes
are expensive and needed only by some bases, so they are computed on first use and kept in the
model's :class:`ModelCache` (``BrakeModel.cache``), filled by :mod:`oracle.fe.realisation` and
:mod:`oracle.fe.contact`. Every slot is listed here with its key:

* ``start_size[BasisKey]`` -- modes to request first from the eigensolver (int);
* ``nominal_solve[BasisKey]`` -- :class:`NominalSolve`: the nominal realisation's stiffness, grown
  real modes and shifted factor;
* ``nominal_modes[BasisKey]`` -- :class:`~oracle.fe.ritz.NominalModes` below the cut-off;
* ``static_bases[StaticBasisKey]`` -- :class:`~oracle.fe.static_basis.StaticBasis`;
* ``mass_norm`` -- Frobenius norm of ``M`` [kg];
* ``rotor_schur`` -- the rotor block of the condensed contact stiffness [N/m];
* ``static_blocks`` -- :class:`~oracle.fe.contact.StaticBlocks`: the pad block of the static
  stiffness's fixed part and the index arrays of the condensation (rebuilt after :meth:`ModelCache.restore`);
* ``rotor_compliance`` -- the inverse of ``rotor_schur`` [m/N] (recomputed after a restore);
* ``pad_elimination`` -- :class:`~oracle.fe.contact.PadElimination`: the elimination order of
  the pad block's condensation;
* ``warm_keys`` -- digests of the warm-up settings (:func:`oracle.fe.realisation.warm_up`) this
  cache already holds, restored or computed (kept by the on-disk warm cache of ``uqbrake``).

The cache grows by one entry per cut-off and shift asked for (a study uses one), so it is
bounded by the number of distinct settings of a process. Cached values are never changed in
place; same inputs give the same bits whether a value was computed now or earlier.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp

from oracle.cea.realmodes import ModalBasis
from oracle.factorize import Factor
from oracle.fe.ritz import NominalModes
from oracle.fe.static_basis import StaticBasis

__all__ = ["BasisKey", "StaticBasisKey", "NominalSolve", "ModelCache"]


@dataclass(frozen=True)
class BasisKey:
    """Cut-off and shift of a real-mode basis, rounded to 1e-6 Hz so equal settings share an entry.

    Attributes
    ----------
    fcut_hz : float [Hz]
        Highest frequency of the real modes kept.
    shift_hz : float [Hz]
        Shift of the shift-invert eigensolver (``cea.shift``).
    """

    fcut_hz: float
    shift_hz: float

    @classmethod
    def of(cls, fcut_hz: float, shift_hz: float) -> "BasisKey":
        """The key of a cut-off and shift [Hz] (each rounded to 6 decimals)."""
        return cls(round(fcut_hz, 6), round(shift_hz, 6))


@dataclass(frozen=True)
class StaticBasisKey:
    """Settings of a fixed static basis (:func:`oracle.fe.static_basis.build_static_basis`).

    Attributes
    ----------
    basis : BasisKey
        Cut-off and shift of its nominal modes.
    rank_tol : float [-]
        Relative rank cut of the corrections.
    enrich : tuple of str
        Second-order terms (``()``, or some of ``"lining"``, ``"mass"``).
    """

    basis: BasisKey
    rank_tol: float
    enrich: tuple[str, ...]


@dataclass(frozen=True)
class NominalSolve:
    """The nominal realisation (flat lining, nominal parameters) solved once per model and cut-off.

    Attributes
    ----------
    K0 : csr_matrix, shape (n_free, n_free) [N/m]
        Its symmetric stiffness (elastic, springs and flat-lining contact).
    modes : ModalBasis
        Its real modes as grown by the eigensolver until one lies above the cut-off (the nominal
        basis keeps those below it).
    factor : Factor or None
        Factor of ``K0 - s M`` (``s`` from the shift); ``None`` after :meth:`ModelCache.restore`
        (a CHOLMOD factor does not pickle), then recomputed where needed.
    """

    K0: sp.csr_matrix
    modes: ModalBasis
    factor: Factor | None


@dataclass(eq=False)
class ModelCache:
    """The per-model cache of a :class:`~oracle.fe.model.BrakeModel` (module docstring).

    Attributes
    ----------
    start_size : dict of BasisKey -> int
        Modes to request first for a realisation's basis: 1.25 x the nominal count below the
        cut-off, plus 8 (:func:`oracle.fe.realisation.evaluate`).
    nominal_solve : dict of BasisKey -> NominalSolve
    nominal_modes : dict of BasisKey -> NominalModes
    static_bases : dict of StaticBasisKey -> StaticBasis
    mass_norm : float or None [kg]
        :math:`\\|M\\|_F`.
    rotor_schur : ndarray or None, shape (n_pairs, n_pairs) [N/m]
        The rotor's static stiffness condensed on the rotor contact DOFs
        (:func:`oracle.fe.contact.condensed_stiffness`).
    static_blocks : oracle.fe.contact.StaticBlocks or None
    rotor_compliance : ndarray or None, shape (n_pairs, n_pairs) [m/N]
    pad_elimination : oracle.fe.contact.PadElimination or None
    warm_keys : set of str
        Settings digests whose warm-up this cache holds.
    """

    start_size: dict[BasisKey, int] = field(default_factory=dict)
    nominal_solve: dict[BasisKey, NominalSolve] = field(default_factory=dict)
    nominal_modes: dict[BasisKey, NominalModes] = field(default_factory=dict)
    static_bases: dict[StaticBasisKey, StaticBasis] = field(default_factory=dict)
    mass_norm: float | None = None
    rotor_schur: np.ndarray | None = None
    static_blocks: object | None = None
    rotor_compliance: np.ndarray | None = None
    pad_elimination: object | None = None
    warm_keys: set[str] = field(default_factory=set)

    def clear(self) -> None:
        """Forget every cached value."""
        for slot in (self.start_size, self.nominal_solve, self.nominal_modes, self.static_bases, self.warm_keys):
            slot.clear()
        self.mass_norm = None
        self.rotor_schur = None
        self.static_blocks = None
        self.rotor_compliance = None
        self.pad_elimination = None

    def portable(self) -> dict:
        """Every slot in a picklable, realisation-independent form (factors left out), for :meth:`restore`.

        The nominal modes (``nominal_modes``) are left out: they hold a factor, and are rebuilt
        from ``nominal_solve`` (one factorisation) when a nominal basis needs them. Static bases are
        kept whole; a caller that writes them to disk may store their ``T`` apart (it is the one
        tall array) and put it back before :meth:`restore`.

        Returns
        -------
        dict
            ``{"start_size": {BasisKey: int}, "nominal_solve": {BasisKey: NominalSolve},
            "static_bases": {StaticBasisKey: StaticBasis}, "mass_norm": float or None,
            "rotor_schur": ndarray or None, "pad_elimination": PadElimination or None}``.
        """
        return {"start_size": dict(self.start_size),
                "nominal_solve": {k: replace(v, factor=None) for k, v in self.nominal_solve.items()},
                "static_bases": dict(self.static_bases), "mass_norm": self.mass_norm,
                "rotor_schur": self.rotor_schur, "pad_elimination": self.pad_elimination}

    def restore(self, portable: dict) -> None:
        """Take the entries of :meth:`portable` (the same model's): nothing in it is recomputed.

        Older portable forms with only ``start_size`` and ``nominal_solve`` are taken as well.
        """
        self.start_size.update(portable["start_size"])
        self.nominal_solve.update(portable["nominal_solve"])
        self.static_bases.update(portable.get("static_bases", {}))
        if portable.get("mass_norm") is not None:
            self.mass_norm = portable["mass_norm"]
        if portable.get("rotor_schur") is not None:
            self.rotor_schur = portable["rotor_schur"]
        if portable.get("pad_elimination") is not None:
            self.pad_elimination = portable["pad_elimination"]

    def slots(self) -> dict:
        """How many entries each slot holds (0 or 1 for the scalar ones), for logs and tests."""
        return {"start_size": len(self.start_size), "nominal_solve": len(self.nominal_solve),
                "nominal_modes": len(self.nominal_modes), "static_bases": len(self.static_bases),
                "mass_norm": int(self.mass_norm is not None), "rotor_schur": int(self.rotor_schur is not None),
                "pad_elimination": int(self.pad_elimination is not None)}
