"""A cheap test model for calibration: a Kirchhoff annular rotor on an elastic hat, with one pad.

Transverse displacement of the rotor plate (inner radius :math:`r_i`, outer :math:`r_o`,
thickness :math:`h`) is a Ritz sum of shifted Legendre polynomials in :math:`r` times
:math:`\\cos m\\theta` / :math:`\\sin m\\theta`. The strain energy is Kirchhoff's,

.. math::

    U = \\frac12 \\int D\\,[\\kappa_{rr}^2 + \\kappa_{\\theta\\theta}^2 + 2\\nu\\kappa_{rr}\\kappa_{\\theta\\theta}
        + 2(1-\\nu)\\kappa_{r\\theta}^2]\\,dA,\\quad
    \\kappa_{rr} = w_{,rr},\\ \\kappa_{\\theta\\theta} = \\frac{w_{,r}}{r} + \\frac{w_{,\\theta\\theta}}{r^2},\\
    \\kappa_{r\\theta} = \\frac{w_{,r\\theta}}{r} - \\frac{w_{,\\theta}}{r^2},

with :math:`D = E h^3 / 12(1-\\nu^2)`, integrated by Gauss quadrature in :math:`r` and the uniform
rule in :math:`\\theta` (exact for the trigonometric products). The hat is a ring of translational
and rotational springs at :math:`r_i`; the pad an area of springs (Winkler foundation) on a sector
centred on :math:`\\theta = 0`. Everything is symmetric about :math:`\\theta = 0`, so the cos and
sin families decouple exactly and are solved separately (no arbitrary mixing of doublets).

Matrices are ``K(theta) = sum_j g_j(theta) K_j``, ``M(theta) = sum_j h_j(theta) M_j``, so frequency
sensitivities are exact: :math:`d\\lambda/d\\theta = \\phi^T (dK - \\lambda\\, dM)\\phi` for a
mass-normalised :math:`\\phi`, :math:`\\lambda = (2\\pi f)^2`.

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
import scipy.linalg
from numpy.polynomial import legendre

from uqbrake.calibration.model import CandidateEffect, ModalPrediction, Parameter, full_theta

__all__ = ["AnnularRotorModel", "sector_stiffness"]

_TWO_PI = 2.0 * math.pi


def _radial_basis(r: np.ndarray, n_radial: int, ri: float, ro: float):
    """Shifted Legendre polynomials and their first two r-derivatives, each shape (len(r), n_radial)."""
    vals, d1, d2 = [], [], []
    for k in range(n_radial):
        p = legendre.Legendre.basis(k, domain=[ri, ro])
        vals.append(p(r))
        d1.append(p.deriv(1)(r))
        d2.append(p.deriv(2)(r) if k >= 2 else np.zeros_like(r))
    return np.column_stack(vals), np.column_stack(d1), np.column_stack(d2)


def _harmonics(theta: np.ndarray, harmonics: Sequence[tuple[int, str]]):
    """T, T', T'' for each (m, 'cos'|'sin'), shape (len(theta), n_harmonics)."""
    t, t1, t2 = [], [], []
    for m, fam in harmonics:
        c, s = np.cos(m * theta), np.sin(m * theta)
        if fam == "cos":
            t.append(c), t1.append(-m * s), t2.append(-m * m * c)
        else:
            t.append(s), t1.append(m * c), t2.append(-m * m * s)
    return np.column_stack(t), np.column_stack(t1), np.column_stack(t2)


