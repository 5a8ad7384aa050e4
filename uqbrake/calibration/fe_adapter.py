"""The FE brake oracle (:mod:`oracle.fe`) as a calibration model: real modes of the assembled brake.

A modal test of the brake at rest sees the real modes of :math:`(K, M)` with
:math:`K = K_{el} + K_{lining}(E_x, E_z, G_{xz}) + K_c` (contact at the clamping ``pressure``);
friction, which only acts while sliding, is left out. Rotor parameters enter as modifications of
the exported matrices, restricted to the rotor block of the free DOFs:

.. math::

    K(\\theta) = K_0(E_z) + (s_K - 1) K_r - s_K\\,\\alpha_E \\Delta T\\, K_r^{\\xi},\\qquad
    M(\\theta) = M_0 + (s_\\rho - 1) M_r + m_a\\, P_a,

with :math:`K_r, M_r` the rotor-rotor blocks of the fixed elastic stiffness and of the mass (the
rotor's own elements: its mounting is a clamp, so that block holds no spring),
:math:`K_r^{\\xi}` the same entries weighted by the mean normalised radius
:math:`\\xi = (r - r_{ring,i}) / (r_o - r_{ring,i})` (clipped to [0, 1]) of their two nodes (a
radial modulus gradient at nodal resolution), and :math:`P_a` three unit masses at the rotor node
nearest the added-mass position.

Declared parameters: ``rotor_stiffness_scale`` (rotor modulus factor), ``rotor_density_scale``,
``E_z`` (lining normal modulus) [Pa]. Candidates: ``thermal_gradient`` [K], ``added_mass`` [kg].
Sensitivities are exact for the matrix parameters (:math:`\\phi^T(dK - \\lambda dM)\\phi`) and use a
central difference of the assembled matrices (not of the eigenvalues) for ``E_z``.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from uqbrake.calibration.model import CandidateEffect, ModalPrediction, Parameter, full_theta

__all__ = ["FEBrakeCalibrationModel"]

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
    """

    def __init__(self, spec=None, *, level: str | None = "coarse", n_modes: int = 40, fmax_hz: float = 10_000.0,
                 alpha_E: float = 3.5e-4, mass_position: tuple | None = None):
        from oracle.fe import BrakeSpec, build_model, load_spec

        self.spec = spec if isinstance(spec, BrakeSpec) else load_spec(spec, level=level)
        self.model = build_model(self.spec)
        self.n_modes = int(n_modes)
        self.fmax_hz = float(fmax_hz)
        self.alpha_E = float(alpha_E)
        m = self.model
        s = self.spec
        node = m.free // 3
        self._rotor = np.flatnonzero(m.node_component[node] == 0)
        R = sp.csr_matrix((np.ones(self._rotor.size), (self._rotor, self._rotor)), shape=(m.n_dof, m.n_dof))
        self._K_r = (R @ m.K_fixed @ R).tocsr()
        self._M_r = (R @ m.M @ R).tocsr()
        r = np.hypot(m.coords[node, 0], m.coords[node, 1])
        r_in, r_out = s["rotor.ring_inner_radius"], s["rotor.outer_radius"]
        xi = np.clip((r - r_in) / (r_out - r_in), 0.0, 1.0)
        Kc = self._K_r.tocoo()
        self._K_rxi = sp.csr_matrix((Kc.data * 0.5 * (xi[Kc.row] + xi[Kc.col]), (Kc.row, Kc.col)), shape=Kc.shape)
        pos = np.asarray(mass_position if mass_position is not None else (-0.98 * r_out, 0.0, s["rotor.ring_thickness"]))
        rotor_nodes = np.unique(node[self._rotor])
        nearest = rotor_nodes[np.argmin(np.linalg.norm(m.coords[rotor_nodes] - pos, axis=1))]
        dofs = m.free_index(3 * nearest + np.arange(3))
        dofs = dofs[dofs >= 0]
        self._P_a = sp.csr_matrix((np.ones(dofs.size), (dofs, dofs)), shape=(m.n_dof, m.n_dof))
        self.mass_node = int(nearest)
        obs = m.observation_dofs
        self._obs = obs
        onode = m.free[obs] // 3
        self.observation_points = m.coords[onode]
        d = np.zeros((obs.size, 3))
        d[np.arange(obs.size), m.free[obs] % 3] = 1.0
        self.observation_directions = d
        self._cache: OrderedDict = OrderedDict()
        self._base_cache: OrderedDict = OrderedDict()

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
        return (
            CandidateEffect("thermal_gradient", 0.0, 0.0, 500.0, 150.0, "K",
                            "friction-ring temperature above the hat, linear in r, softening the rotor"),
            CandidateEffect("added_mass", 0.0, 0.0, 0.5, 0.1, "kg", "point mass on the outboard rim"),
        )

    def _base(self, E_z: float):
        key = float(E_z)
        if key in self._base_cache:
            return self._base_cache[key]
        from oracle.fe import realisation_matrices

        K = realisation_matrices(self.model, {"E_z": key})["K"]
        self._base_cache[key] = K
        while len(self._base_cache) > 4:
            self._base_cache.popitem(last=False)
        return K

    def matrices(self, theta: Mapping[str, float] | None = None):
        """``(K, M)`` sparse on the free DOFs [N/m], [kg]."""
        t = full_theta(self, theta)
        sK, sM = t["rotor_stiffness_scale"], t["rotor_density_scale"]
        K = self._base(t["E_z"]) + (sK - 1.0) * self._K_r - sK * self.alpha_E * t["thermal_gradient"] * self._K_rxi
        M = self.model.M + (sM - 1.0) * self._M_r + t["added_mass"] * self._P_a
        return K.tocsr(), M.tocsr()

    def _modes(self, theta):
        t = full_theta(self, theta)
        key = tuple(sorted(t.items()))
        if key in self._cache:
            return self._cache[key]
        from oracle.cea import real_modes

        K, M = self.matrices(t)
        basis = real_modes(K, M, self.n_modes)
        f = np.sqrt(np.clip(basis.omega2, 0.0, None)) / _TWO_PI
        keep = f <= self.fmax_hz
        out = (f[keep], basis.vectors[:, keep])
        self._cache[key] = out
        while len(self._cache) > 8:
            self._cache.popitem(last=False)
        return out

    def _labels(self, X, comps):
        """``"(m,n)"`` for modes dominated by out-of-plane rotor motion, else the dominant group's
        name with its rank (``"inner_pad#2"``), so that label pairing with a rotor-mode table never
        takes a pad or calliper mode."""
        try:
            from oracle.fe.modes import rotor_mode_labels
        except ImportError:  # labels not available in this checkout of oracle.fe
            mn = None
        else:
            mn = rotor_mode_labels(self.model, X)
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
        from oracle.fe.realisation import energy_fractions

        f, X = self._modes(theta)
        groups = energy_fractions(self.model, X)
        comps = tuple(ENERGY_GROUPS[g] for g in np.argmax(groups, axis=1))
        return ModalPrediction(f, self._labels(X, comps), X[self._obs], comps)

    def frequency_sensitivities(self, theta: Mapping[str, float], names: Sequence[str]) -> np.ndarray:
        """``d f / d theta`` [Hz per unit], shape (n_modes, len(names)) (module docstring)."""
        t = full_theta(self, theta)
        f, X = self._modes(t)
        lam = (_TWO_PI * f) ** 2
        out = np.zeros((f.size, len(names)))
        sK = t["rotor_stiffness_scale"]
        for j, name in enumerate(names):
            dK = dM = None
            if name == "rotor_stiffness_scale":
                dK = self._K_r - self.alpha_E * t["thermal_gradient"] * self._K_rxi
            elif name == "rotor_density_scale":
                dM = self._M_r
            elif name == "thermal_gradient":
                dK = -sK * self.alpha_E * self._K_rxi
            elif name == "added_mass":
                dM = self._P_a
            elif name == "E_z":
                h = 1e-4 * t["E_z"]
                dK = (self._base(t["E_z"] + h) - self._base(t["E_z"] - h)) / (2 * h)
            else:
                raise KeyError(f"unknown parameter {name!r}")
            dl = np.zeros(f.size)
            if dK is not None:
                dl += np.einsum("ij,ij->j", X, dK @ X)
            if dM is not None:
                dl -= lam * np.einsum("ij,ij->j", X, dM @ X)
            out[:, j] = dl / (2.0 * _TWO_PI**2 * f)
        return out
