"""The FE brake oracle (:mod:`oracle.fe`) as a calibration model: real modes of the assembled brake.

A modal test of the brake at rest sees the real modes of :math:`(K, M)` with
:math:`K = K_{el} + K_{lining}(E_x, E_z, G_{xz}) + K_c` (contact at the clamping ``pressure``);
friction, which only acts while sliding, is left out. Declared parameters and candidate effects
enter as modifications of the exported matrices (free DOFs):

.. math::

    K(\\theta) &= K_0(E_z) + (s_K - 1) K_r - s_K\\,\\alpha_E \\Delta T\\, K_r^{\\xi}
                 - s_K\\, c_f\\, K_{fl} + (s_a - 1) K_{ab} + \\Big(\\frac{1}{1 + \\eta} - 1\\Big) K_{pf}
                 - s_\\rho (s\\Omega_0)^2 M_{xy},\\\\
    M(\\theta) &= M_0 + (s_\\rho - 1) M_r + m_a\\, P_a + \\Delta m_c\\, P_c,\\\\
    G(\\theta) &= s_\\rho\\, s\\Omega_0\\, G_1,

with

- :math:`K_r, M_r` the rotor-rotor blocks of the fixed elastic stiffness and of the mass (the
  rotor's own elements: its mounting is a clamp, so that block holds no spring);
- :math:`K_r^{\\xi}` the same entries weighted by the mean normalised radius
  :math:`\\xi = (r - r_{ring,i}) / (r_o - r_{ring,i})` (clipped to [0, 1]) of their two nodes (a
  radial modulus gradient at nodal resolution);
- :math:`K_{fl}` the stiffness of the hat-flange elements that carry the bolt-circle clamp
  (:func:`~oracle.fe.effects.flange_stiffness`);
- :math:`K_{ab}` the abutment clip springs between backplate ears and bracket
  (:func:`~oracle.fe.effects.abutment_springs`);
- :math:`K_{pf}` the piston and finger springs between the pad back faces and the calliper
  (:func:`~oracle.fe.effects.calliper_springs`); a shim layer of compliance
  :math:`\\eta` times theirs in series scales them by :math:`1/(1+\\eta)`;
- :math:`P_a` three unit masses at the rotor node nearest the added-mass position, :math:`P_c` the
  lumped calliper's mass matrix per kg (translations and, for the rigid calliper, its rotary inertia
  at the same radii of gyration);
- :math:`G_1` and :math:`M_{xy}` the rotor's gyroscopic matrix at unit spin and its in-plane mass
  (:mod:`oracle.fe.rotation`): the rotor spinning at :math:`\\Omega = s\\Omega_0`,
  :math:`\\Omega_0 = V/R` the study's spin [rad/s] (``spin_rate``), adds Coriolis coupling and spin
  softening (not the centrifugal stress stiffening; see that module). With :math:`s \\ne 0` the modes
  are those of :math:`M\\ddot u + G\\dot u + Ku = 0` (complex shapes, real frequencies).

Declared parameters: ``rotor_stiffness_scale`` :math:`s_K`, ``rotor_density_scale``
:math:`s_\\rho`, ``E_z`` (lining normal modulus) [Pa]. Candidate effects (all off by default):

======================  ========================  ===  ==============================================
name                    symbol                    off  physics
======================  ========================  ===  ==============================================
``thermal_gradient``    :math:`\\Delta T` [K]     0    friction ring hotter than the hat (radial)
``added_mass``          :math:`m_a` [kg]          0    point mass on the outboard rim
``mount_compliance``    :math:`c_f` [-]           0    flange stiffness loss: bolted-joint compliance
``abutment_stiffness``  :math:`s_a` [-]           1    abutment clip stiffness factor
``shim_compliance``     :math:`\\eta` [-]         0    shim between backplates and piston/fingers
``calliper_mass``       :math:`\\Delta m_c` [kg]  0    calliper mass error
``rotor_rotation``      :math:`s` [-]             0    rotor spin :math:`s\\Omega_0`: gyroscopic + spin softening
``calliper_modulus``    :math:`s_C` [-]           1    FE calliper's modulus factor (``calliper.model = "fe"``)
``bracket_modulus``     :math:`s_B` [-]           1    FE bracket's modulus factor (idem)
``pin_stiffness``       :math:`s_p` [-]           1    guide-pin spring factor (idem)
``knuckle_stiffness``   :math:`s_k` [-]           1    knuckle-mount spring factor (idem)
======================  ========================  ===  ==============================================

The last four enter as :math:`(s - 1)` times the FE calliper's or bracket's elastic stiffness, the
guide-pin springs or the mount springs (:func:`oracle.fe.design.design_matrices`) and are declared
only for a model with the FE calliper and bracket; the rigid brake's library is the first seven.

Sensitivities are exact, :math:`d\\lambda/d\\theta = \\phi^T(dK/d\\theta - \\lambda\\, dM/d\\theta)\\phi`
(mass-normalised :math:`\\phi`; with rotation the gyroscopic form of
:func:`oracle.fe.rotation.frequency_derivative`), for every matrix parameter (``shim_compliance`` by the chain rule
:math:`dK/d\\eta = -K_{pf}/(1+\\eta)^2`); ``E_z`` enters through the lining only, with
:math:`dK = \\sum_k c_k'(E_z) K_{lining,k}` with the five Voigt coefficients :math:`c_k` of the
lining differentiated by a central difference of those scalars (the contact stiffness, which the
constructor checks to be independent of ``E_z``, drops out).

``basis="ritz"`` replaces the sparse eigensolve by a Rayleigh-Ritz projection on a fixed basis:
the nominal real modes plus the static corrections :math:`K_0^{-1} D X_0` of every parameter
direction :math:`D` above (:math:`G_1` and :math:`M_{xy}` included), mass-orthonormalised.
Eigenvalues are then exact for the projected model (and its sensitivities exact for it); its error
against the full eigensolve is second order in the parameter change and is measured by the tests.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Mapping, Sequence

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from oracle.fe import effects as fe_effects, rotation as fe_rotation
from uqbrake.calibration.model import CandidateEffect, ModalPrediction, Parameter, full_theta

__all__ = ["FEBrakeCalibrationModel", "HOUSING_CANDIDATES"]

#: design part -> (matrix name, candidate effect) of the FE calliper and bracket: each a factor
#: (off 1) on its stiffness, declared only where the model has them (``calliper.model = "fe"``)
HOUSING_CANDIDATES = {
    "calliper_stiffness": ("K_cal", "calliper_modulus"),
    "bracket_stiffness": ("K_brk", "bracket_modulus"),
    "pin_stiffness": ("K_pin", "pin_stiffness"),
    "mount_stiffness": ("K_mnt", "knuckle_stiffness"),
}
_HOUSING_TEXT = {
    "calliper_modulus": "factor on the FE calliper's Young's modulus",
    "bracket_modulus": "factor on the FE bracket's Young's modulus",
    "pin_stiffness": "factor on the guide-pin springs between calliper and bracket",
    "knuckle_stiffness": "factor on the bracket's mount to the knuckle",
}

_TWO_PI = 2.0 * math.pi


class FEBrakeCalibrationModel:
    """Calibration view of :func:`oracle.fe.build_model` (see the module docstring).

    Parameters
    ----------
    spec : str, path or BrakeSpec, optional
        FE brake spec (default: ``oracle/fe/default_brake.toml``).
    level : str, optional
        Mesh level (``"coarse"``, ``"default"``, ``"fine"``) overriding the spec's.
    n_modes : int
        Real modes computed per evaluation.
    fmax_hz : float [Hz]
        Modes above are not returned.
    alpha_E : float [1/K]
        Temperature coefficient of the rotor modulus for ``thermal_gradient``.
    mass_position : tuple of float [m]
        Where the ``added_mass`` candidate sits (snapped to the nearest rotor node).
    basis : {"full", "ritz"}
        Sparse eigensolve per evaluation, or Rayleigh-Ritz on a fixed enriched basis (module docstring).
    n_ritz : int, optional
        Nominal modes in the Ritz basis (default ``n_modes + 8``).
    brake_model : oracle.fe.BrakeModel, optional
        An already built model to reuse (``spec`` and ``level`` are then ignored).
    extra_k : sparse matrix, shape (n_free, n_free), optional
        A stiffness change [N/m] outside the candidate library, added to the fixed stiffness of every
        evaluation (the "truth" of a synthetic test, e.g.
        :func:`~oracle.fe.effects.ring_sector_stiffness`); no parameter touches it.
    """

    def __init__(self, spec=None, *, level: str | None = "coarse", n_modes: int = 40, fmax_hz: float = 10_000.0,
                 alpha_E: float = 3.5e-4, mass_position: tuple | None = None, basis: str = "full",
                 n_ritz: int | None = None, brake_model=None, extra_k=None):
        from oracle.fe import BrakeSpec, build_model, load_spec

        if basis not in ("full", "ritz"):
            raise ValueError(f"basis must be 'full' or 'ritz', got {basis!r}")
        if brake_model is not None:
            self.spec, self.model = brake_model.spec, brake_model
        else:
            self.spec = spec if isinstance(spec, BrakeSpec) else load_spec(spec, level=level)
            self.model = build_model(self.spec)
        self.n_modes = int(n_modes)
        self.fmax_hz = float(fmax_hz)
        self.alpha_E = float(alpha_E)
        self.basis = basis
        m = self.model
        s = self.spec
        node = m.free // 3
        self._K_r = fe_effects.component_block(m, m.K_fixed, 0)
        self._M_r = fe_effects.component_block(m, m.M, 0)
        r = np.hypot(m.coords[node, 0], m.coords[node, 1])
        r_in, r_out = s["rotor.ring_inner_radius"], s["rotor.outer_radius"]
        xi = np.clip((r - r_in) / (r_out - r_in), 0.0, 1.0)
        Kc = self._K_r.tocoo()
        self._K_rxi = sp.csr_matrix((Kc.data * 0.5 * (xi[Kc.row] + xi[Kc.col]), (Kc.row, Kc.col)), shape=Kc.shape)
        pos = np.asarray(mass_position if mass_position is not None
                         else (-0.98 * r_out, 0.0, s["rotor.ring_thickness"]))
        rotor_nodes = np.unique(node[m.node_component[node] == 0])
        nearest = rotor_nodes[np.argmin(np.linalg.norm(m.coords[rotor_nodes] - pos, axis=1))]
        dofs = m.free_index(3 * nearest + np.arange(3))
        dofs = dofs[dofs >= 0]
        self._P_a = sp.csr_matrix((np.ones(dofs.size), (dofs, dofs)), shape=(m.n_dof, m.n_dof))
        self.mass_node = int(nearest)
        self._K_fc = self._fixed_plus_contact()
        if extra_k is not None:
            if extra_k.shape != self._K_fc.shape:
                raise ValueError(f"extra_k must have shape {self._K_fc.shape}, got {extra_k.shape}")
            self._K_fc = sp.csr_matrix(self._K_fc + extra_k)
        self._K_fl = fe_effects.flange_stiffness(m)
        self._K_ab = fe_effects.abutment_springs(m)
        self._K_pf = fe_effects.calliper_springs(m)
        self._P_c = fe_effects.lumped_mass(m, "calliper")
        #: the FE calliper's and bracket's parts (``calliper.model = "fe"``): their elastic
        #: stiffness, the guide pins and the knuckle mount; empty for the rigid bodies
        self._housing_parts = {}
        if getattr(m, "housing", None) is not None:
            from oracle.fe.design import design_matrices

            dm = design_matrices(m, ["calliper_stiffness", "bracket_stiffness", "pin_stiffness", "mount_stiffness"])
            self._housing_parts = {HOUSING_CANDIDATES[name][0]: K for name, (_, K) in dm.items()}
        #: the study's rotor spin Omega_0 = V / R [rad/s] (signed); rotor_rotation multiplies it
        self.spin_rate = fe_rotation.study_spin_rate(s)
        self._G_1 = fe_rotation.gyroscopic_matrix(m, self._M_r)
        self._M_xy = fe_rotation.in_plane_mass(m, self._M_r)
        obs = m.observation_dofs
        self._obs = obs
        onode = m.free[obs] // 3
        self.observation_points = m.coords[onode]
        d = np.zeros((obs.size, 3))
        d[np.arange(obs.size), m.free[obs] % 3] = 1.0
        self.observation_directions = d
        self._cache: OrderedDict = OrderedDict()
        self._pred_cache: OrderedDict = OrderedDict()
        self._ritz = None
        if basis == "ritz":
            self._ritz = self._ritz_basis(int(n_ritz) if n_ritz is not None else self.n_modes + 8)

    def _fixed_plus_contact(self, rel_tol: float = 1e-9):
        """``K_fixed + K_c`` from the oracle's realisation matrices, checked independent of ``E_z``."""
        from oracle.fe import realisation_matrices

        m = self.model
        parts = []
        for factor in (1.0, 2.0):
            E_z = factor * float(self.spec["pads.lining.E_z"])
            K = realisation_matrices(m, {"E_z": E_z})["K"]
            for ck, Kk in zip(self._lining_coefficients(E_z), m.K_lining, strict=True):
                K = K - ck * Kk
            parts.append(sp.csr_matrix(K))
        err = abs(parts[1] - parts[0]).max() / abs(parts[0]).max()
        if err > rel_tol:
            raise RuntimeError(
                f"the oracle's contact stiffness changes with E_z (relative {err:.3g} > {rel_tol}); "
                "this adapter assumes it does not")
        return parts[0]

    # ---------------------------------------------------------------- interface
    @property
    def parameters(self) -> tuple:
        Ez = float(self.spec["pads.lining.E_z"])
        return (
            Parameter("rotor_stiffness_scale", 1.0, 0.7, 1.4, "log", "-", "rotor modulus factor"),
            Parameter("rotor_density_scale", 1.0, 0.85, 1.15, "log", "-", "rotor density factor"),
            Parameter("E_z", Ez, 0.2 * Ez, 5.0 * Ez, "log", "Pa", "lining normal modulus"),
        )

    @property
    def candidates(self) -> tuple:
        mc = float(self.spec["calliper.mass"])
        return (
            CandidateEffect("thermal_gradient", 0.0, 0.0, 500.0, 150.0, "K",
                            "friction-ring temperature above the hat, linear in r, softening the rotor"),
            CandidateEffect("added_mass", 0.0, 0.0, 0.5, 0.1, "kg", "point mass on the outboard rim"),
            CandidateEffect("mount_compliance", 0.0, 0.0, 0.95, 0.5, "-",
                            "fractional stiffness loss of the hat flange at the bolt-circle clamp "
                            "(mounting compliance)"),
            CandidateEffect("abutment_stiffness", 1.0, 0.05, 10.0, 3.0, "-",
                            "factor on the abutment clip springs between backplate ears and bracket"),
            CandidateEffect("shim_compliance", 0.0, 0.0, 5.0, 1.0, "-",
                            "shim in series with piston and fingers, compliance relative to theirs"),
            CandidateEffect("calliper_mass", 0.0, -0.5 * mc, mc, 0.5, "kg", "calliper mass error"),
            CandidateEffect("rotor_rotation", 0.0, 0.0, 400.0, 200.0, "-",
                            f"rotor spin as a factor of the study's {abs(self.spin_rate):.4g} rad/s (V/R): "
                            "gyroscopic coupling and spin softening of the rotor"),
            *(CandidateEffect(effect, 1.0, 0.2, 5.0, 2.0, "-", _HOUSING_TEXT[effect])
              for _part, effect in self._housing_effects()),
        )

    def _housing_effects(self) -> list:
        """``(matrix name, candidate effect)`` of the FE calliper and bracket (empty when rigid)."""
        return [pair for pair in HOUSING_CANDIDATES.values() if pair[0] in self._housing_parts]

    def _lining_coefficients(self, E_z: float) -> np.ndarray:
        """Voigt coefficients (5,) [Pa] of the lining at ``E_z`` (the spec's ``E_x``, ``G_xz``, Poisson ratios)."""
        from oracle.fe.materials import voigt_coefficients
        from oracle.fe.model import lining_D

        s = self.spec
        return voigt_coefficients(lining_D(s["pads.lining.E_x"], float(E_z), s["pads.lining.G_xz"],
                                           s["pads.lining.nu_xy"], s["pads.lining.nu_zx"]))

    def _lining_dcoefficients(self, E_z: float) -> np.ndarray:
        """``d c / d E_z`` (5,) [-]: central difference of the scalar coefficients (error ~1e-10 relative)."""
        h = 1e-5 * float(E_z)
        return (self._lining_coefficients(E_z + h) - self._lining_coefficients(E_z - h)) / (2.0 * h)

    def _base(self, E_z: float):
        """``K_fixed + K_c + K_lining(E_z)`` [N/m]: the oracle's realisation stiffness at rest.

        The contact stiffness ``K_c`` is taken once at the nominal ``E_z`` (the constructor checks
        that the oracle's contact stiffness does not change with ``E_z``)."""
        c = self._lining_coefficients(E_z)
        K = self._K_fc
        for ck, Kk in zip(c, self.model.K_lining, strict=True):
            K = K + ck * Kk
        return sp.csr_matrix(K)

    def _terms(self, t: Mapping[str, float]):
        """``(coefficient, part name)`` lists of the stiffness and mass changes: the module's formula."""
        sK = t["rotor_stiffness_scale"]
        eta = t["shim_compliance"]
        k_terms = [
            (sK - 1.0, "K_r"),
            (-sK * self.alpha_E * t["thermal_gradient"], "K_rxi"),
            (-sK * t["mount_compliance"], "K_fl"),
            (t["abutment_stiffness"] - 1.0, "K_ab"),
            (1.0 / (1.0 + eta) - 1.0, "K_pf"),
            *((t[effect] - 1.0, part) for part, effect in self._housing_effects()),
        ]
        m_terms = [
            (t["rotor_density_scale"] - 1.0, "M_r"),
            (t["added_mass"], "P_a"),
            (t["calliper_mass"], "P_c"),
        ]
        spin = t["rotor_rotation"] * self.spin_rate
        k_terms.append((-t["rotor_density_scale"] * spin**2, "M_xy"))
        return k_terms, m_terms

    def _gyro_coefficient(self, t: Mapping[str, float]) -> float:
        """``G = c G_1`` with ``c = s_rho s Omega_0`` [rad/s]."""
        return t["rotor_density_scale"] * t["rotor_rotation"] * self.spin_rate

    def _parts(self) -> dict:
        """The sparse parts [N/m] or [kg] by name, free DOFs."""
        parts = {"K_r": self._K_r, "K_rxi": self._K_rxi, "K_fl": self._K_fl, "K_ab": self._K_ab,
                 "K_pf": self._K_pf, "M_r": self._M_r, "P_a": self._P_a, "P_c": self._P_c,
                 "M_xy": self._M_xy, "G_1": self._G_1, **self._housing_parts}
        parts.update({f"K_lining{k}": Kk for k, Kk in enumerate(self.model.K_lining)})
        return parts

    def matrices(self, theta: Mapping[str, float] | None = None):
        """``(K, M)`` sparse on the free DOFs [N/m], [kg]."""
        t = full_theta(self, theta)
        k_terms, m_terms = self._terms(t)
        P = self._parts()
        K = self._base(t["E_z"])
        for c, name in k_terms:
            if c != 0.0:
                K = K + c * P[name]
        M = self.model.M
        for c, name in m_terms:
            if c != 0.0:
                M = M + c * P[name]
        return sp.csr_matrix(K), sp.csr_matrix(M)

    def gyroscopic(self, theta: Mapping[str, float] | None = None) -> sp.csr_matrix:
        """Gyroscopic matrix ``G`` [kg/s] on the free DOFs (zero unless ``rotor_rotation`` is on)."""
        return sp.csr_matrix(self._gyro_coefficient(full_theta(self, theta)) * self._G_1)

    def _derivatives(self, t: Mapping[str, float], name: str):
        """``(dK terms, dM terms, dG terms)``: ``(coefficient, part name)`` lists of the derivative
        of the assembled matrices with respect to one parameter."""
        sK, eta, srho = t["rotor_stiffness_scale"], t["shim_compliance"], t["rotor_density_scale"]
        spin = t["rotor_rotation"] * self.spin_rate
        table = {
            "rotor_stiffness_scale": ([(1.0, "K_r"), (-self.alpha_E * t["thermal_gradient"], "K_rxi"),
                                       (-t["mount_compliance"], "K_fl")], [], []),
            "rotor_density_scale": ([(-spin**2, "M_xy")], [(1.0, "M_r")], [(spin, "G_1")]),
            "thermal_gradient": ([(-sK * self.alpha_E, "K_rxi")], [], []),
            "added_mass": ([], [(1.0, "P_a")], []),
            "mount_compliance": ([(-sK, "K_fl")], [], []),
            "abutment_stiffness": ([(1.0, "K_ab")], [], []),
            "shim_compliance": ([(-1.0 / (1.0 + eta) ** 2, "K_pf")], [], []),
            "calliper_mass": ([], [(1.0, "P_c")], []),
            "rotor_rotation": ([(-2.0 * srho * spin * self.spin_rate, "M_xy")], [], [(srho * self.spin_rate, "G_1")]),
            **{effect: ([(1.0, part)], [], []) for part, effect in self._housing_effects()},
        }
        if name == "E_z":
            return [(c, f"K_lining{k}") for k, c in enumerate(self._lining_dcoefficients(t["E_z"]))], [], []
        if name not in table:
            raise KeyError(f"unknown parameter {name!r}")
        return table[name]

    # ---------------------------------------------------------------- Ritz basis
    def _ritz_basis(self, n_ritz: int):
        """M-orthonormal basis: nominal modes and static corrections of every parameter direction."""
        from scipy.sparse.linalg import splu

        from oracle.cea import real_modes

        t0 = full_theta(self)
        K0, M0 = self.matrices(t0)
        b = real_modes(K0, M0, n_ritz)
        X0 = b.vectors
        lu = splu(sp.csc_matrix(K0))
        P = self._parts()
        directions = ["K_r", "K_rxi", "K_fl", "K_ab", "K_pf", "M_r", "P_a", "P_c", "M_xy", "G_1",
                      *(part for part, _ in self._housing_effects())]
        blocks = [X0] + [lu.solve(np.asarray(P[d] @ X0)) for d in directions]
        dK, _, _ = self._derivatives(t0, "E_z")
        blocks.append(lu.solve(np.asarray(sum(c * (P[n] @ X0) for c, n in dK))))
        V = np.hstack(blocks)
        G = V.T @ (M0 @ V)
        w, Q = np.linalg.eigh(0.5 * (G + G.T))
        keep = w > 1e-12 * w.max()
        V = V @ (Q[:, keep] / np.sqrt(w[keep]))
        red = lambda A: V.T @ np.asarray(A @ V)  # noqa: E731
        parts = {name: red(A) for name, A in P.items()}
        parts["K_fc"] = red(self._K_fc)
        parts["M0"] = red(self.model.M)
        MV = np.asarray(self.model.M @ V)
        groups = self.model.dof_group
        group_mass = np.stack([V[groups == g].T @ MV[groups == g] for g in range(int(groups.max()) + 1)])
        return {"V": V, "V_obs": V[self._obs], "parts": parts, "group_mass": group_mass, "n_nominal": int(X0.shape[1])}

    def _ritz_modes(self, t):
        R = self._ritz
        P = R["parts"]
        k_terms, m_terms = self._terms(t)
        c = self._lining_coefficients(t["E_z"])
        Kr = P["K_fc"] + sum(ck * P[f"K_lining{k}"] for k, ck in enumerate(c))
        for ck, name in k_terms:
            if ck != 0.0:
                Kr = Kr + ck * P[name]
        Mr = P["M0"]
        for ck, name in m_terms:
            if ck != 0.0:
                Mr = Mr + ck * P[name]
        n = min(self.n_modes, R["n_nominal"])
        g = self._gyro_coefficient(t)
        if g != 0.0:
            omega, Y = fe_rotation.gyroscopic_modes(0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T), g * P["G_1"], n)
            return omega**2, Y
        w, Y = scipy.linalg.eigh(0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T), subset_by_index=(0, n - 1))
        return w, Y

    def _modes(self, theta):
        """``(f [Hz], X (n_free, k) or None, Y (n_ritz, k) or None)`` at ``theta``, cached: ``X`` for
        the full eigensolve, ``Y`` (Ritz coordinates, ``X = V Y``) for the Ritz basis."""
        t = full_theta(self, theta)
        key = tuple(sorted(t.items()))
        if key in self._cache:
            return self._cache[key]
        Y = None
        if self._ritz is not None:
            omega2, Y = self._ritz_modes(t)
            X = None  # full shapes only where needed (labels, observation points): see __call__
        else:
            from oracle.cea import real_modes

            K, M = self.matrices(t)
            g = self._gyro_coefficient(t)
            if g != 0.0:
                omega, X = fe_rotation.sparse_gyroscopic_modes(K, M, g * self._G_1, self.n_modes)
                omega2 = omega**2
            else:
                basis = real_modes(K, M, self.n_modes)
                omega2, X = basis.omega2, basis.vectors
        f = np.sqrt(np.clip(omega2, 0.0, None)) / _TWO_PI
        keep = f <= self.fmax_hz
        out = (f[keep], None if X is None else X[:, keep], None if Y is None else Y[:, keep])
        self._cache[key] = out
        while len(self._cache) > 8:
            self._cache.popitem(last=False)
        return out

    def _energy_groups(self, X, Y):
        """Dominant :data:`oracle.fe.ENERGY_GROUPS` index of each mode (kinetic energy share, as
        :func:`oracle.fe.realisation.energy_fractions`; in Ritz coordinates with ``Y``)."""
        if Y is None:
            from oracle.fe.realisation import energy_fractions

            return np.argmax(energy_fractions(self.model, X), axis=1)
        Eg = np.real(np.sum(np.conj(Y)[None] * (self._ritz["group_mass"] @ Y), axis=1))
        return np.argmax(Eg, axis=0)

    def _labels(self, X_rotor, comps):
        """``"(m,n)"`` for modes dominated by out-of-plane rotor motion, else the dominant group's
        name with its rank (``"inner_pad#2"``), so that label pairing with a rotor-mode table never
        takes a pad or calliper mode. ``X_rotor`` holds the full shapes of the
        ``rotor_out_of_plane`` modes, in order."""
        try:
            from oracle.fe.modes import rotor_mode_labels
        except ImportError:  # labels not available in this checkout of oracle.fe
            mn = None
        else:
            rotor = [k for k, c in enumerate(comps) if c == "rotor_out_of_plane"]
            mn = dict(zip(rotor, rotor_mode_labels(self.model, X_rotor), strict=True)) if rotor else {}
        out, count = [], {}
        for k, c in enumerate(comps):
            if c == "rotor_out_of_plane" and mn is not None:
                out.append(f"({mn[k][0]},{mn[k][1]})")
            else:
                count[c] = count.get(c, 0) + 1
                out.append(f"{c}#{count[c]}")
        return tuple(out)

    def __call__(self, theta: Mapping[str, float] | None = None) -> ModalPrediction:
        from oracle.fe import ENERGY_GROUPS

        key = tuple(sorted(full_theta(self, theta).items()))
        if key in self._pred_cache:
            return self._pred_cache[key]
        f, X, Y = self._modes(theta)
        comps = tuple(ENERGY_GROUPS[g] for g in self._energy_groups(X, Y))
        rotor = [k for k, c in enumerate(comps) if c == "rotor_out_of_plane"]
        if Y is not None:
            V = self._ritz["V"]
            shapes = self._ritz["V_obs"] @ Y
            X_rotor = V @ Y[:, rotor]  # labels read rotor-dominated modes only
        else:
            shapes, X_rotor = X[self._obs], X[:, rotor]
        out = ModalPrediction(f, self._labels(X_rotor, comps), shapes, comps)
        self._pred_cache[key] = out
        while len(self._pred_cache) > 8:
            self._pred_cache.popitem(last=False)
        return out

    def frequency_sensitivities(self, theta: Mapping[str, float], names: Sequence[str]) -> np.ndarray:
        """``d f / d theta`` [Hz per unit], shape (n_modes, len(names)) (module docstring).

        With ``basis="ritz"`` the quadratic forms are taken in the Ritz space (exact for the
        projected model). With the rotor spinning, the gyroscopic form
        :math:`d\\omega = \\omega\\, x^H(dK - \\omega^2 dM + i\\omega\\, dG)x / (2\\omega^2 - i\\omega\\, x^H G x)`
        (mass-normalised :math:`x`; :func:`oracle.fe.rotation.frequency_derivative`
        with :math:`x^H K x` eliminated by the eigenvalue equation).
        """
        t = full_theta(self, theta)
        f, X, Y = self._modes(t)
        omega = _TWO_PI * f
        lam = omega**2
        if Y is None:
            parts, Z = self._parts(), X
        else:
            parts, Z = self._ritz["parts"], Y
        quad = {}

        def q(name):
            if name not in quad:
                v = np.einsum("ij,ij->j", np.conj(Z), np.asarray(parts[name] @ Z))
                quad[name] = v if np.iscomplexobj(v) else v.astype(complex)
            return quad[name]

        g = self._gyro_coefficient(t)
        den = 2.0 * lam - (np.real(1j * omega * g * q("G_1")) if g != 0.0 else 0.0)
        out = np.zeros((f.size, len(names)))
        for j, name in enumerate(names):
            dK, dM, dG = self._derivatives(t, name)
            num = np.zeros(f.size, complex)
            for c, part in dK:
                if c != 0.0:
                    num += c * q(part)
            for c, part in dM:
                if c != 0.0:
                    num -= lam * c * q(part)
            for c, part in dG:
                if c != 0.0:
                    num += 1j * omega * c * q(part)
            out[:, j] = omega * np.real(num) / den / _TWO_PI
        return out