def _gauss(a: float, b: float, n: int):
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (b - a) * x + 0.5 * (b + a), 0.5 * (b - a) * w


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
        if not 0.0 < self.inner_radius < self.pad_r_inner < self.outer_radius:
            raise ValueError(
                "need 0 < inner_radius < pad_r_inner < outer_radius, got "
                f"{self.inner_radius}, {self.pad_r_inner}, {self.outer_radius}"
            )
        if self.max_harmonic < 1 or self.n_radial < 3:
            raise ValueError(f"need max_harmonic >= 1 and n_radial >= 3, got {self.max_harmonic}, {self.n_radial}")
        object.__setattr__(self, "_mats", self._assemble())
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
    def harmonics(self) -> tuple:
        """(m, family) of each harmonic block, family 'cos' or 'sin'."""
        return tuple([(m, "cos") for m in range(self.max_harmonic + 1)]
                     + [(m, "sin") for m in range(1, self.max_harmonic + 1)])

    @property
    def n_dof(self) -> int:
        return len(self.harmonics) * self.n_radial

    @property
    def observation_points(self) -> np.ndarray:
        """Coordinates (n_obs, 3) [m] of the observation points (3 radii x 24 angles, z = 0)."""
        return self._mats["obs_xyz"]

    @property
    def observation_directions(self) -> np.ndarray:
        """Unit directions (n_obs, 3) of the observed displacement (out of plane, +z)."""
        return np.tile([0.0, 0.0, 1.0], (self.observation_points.shape[0], 1))

    def modified(self, extra_k=None, extra_m=None) -> "AnnularRotorModel":
        """A copy with ``extra_k`` / ``extra_m`` added to K / M (a change outside the library)."""
        return replace(self, extra_k=extra_k, extra_m=extra_m)

    # ------------------------------------------------------------------ assembly
    def _basis_at(self, r, th):
        """Values and derivatives of all basis functions at points (r, th): dict of (n_pts, n_dof)."""
        R, R1, R2 = _radial_basis(r, self.n_radial, self.inner_radius, self.outer_radius)
        T, T1, T2 = _harmonics(th, self.harmonics)
        # dof ordering: harmonic-major, radial-minor
        def outer(a, b):
            return (a[:, :, None] * b[:, None, :]).reshape(a.shape[0], -1)
        return {"w": outer(T, R), "w_r": outer(T, R1), "w_rr": outer(T, R2),
                "w_t": outer(T1, R), "w_tt": outer(T2, R), "w_rt": outer(T1, R1)}

    def _plate(self, r, th, wq, weight):
        b = self._basis_at(r, th)
        rr = r[:, None]
        k_rr = b["w_rr"]
        k_tt = b["w_r"] / rr + b["w_tt"] / rr**2
        k_rt = b["w_rt"] / rr - b["w_t"] / rr**2
        nu = self.poisson
        wd = (wq * weight)[:, None]
        K = (k_rr.T @ (wd * k_rr) + k_tt.T @ (wd * k_tt) + nu * (k_rr.T @ (wd * k_tt) + k_tt.T @ (wd * k_rr))
             + 2 * (1 - nu) * k_rt.T @ (wd * k_rt))
        return K, b

    def _assemble(self) -> dict:
        ri, ro, h, nu = self.inner_radius, self.outer_radius, self.thickness, self.poisson
        n_th = 4 * self.max_harmonic + 8
        th1 = np.arange(n_th) * (_TWO_PI / n_th)
        rg, wr = _gauss(ri, ro, self.n_radial + 10)
        r = np.repeat(rg, n_th)
        th = np.tile(th1, rg.size)
        wq = np.repeat(wr, n_th) * r * (_TWO_PI / n_th)
        D0 = self.modulus * h**3 / (12.0 * (1.0 - nu**2))
        xi = (r - ri) / (ro - ri)
        K0, b = self._plate(r, th, wq, np.full(r.size, D0))
        Kxi, _ = self._plate(r, th, wq, D0 * xi)
        M0 = self.density * h * (b["w"].T @ (wq[:, None] * b["w"]))
        # centrifugal membrane stresses of a free annulus at unit Omega and nominal density [Pa]
        c = (3.0 + nu) / 8.0 * self.density
        s_r = c * (ri**2 + ro**2 - ri**2 * ro**2 / r**2 - r**2)
        s_t = c * (ri**2 + ro**2 + ri**2 * ro**2 / r**2 - (1 + 3 * nu) / (3 + nu) * r**2)
        g_r = b["w_r"]
        g_t = b["w_t"] / r[:, None]
        KG = h * (g_r.T @ ((wq * s_r)[:, None] * g_r) + g_t.T @ ((wq * s_t)[:, None] * g_t))
        # hat springs on the circle r = ri
        bh = self._basis_at(np.full(n_th, ri), th1)
        wl = ri * _TWO_PI / n_th
        Khat = wl * (self.hat_k_t * bh["w"].T @ bh["w"] + self.hat_k_r * bh["w_r"].T @ bh["w_r"])
        # pad: Gauss rule on the sector
        pr, pwr = _gauss(self.pad_r_inner, ro, 8)
        pt, pwt = _gauss(-self.pad_half_angle, self.pad_half_angle, 16)
        prr, ptt = np.repeat(pr, pt.size), np.tile(pt, pr.size)
        pw = np.repeat(pwr, pt.size) * np.tile(pwt, pr.size) * prr
        bp = self._basis_at(prr, ptt)["w"]
        Kpad = self.pad_k * bp.T @ (pw[:, None] * bp)
        # point mass (unit kg)
        bm = self._basis_at(np.array([self.mass_radius]), np.array([self.mass_angle]))["w"]
        Mpt = bm.T @ bm
        # observation points
        obs_r = np.repeat([0.5 * (ri + ro), 0.5 * (self.pad_r_inner + ro), ro], 24)
        obs_t = np.tile(np.arange(24) * (_TWO_PI / 24), 3)
        Bobs = self._basis_at(obs_r, obs_t)["w"]
        obs_xyz = np.column_stack([obs_r * np.cos(obs_t), obs_r * np.sin(obs_t), np.zeros_like(obs_r)])
        nh, nr = len(self.harmonics), self.n_radial
        fam = np.repeat([f for _, f in self.harmonics], nr)
        harm = np.repeat(np.arange(nh), nr)
        sym = lambda a: 0.5 * (a + a.T)  # noqa: E731
        return {"K0": sym(K0), "Kxi": sym(Kxi), "M0": sym(M0), "KG": sym(KG), "Khat": sym(Khat),
                "Kpad": sym(Kpad), "Mpt": sym(Mpt), "Bobs": Bobs, "obs_xyz": obs_xyz,
                "family": fam, "harmonic": harm}

    # ------------------------------------------------------------------ matrices and derivatives
    def matrices(self, theta: Mapping[str, float] | None = None):
        """Stiffness and mass, dense (n_dof, n_dof) [N/m], [kg], in Ritz coordinates."""
        t = full_theta(self, theta)
        m = self._mats
        e = t["E"] / self.modulus
        s = t["rho"] / self.density
        K = (e * (m["K0"] - self.alpha_E * t["thermal_gradient"] * m["Kxi"])
             + m["Khat"] / (1.0 + t["hat_compliance"])
             + (1.0 + self.pressure_beta * t["lining_pressure"]) * m["Kpad"]
             + s * t["rotation_speed"] ** 2 * m["KG"])
        M = s * m["M0"] + t["added_mass"] * m["Mpt"]
        if self.extra_k is not None:
            K = K + self.extra_k
        if self.extra_m is not None:
            M = M + self.extra_m
        return K, M

    def matrix_derivatives(self, theta: Mapping[str, float], name: str):
        """``(dK/dtheta_name, dM/dtheta_name)``; ``None`` for a zero matrix."""
        t = full_theta(self, theta)
        m = self._mats
        e, s = t["E"] / self.modulus, t["rho"] / self.density
        if name == "E":
            return (m["K0"] - self.alpha_E * t["thermal_gradient"] * m["Kxi"]) / self.modulus, None
        if name == "rho":
            return t["rotation_speed"] ** 2 * m["KG"] / self.density, m["M0"] / self.density
        if name == "thermal_gradient":
            return -e * self.alpha_E * m["Kxi"], None
        if name == "hat_compliance":
            return -m["Khat"] / (1.0 + t["hat_compliance"]) ** 2, None
        if name == "added_mass":
            return None, m["Mpt"]
        if name == "lining_pressure":
            return self.pressure_beta * m["Kpad"], None
        if name == "rotation_speed":
            return 2.0 * s * t["rotation_speed"] * m["KG"], None
        raise KeyError(f"unknown parameter {name!r}")

    # ------------------------------------------------------------------ modes
    def modes(self, theta: Mapping[str, float] | None = None):
        """Eigen-solution: (freq_hz (n,), mass-normalised vectors (n_dof, n), labels, families).

        Modes up to ``fmax_hz``, ascending.
        """
        K, M = self.matrices(theta)
        fam = self._mats["family"]
        cos, sin = np.flatnonzero(fam == "cos"), np.flatnonzero(fam == "sin")
        coupled = (np.abs(K[np.ix_(cos, sin)]).max() > 1e-10 * np.abs(K).max()
                   or np.abs(M[np.ix_(cos, sin)]).max() > 1e-10 * np.abs(M).max())
        blocks = [np.arange(K.shape[0])] if coupled else [cos, sin]
        lam, vec = [], []
        for idx in blocks:
            w, v = scipy.linalg.eigh(K[np.ix_(idx, idx)], M[np.ix_(idx, idx)])
            full = np.zeros((K.shape[0], w.size))
            full[idx] = v
            lam.append(w), vec.append(full)
        lam, vec = np.concatenate(lam), np.hstack(vec)
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
        f = np.sqrt(np.clip(lam, 0.0, None)) / _TWO_PI
        keep = f <= self.fmax_hz
        f, vec = f[keep], vec[:, keep]
        labels, families = self._label(vec)
        return f, vec, labels, families

    def _label(self, vec):
        m = self._mats
        nr = self.n_radial
        nh = len(self.harmonics)
        M0 = m["M0"]
        energy = np.empty((nh, vec.shape[1]))
        for j in range(nh):
            sl = slice(j * nr, (j + 1) * nr)
            energy[j] = np.einsum("ij,ik,kj->j", vec[sl], M0[sl, sl], vec[sl])
        dom = np.argmax(energy, axis=0)
        labels, families, count = [], [], {}
        for j in dom:
            mm, fam = self.harmonics[j]
            n = count.get((mm, fam), 0)
            count[(mm, fam)] = n + 1
            labels.append(f"({mm},{n})")
            families.append(fam)
        return tuple(labels), tuple(families)

    def __call__(self, theta: Mapping[str, float] | None = None) -> ModalPrediction:
        f, vec, labels, families = self.modes(theta)
        return ModalPrediction(f, labels, self._mats["Bobs"] @ vec, families)

    def frequency_sensitivities(self, theta: Mapping[str, float], names: Sequence[str]) -> np.ndarray:
        """Exact ``d f_i / d theta_j`` [Hz per unit], shape (n_modes, len(names)).

        :math:`df/d\\theta = \\phi^T(dK - \\lambda dM)\\phi / (8\\pi^2 f)` with :math:`\\phi` mass-normalised.
        """
        f, vec, _, _ = self.modes(theta)
        lam = (_TWO_PI * f) ** 2
        out = np.zeros((f.size, len(names)))
        for j, name in enumerate(names):
            dK, dM = self.matrix_derivatives(theta, name)
            dl = np.zeros(f.size)
            if dK is not None:
                dl += np.einsum("ij,ik,kj->j", vec, dK, vec)
            if dM is not None:
                dl -= lam * np.einsum("ij,ik,kj->j", vec, dM, vec)
            out[:, j] = dl / (2.0 * _TWO_PI**2 * f)
        return out


