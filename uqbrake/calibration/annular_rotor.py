"""A cheap test model for calibration: the Kirchhoff annular rotor of :mod:`oracle.lumped.annular_plate`.

The physics (Ritz basis, effect matrices, modal solve, labels, sector stiffness) is in
:mod:`oracle.lumped.annular_plate`; this module declares it to the calibration seam
(:mod:`uqbrake.calibration.model`): parameters, candidate effects and :class:`ModalPrediction`.

Declared parameters: ``E`` (rotor modulus) and ``rho`` (rotor density). Candidate effects (off by
default), each acting on its own pattern of modes:

``thermal_gradient`` [K]
    rim hotter than the hat by :math:`\\Delta T` (linear in :math:`r`), modulus
    :math:`E(1-\\alpha_E \\Delta T\\,\\xi)`, :math:`\\xi = (r-r_i)/(r_o-r_i)`: softens modes that bend the
    rim most (high nodal-diameter modes).
``hat_compliance`` [-]
    hat springs divided by :math:`1+c`: lowers modes that move the inner edge (low m, nodal circles).
``added_mass`` [kg]
    point mass at :math:`(r_o, \\pi)` (balance weight): lowers cos modes by their amplitude there,
    leaves sin modes (nodal there) untouched.
``lining_pressure`` [MPa]
    pad stiffness :math:`k_p(1+\\beta p)`: raises pad-coupled (cos) modes.
``rotation_speed`` [rad/s]
    centrifugal stiffening by the membrane stresses of a free spinning annulus
    (:math:`\\propto\\rho\\Omega^2`): raises low-order modes most (geometric stiffness ∝ wavenumber²
    against bending ∝ wavenumber⁴). Rotating frame; gyroscopic splitting is not modelled.

Labels are ``"(m,n)"``: m the dominant harmonic (mass-weighted), n the rank of the mode among the
modes with the same m and family (the number of nodal circles for a plate with a supported hat edge).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Mapping, Sequence

import numpy as np

from oracle.lumped import annular_plate as plate_physics
from oracle.lumped.annular_plate import (AnnularPlate, PlateCondition, frequency_derivative, harmonic_labels,
                                         plate_matrices, plate_modes, stiffness_and_mass,
                                         stiffness_and_mass_derivative)

from uqbrake.calibration.model import CandidateEffect, ModalPrediction, Parameter, full_theta

__all__ = ["AnnularRotorModel", "sector_stiffness"]

#: calibration names -> fields of oracle.lumped.annular_plate.PlateCondition
_CONDITION = {"E": "modulus", "rho": "density", "thermal_gradient": "thermal_gradient",
              "hat_compliance": "hat_compliance", "added_mass": "added_mass", "lining_pressure": "lining_pressure",
              "rotation_speed": "rotation_speed"}


@dataclass(frozen=True)
class AnnularRotorModel:
    """Annular Kirchhoff rotor on a spring hat with one pad; see the module docstring.

    Parameters
    ----------
    inner_radius, outer_radius, thickness : float [m]
    modulus : float [Pa]
        Nominal E (also the nominal of the declared parameter ``E``).
    density : float [kg/m^3]
    poisson : float [-]
    hat_k_t : float [N/m^2]
        Translational hat spring per unit length of the inner edge.
    hat_k_r : float [N m / (rad m)]
        Rotational hat spring per unit length.
    pad_k : float [N/m^3]
        Pad (Winkler) stiffness per unit area at zero pressure.
    pad_r_inner : float [m]
    pad_half_angle : float [rad]
    pressure_beta : float [1/MPa]
        Relative pad stiffening per MPa of the ``lining_pressure`` effect.
    alpha_E : float [1/K]
        Temperature coefficient of the modulus for ``thermal_gradient``.
    mass_radius, mass_angle : float [m], [rad]
        Position of the ``added_mass`` point mass.
    max_harmonic : int
        Highest nodal-diameter count m in the basis.
    n_radial : int
        Radial polynomials per harmonic.
    fmax_hz : float [Hz]
        Modes above are not returned.
    extra_k, extra_m : ndarray, shape (n_dof, n_dof), optional
        A modification outside the candidate library, added to K and M (Ritz coordinates; see
        :func:`sector_stiffness`).
    """

    inner_radius: float = 0.085
    outer_radius: float = 0.165
    thickness: float = 0.013
    modulus: float = 115e9
    density: float = 7200.0
    poisson: float = 0.26
    hat_k_t: float = 2e9
    hat_k_r: float = 1e6
    pad_k: float = 3e9
    pad_r_inner: float = 0.118
    pad_half_angle: float = 0.35
    pressure_beta: float = 0.25
    alpha_E: float = 3.5e-4
    mass_radius: float = 0.16
    mass_angle: float = math.pi
    max_harmonic: int = 10
    n_radial: int = 5
    fmax_hz: float = 10_000.0
    extra_k: np.ndarray | None = field(default=None, repr=False, compare=False)
    extra_m: np.ndarray | None = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        plate = AnnularPlate(
            inner_radius=self.inner_radius, outer_radius=self.outer_radius, thickness=self.thickness,
            modulus=self.modulus, density=self.density, poisson=self.poisson, hat_k_t=self.hat_k_t,
            hat_k_r=self.hat_k_r, pad_k=self.pad_k, pad_r_inner=self.pad_r_inner, pad_half_angle=self.pad_half_angle,
            mass_radius=self.mass_radius, mass_angle=self.mass_angle, alpha_E=self.alpha_E,
            pressure_beta=self.pressure_beta, max_harmonic=self.max_harmonic, n_radial=self.n_radial)
        # derived from the fields above (a copy with other fields gets its own)
        object.__setattr__(self, "_plate", plate)
        object.__setattr__(self, "_mats", plate_matrices(plate))
        n = self.n_dof
        for name in ("extra_k", "extra_m"):
            a = getattr(self, name)
            if a is not None and np.shape(a) != (n, n):
                raise ValueError(f"{name} must be ({n}, {n}), got {np.shape(a)}")

    # ------------------------------------------------------------------ declared interface
    @property
    def parameters(self) -> tuple:
        return (
            Parameter("E", self.modulus, 0.6 * self.modulus, 1.5 * self.modulus, "log", "Pa", "rotor Young's modulus"),
            Parameter("rho", self.density, 0.85 * self.density, 1.15 * self.density, "log", "kg/m^3", "rotor density"),
        )

    @property
    def candidates(self) -> tuple:
        return (
            CandidateEffect("thermal_gradient", 0.0, 0.0, 500.0, 150.0, "K",
                            "rim-to-hat temperature difference, linear in r, softening E"),
            CandidateEffect("hat_compliance", 0.0, 0.0, 20.0, 1.0, "-",
                            "hat/mounting springs divided by 1 + c"),
            CandidateEffect("added_mass", 0.0, 0.0, 0.5, 0.1, "kg",
                            "point mass on the rim opposite the pad (balance weight, sensor ring)"),
            CandidateEffect("lining_pressure", 0.0, 0.0, 15.0, 4.0, "MPa",
                            "contact-pressure-dependent lining stiffness k_p (1 + beta p)"),
            CandidateEffect("rotation_speed", 0.0, 0.0, 600.0, 200.0, "rad/s",
                            "centrifugal stiffening of the spinning rotor"),
        )

    @property
    def plate(self) -> AnnularPlate:
        """The plate physics of this model (:class:`oracle.lumped.annular_plate.AnnularPlate`)."""
        return self._plate

    @property
    def harmonics(self) -> tuple:
        """(m, family) of each harmonic block, family 'cos' or 'sin'."""
        return self._plate.harmonics

    @property
    def n_dof(self) -> int:
        return self._plate.n_dof

    @property
    def observation_points(self) -> np.ndarray:
        """Coordinates (n_obs, 3) [m] of the observation points (3 radii x 24 angles, z = 0)."""
        return self._mats.obs_xyz

    @property
    def observation_directions(self) -> np.ndarray:
        """Unit directions (n_obs, 3) of the observed displacement (out of plane, +z)."""
        return np.tile([0.0, 0.0, 1.0], (self.observation_points.shape[0], 1))

    def modified(self, extra_k=None, extra_m=None) -> "AnnularRotorModel":
        """A copy with ``extra_k`` / ``extra_m`` added to K / M (a change outside the library)."""
        return replace(self, extra_k=extra_k, extra_m=extra_m)

    # ------------------------------------------------------------------ matrices and derivatives
    def _condition(self, theta: Mapping[str, float] | None) -> PlateCondition:
        t = full_theta(self, theta)
        return PlateCondition(**{field_name: t[name] for name, field_name in _CONDITION.items()})

    def matrices(self, theta: Mapping[str, float] | None = None):
        """Stiffness and mass, dense (n_dof, n_dof) [N/m], [kg], in Ritz coordinates."""
        K, M = stiffness_and_mass(self._plate, self._mats, self._condition(theta))
        if self.extra_k is not None:
            K = K + self.extra_k
        if self.extra_m is not None:
            M = M + self.extra_m
        return K, M

    def matrix_derivatives(self, theta: Mapping[str, float], name: str):
        """``(dK/dtheta_name, dM/dtheta_name)``; ``None`` for a zero matrix."""
        cond = self._condition(theta)
        if name not in _CONDITION:
            raise KeyError(f"unknown parameter {name!r}; known: {sorted(_CONDITION)}")
        return stiffness_and_mass_derivative(self._plate, self._mats, cond, _CONDITION[name])

    # ------------------------------------------------------------------ modes
    def modes(self, theta: Mapping[str, float] | None = None):
        """Eigen-solution: (freq_hz (n,), mass-normalised vectors (n_dof, n), labels, families).

        Modes up to ``fmax_hz``, ascending.
        """
        K, M = self.matrices(theta)
        f, vec = plate_modes(K, M, self._mats.family, self.fmax_hz)
        labels, families = harmonic_labels(self._plate, self._mats, vec)
        return f, vec, labels, families

    def __call__(self, theta: Mapping[str, float] | None = None) -> ModalPrediction:
        f, vec, labels, families = self.modes(theta)
        return ModalPrediction(f, labels, self._mats.Bobs @ vec, families)

    def frequency_sensitivities(self, theta: Mapping[str, float], names: Sequence[str]) -> np.ndarray:
        """Exact ``d f_i / d theta_j`` [Hz per unit], shape (n_modes, len(names)).

        :math:`df/d\\theta = \\phi^T(dK - \\lambda dM)\\phi / (8\\pi^2 f)` with :math:`\\phi` mass-normalised.
        """
        f, vec, _, _ = self.modes(theta)
        out = np.zeros((f.size, len(names)))
        for j, name in enumerate(names):
            out[:, j] = frequency_derivative(f, vec, *self.matrix_derivatives(theta, name))
        return out


def sector_stiffness(model: AnnularRotorModel, *, factor: float, theta_range: tuple[float, float],
                     radius_range: tuple[float, float] | None = None, mirror: bool = True) -> np.ndarray:
    """Stiffness change (n_dof, n_dof) of scaling the bending stiffness of one sector of the rotor.

    A local modification outside the candidate library (a crack, a casting flaw, a stiff rib): the
    plate energy over ``theta_range`` [rad] (and its mirror image about theta = 0 when ``mirror``,
    which keeps the model's symmetry) times ``factor - 1``
    (:func:`oracle.lumped.annular_plate.sector_stiffness`).
    """
    return plate_physics.sector_stiffness(model.plate, factor=factor, theta_range=theta_range,
                                          radius_range=radius_range, mirror=mirror)