def sector_stiffness(model: AnnularRotorModel, *, factor: float, theta_range: tuple[float, float],
                     radius_range: tuple[float, float] | None = None, mirror: bool = True) -> np.ndarray:
    """Stiffness change (n_dof, n_dof) of scaling the bending stiffness of one sector of the rotor.

    A local modification outside the candidate library (a crack, a casting flaw, a stiff rib): the
    plate energy over ``theta_range`` [rad] (and its mirror image about theta = 0 when ``mirror``,
    which keeps the model's symmetry) times ``factor - 1``.
    """
    ri, ro = model.inner_radius, model.outer_radius
    r0, r1 = radius_range or (ri, ro)
    rg, wr = _gauss(r0, r1, 12)
    tg, wt = _gauss(theta_range[0], theta_range[1], 24)
    pairs = [(tg, wt)] + ([(-tg, wt)] if mirror else [])
    D0 = model.modulus * model.thickness**3 / (12.0 * (1.0 - model.poisson**2))
    out = np.zeros((model.n_dof, model.n_dof))
    for t, w in pairs:
        r = np.repeat(rg, t.size)
        th = np.tile(t, rg.size)
        wq = np.repeat(wr, t.size) * np.tile(w, rg.size) * r
        K, _ = model._plate(r, th, wq, np.full(r.size, D0 * (factor - 1.0)))
        out += 0.5 * (K + K.T)
    return out
