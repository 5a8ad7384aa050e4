"""A Kirchhoff annular rotor plate on an elastic hat with one pad: Ritz matrices and modes.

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

The matrices are linear in a few effect matrices (:class:`PlateMatrices`), so that for a
:class:`PlateCondition`

.. math::

    K = \\tfrac{E}{E_0}(K_0 - \\alpha_E\\Delta T K_\\xi) + \\frac{K_{hat}}{1 + c}
        + (1 + \\beta p) K_{pad} + \\tfrac{\\rho}{\\rho_0}\\Omega^2 K_G,\\qquad
    M = \\tfrac{\\rho}{\\rho_0} M_0 + m_{pt} M_{pt},

and frequency sensitivities are exact: :math:`d\\lambda/d\\theta = \\phi^T (dK - \\lambda\\, dM)\\phi`
for a mass-normalised :math:`\\phi`, :math:`\\lambda = (2\\pi f)^2` (:func:`frequency_derivative`).
The effects: a rim hotter than the hat by :math:`\\Delta T` (linear in :math:`r`), modulus
:math:`E(1-\\alpha_E \\Delta T\\,\\xi)`, :math:`\\xi = (r-r_i)/(r_o-r_i)`; hat springs divided by
:math:`1+c`; a point mass at ``(mass_radius, mass_angle)``; pad stiffness :math:`k_p(1+\\beta p)`
(``p`` in MPa); centrifugal stiffening :math:`K_G` by the membrane stresses of a free spinning
annulus (rotating frame; gyroscopic splitting is not modelled).

Modes are labelled ``"(m,n)"``: m the dominant harmonic (mass-weighted), n the rank of the mode
among the modes with the same m and family (the number of nodal circles for a plate with a
supported hat edge), :func:`harmonic_labels`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg
from numpy.polynomial import legendre

from oracle.linalg import symmetric_part

__all__ = ["AnnularPlate", "PlateMatrices", "PlateCondition", "CONDITION_NAMES", "radial_basis", "harmonic_basis",
           "gauss_rule", "basis_at", "bending_stiffness", "plate_matrices", "sector_stiffness",
           "stiffness_and_mass", "stiffness_and_mass_derivative", "plate_modes", "harmonic_labels",
           "frequency_derivative"]

_TWO_PI = 2.0 * math.pi

#: the fields of :class:`PlateCondition`, the quantities the matrices can be differentiated by
CONDITION_NAMES = ("modulus", "density", "thermal_gradient", "hat_compliance", "added_mass", "lining_pressure",
                   "rotation_speed")


@dataclass(frozen=True)
class AnnularPlate:
    """Geometry, material, supports and Ritz discretisation of the annular rotor.

    Attributes
    ----------
    inner_radius, outer_radius, thickness : float [m]
    modulus : float [Pa]
        Reference Young's modulus :math:`E_0`.
    density : float [kg/m^3]
        Reference density :math:`\\rho_0`.
    poisson : float [-]
    hat_k_t : float [N/m^2]
        Translational hat spring per unit length of the inner edge.
    hat_k_r : float [N m / (rad m)]
        Rotational hat spring per unit length.
    pad_k : float [N/m^3]
        Pad (Winkler) stiffness per unit area at zero pressure.
    pad_r_inner : float [m]
        Inner radius of the pad sector (it reaches the outer radius).
    pad_half_angle : float [rad]
        Half the pad sector's angle, centred on :math:`\\theta = 0`.
    mass_radius, mass_angle : float [m], [rad]
        Position of the point mass of :class:`PlateCondition` ``added_mass``.
    alpha_E : float [1/K]
        Temperature coefficient of the modulus (``thermal_gradient``).
    pressure_beta : float [1/MPa]
        Relative pad stiffening per MPa (``lining_pressure``).
    max_harmonic : int
        Highest nodal-diameter count m in the basis (>= 1).
    n_radial : int
        Radial polynomials per harmonic (>= 3).
    """

    inner_radius: float
    outer_radius: float
    thickness: float
    modulus: float
    density: float
    poisson: float
    hat_k_t: float
    hat_k_r: float
    pad_k: float
    pad_r_inner: float
    pad_half_angle: float
    mass_radius: float
    mass_angle: float
    alpha_E: float
    pressure_beta: float
    max_harmonic: int
    n_radial: int

    def __post_init__(self):
        if not 0.0 < self.inner_radius < self.pad_r_inner < self.outer_radius:
            raise ValueError(
                "need 0 < inner_radius < pad_r_inner < outer_radius, got "
                f"{self.inner_radius}, {self.pad_r_inner}, {self.outer_radius}"
            )
        if self.max_harmonic < 1 or self.n_radial < 3:
            raise ValueError(f"need max_harmonic >= 1 and n_radial >= 3, got {self.max_harmonic}, {self.n_radial}")

    @property
    def harmonics(self) -> tuple:
        """(m, family) of each harmonic block, family ``"cos"`` (m = 0..max) or ``"sin"`` (m = 1..max)."""
        return tuple([(m, "cos") for m in range(self.max_harmonic + 1)]
                     + [(m, "sin") for m in range(1, self.max_harmonic + 1)])

    @property
    def n_dof(self) -> int:
        """Ritz coordinates: harmonic blocks times radial polynomials (harmonic-major order)."""
        return len(self.harmonics) * self.n_radial


@dataclass(frozen=True)
class PlateMatrices:
    """The effect matrices of a plate (Ritz coordinates, each (n_dof, n_dof) unless noted).

    Attributes
    ----------
    K0 : ndarray [N/m]
        Bending stiffness at the reference modulus.
    Kxi : ndarray [N/m]
        Bending stiffness with :math:`D` weighted by :math:`\\xi = (r - r_i)/(r_o - r_i)`.
    M0 : ndarray [kg]
        Mass at the reference density.
    KG : ndarray [N/m per (rad/s)^2]
        Geometric stiffness of the centrifugal membrane stresses at unit :math:`\\Omega`.
    Khat, Kpad : ndarray [N/m]
        Hat springs; pad at zero pressure.
    Mpt : ndarray [1]
        Point mass of 1 kg at ``(mass_radius, mass_angle)``.
    Bobs : ndarray, shape (n_obs, n_dof)
        Displacement at the observation points per Ritz coordinate.
    obs_xyz : ndarray, shape (n_obs, 3) [m]
        Observation points: 3 radii (middle of the plate, middle of the pad, rim) x 24 angles, z = 0.
    family : ndarray of str, shape (n_dof,)
        ``"cos"`` or ``"sin"`` per coordinate.
    harmonic : ndarray of int, shape (n_dof,)
        Index into ``AnnularPlate.harmonics`` per coordinate.
    """

    K0: np.ndarray
    Kxi: np.ndarray
    M0: np.ndarray
    KG: np.ndarray
    Khat: np.ndarray
    Kpad: np.ndarray
    Mpt: np.ndarray
    Bobs: np.ndarray
    obs_xyz: np.ndarray
    family: np.ndarray
    harmonic: np.ndarray


@dataclass(frozen=True)
class PlateCondition:
    """The state of the plate the matrices are evaluated at (reference values where unchanged).

    Attributes
    ----------
    modulus : float [Pa]
    density : float [kg/m^3]
    thermal_gradient : float [K]
        Rim-to-hat temperature difference.
    hat_compliance : float [-]
        The hat springs are divided by ``1 + hat_compliance``.
    added_mass : float [kg]
    lining_pressure : float [MPa]
    rotation_speed : float [rad/s]
    """

    modulus: float
    density: float
    thermal_gradient: float = 0.0
    hat_compliance: float = 0.0
    added_mass: float = 0.0
    lining_pressure: float = 0.0
    rotation_speed: float = 0.0


def radial_basis(r: np.ndarray, n_radial: int, ri: float, ro: float):
    """Shifted Legendre polynomials on ``[ri, ro]`` [m] and their first two r-derivatives.

    Returns
    -------
    P, P_r, P_rr : ndarray, each shape (len(r), n_radial) [1, 1/m, 1/m^2]
    """
    vals, d1, d2 = [], [], []
    for k in range(n_radial):
        p = legendre.Legendre.basis(k, domain=[ri, ro])
        vals.append(p(r))
        d1.append(p.deriv(1)(r))
        d2.append(p.deriv(2)(r) if k >= 2 else np.zeros_like(r))
    return np.column_stack(vals), np.column_stack(d1), np.column_stack(d2)


def harmonic_basis(theta: np.ndarray, harmonics: Sequence[tuple[int, str]]):
    """``T, T', T''`` of each ``(m, "cos" | "sin")`` at angles ``theta`` [rad].

    Returns
    -------
    T, T_t, T_tt : ndarray, each shape (len(theta), n_harmonics) [1, 1/rad, 1/rad^2]
    """
    t, t1, t2 = [], [], []
    for m, fam in harmonics:
        c, s = np.cos(m * theta), np.sin(m * theta)
        if fam == "cos":
            t.append(c), t1.append(-m * s), t2.append(-m * m * c)
        else:
            t.append(s), t1.append(m * c), t2.append(-m * m * s)
    return np.column_stack(t), np.column_stack(t1), np.column_stack(t2)


def gauss_rule(a: float, b: float, n: int):
    """Gauss-Legendre points and weights of ``n`` points on ``[a, b]``, each shape (n,)."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (b - a) * x + 0.5 * (b + a), 0.5 * (b - a) * w


def basis_at(plate: AnnularPlate, r, th) -> dict:
    """Values and derivatives of all basis functions at points ``(r [m], th [rad])``.

    Returns
    -------
    dict of str -> ndarray, each shape (n_pts, n_dof)
        ``w``, ``w_r``, ``w_rr``, ``w_t``, ``w_tt``, ``w_rt`` (coordinates harmonic-major,
        radial-minor).
    """
    R, R1, R2 = radial_basis(r, plate.n_radial, plate.inner_radius, plate.outer_radius)
    T, T1, T2 = harmonic_basis(th, plate.harmonics)

    def outer(a, b):
        return (a[:, :, None] * b[:, None, :]).reshape(a.shape[0], -1)

    return {"w": outer(T, R), "w_r": outer(T, R1), "w_rr": outer(T, R2),
            "w_t": outer(T1, R), "w_tt": outer(T2, R), "w_rt": outer(T1, R1)}


def bending_stiffness(plate: AnnularPlate, r, th, wq, weight):
    """Kirchhoff bending stiffness of quadrature points ``(r, th)`` with weights ``wq`` and ``D = weight``.

    Parameters
    ----------
    r, th : ndarray, shape (n_pts,) [m], [rad]
    wq : ndarray, shape (n_pts,) [m^2]
        Area weights of the quadrature.
    weight : ndarray, shape (n_pts,) [N m]
        Flexural rigidity :math:`D` at each point.

    Returns
    -------
    K : ndarray, shape (n_dof, n_dof) [N/m]
        Not symmetrised.
    basis : dict
        :func:`basis_at` at the points.
    """
    b = basis_at(plate, r, th)
    rr = r[:, None]
    k_rr = b["w_rr"]
    k_tt = b["w_r"] / rr + b["w_tt"] / rr**2
    k_rt = b["w_rt"] / rr - b["w_t"] / rr**2
    nu = plate.poisson
    wd = (wq * weight)[:, None]
    K = (k_rr.T @ (wd * k_rr) + k_tt.T @ (wd * k_tt) + nu * (k_rr.T @ (wd * k_tt) + k_tt.T @ (wd * k_rr))
         + 2 * (1 - nu) * k_rt.T @ (wd * k_rt))
    return K, b


def plate_matrices(plate: AnnularPlate) -> PlateMatrices:
    """Assemble every effect matrix of ``plate`` (see :class:`PlateMatrices`)."""
    ri, ro, h, nu = plate.inner_radius, plate.outer_radius, plate.thickness, plate.poisson
    n_th = 4 * plate.max_harmonic + 8
    th1 = np.arange(n_th) * (_TWO_PI / n_th)
    rg, wr = gauss_rule(ri, ro, plate.n_radial + 10)
    r = np.repeat(rg, n_th)
    th = np.tile(th1, rg.size)
    wq = np.repeat(wr, n_th) * r * (_TWO_PI / n_th)
    D0 = plate.modulus * h**3 / (12.0 * (1.0 - nu**2))
    xi = (r - ri) / (ro - ri)
    K0, b = bending_stiffness(plate, r, th, wq, np.full(r.size, D0))
    Kxi, _ = bending_stiffness(plate, r, th, wq, D0 * xi)
    M0 = plate.density * h * (b["w"].T @ (wq[:, None] * b["w"]))
    # centrifugal membrane stresses of a free annulus at unit Omega and reference density [Pa]
    c = (3.0 + nu) / 8.0 * plate.density
    s_r = c * (ri**2 + ro**2 - ri**2 * ro**2 / r**2 - r**2)
    s_t = c * (ri**2 + ro**2 + ri**2 * ro**2 / r**2 - (1 + 3 * nu) / (3 + nu) * r**2)
    g_r = b["w_r"]
    g_t = b["w_t"] / r[:, None]
    KG = h * (g_r.T @ ((wq * s_r)[:, None] * g_r) + g_t.T @ ((wq * s_t)[:, None] * g_t))
    # hat springs on the circle r = ri
    bh = basis_at(plate, np.full(n_th, ri), th1)
    wl = ri * _TWO_PI / n_th
    Khat = wl * (plate.hat_k_t * bh["w"].T @ bh["w"] + plate.hat_k_r * bh["w_r"].T @ bh["w_r"])
    # pad: Gauss rule on the sector
    pr, pwr = gauss_rule(plate.pad_r_inner, ro, 8)
    pt, pwt = gauss_rule(-plate.pad_half_angle, plate.pad_half_angle, 16)
    prr, ptt = np.repeat(pr, pt.size), np.tile(pt, pr.size)
    pw = np.repeat(pwr, pt.size) * np.tile(pwt, pr.size) * prr
    bp = basis_at(plate, prr, ptt)["w"]
    Kpad = plate.pad_k * bp.T @ (pw[:, None] * bp)
    # point mass (unit kg)
    bm = basis_at(plate, np.array([plate.mass_radius]), np.array([plate.mass_angle]))["w"]
    Mpt = bm.T @ bm
    # observation points
    obs_r = np.repeat([0.5 * (ri + ro), 0.5 * (plate.pad_r_inner + ro), ro], 24)
    obs_t = np.tile(np.arange(24) * (_TWO_PI / 24), 3)
    Bobs = basis_at(plate, obs_r, obs_t)["w"]
    obs_xyz = np.column_stack([obs_r * np.cos(obs_t), obs_r * np.sin(obs_t), np.zeros_like(obs_r)])
    nh, nr = len(plate.harmonics), plate.n_radial
    fam = np.repeat([f for _, f in plate.harmonics], nr)
    harm = np.repeat(np.arange(nh), nr)
    sym = symmetric_part
    return PlateMatrices(K0=sym(K0), Kxi=sym(Kxi), M0=sym(M0), KG=sym(KG), Khat=sym(Khat), Kpad=sym(Kpad),
                         Mpt=sym(Mpt), Bobs=Bobs, obs_xyz=obs_xyz, family=fam, harmonic=harm)


def sector_stiffness(plate: AnnularPlate, *, factor: float, theta_range: tuple[float, float],
                     radius_range: tuple[float, float] | None = None, mirror: bool = True) -> np.ndarray:
    """Stiffness change (n_dof, n_dof) [N/m] of scaling the bending stiffness of one sector by ``factor``.

    A local modification outside the effects of :class:`PlateCondition` (a crack, a casting flaw, a
    stiff rib): the plate energy over ``theta_range`` [rad] and ``radius_range`` [m] (default the
    whole width), and its mirror image about theta = 0 when ``mirror`` (which keeps the plate's
    symmetry), times ``factor - 1``.
    """
    ri, ro = plate.inner_radius, plate.outer_radius
    r0, r1 = radius_range or (ri, ro)
    rg, wr = gauss_rule(r0, r1, 12)
    tg, wt = gauss_rule(theta_range[0], theta_range[1], 24)
    pairs = [(tg, wt)] + ([(-tg, wt)] if mirror else [])
    D0 = plate.modulus * plate.thickness**3 / (12.0 * (1.0 - plate.poisson**2))
    out = np.zeros((plate.n_dof, plate.n_dof))
    for t, w in pairs:
        r = np.repeat(rg, t.size)
        th = np.tile(t, rg.size)
        wq = np.repeat(wr, t.size) * np.tile(w, rg.size) * r
        K, _ = bending_stiffness(plate, r, th, wq, np.full(r.size, D0 * (factor - 1.0)))
        out += 0.5 * (K + K.T)
    return out


def stiffness_and_mass(plate: AnnularPlate, mats: PlateMatrices, cond: PlateCondition):
    """Stiffness [N/m] and mass [kg] at ``cond`` (module docstring), each dense (n_dof, n_dof)."""
    e = cond.modulus / plate.modulus
    s = cond.density / plate.density
    K = (e * (mats.K0 - plate.alpha_E * cond.thermal_gradient * mats.Kxi)
         + mats.Khat / (1.0 + cond.hat_compliance)
         + (1.0 + plate.pressure_beta * cond.lining_pressure) * mats.Kpad
         + s * cond.rotation_speed ** 2 * mats.KG)
    M = s * mats.M0 + cond.added_mass * mats.Mpt
    return K, M


def stiffness_and_mass_derivative(plate: AnnularPlate, mats: PlateMatrices, cond: PlateCondition, name: str):
    """``(dK/d name, dM/d name)`` at ``cond``, ``name`` one of :data:`CONDITION_NAMES`; ``None`` for a zero matrix.

    Raises
    ------
    KeyError
        ``name`` is not in :data:`CONDITION_NAMES`.
    """
    e, s = cond.modulus / plate.modulus, cond.density / plate.density
    if name == "modulus":
        return (mats.K0 - plate.alpha_E * cond.thermal_gradient * mats.Kxi) / plate.modulus, None
    if name == "density":
        return cond.rotation_speed ** 2 * mats.KG / plate.density, mats.M0 / plate.density
    if name == "thermal_gradient":
        return -e * plate.alpha_E * mats.Kxi, None
    if name == "hat_compliance":
        return -mats.Khat / (1.0 + cond.hat_compliance) ** 2, None
    if name == "added_mass":
        return None, mats.Mpt
    if name == "lining_pressure":
        return plate.pressure_beta * mats.Kpad, None
    if name == "rotation_speed":
        return 2.0 * s * cond.rotation_speed * mats.KG, None
    raise KeyError(f"unknown plate quantity {name!r}; expected one of {list(CONDITION_NAMES)}")


def plate_modes(K: np.ndarray, M: np.ndarray, family: np.ndarray, fmax_hz: float):
    """Real modes of ``(K, M)`` up to ``fmax_hz``, ascending.

    The cos and sin families are solved separately when ``K`` and ``M`` do not couple them (to
    1e-10 of their largest entry), else together.

    Parameters
    ----------
    K, M : ndarray, shape (n_dof, n_dof) [N/m], [kg]
    family : ndarray of str, shape (n_dof,)
        ``PlateMatrices.family``.
    fmax_hz : float [Hz]

    Returns
    -------
    f : ndarray, shape (n,) [Hz]
    vectors : ndarray, shape (n_dof, n)
        Mass-normalised.
    """
    cos, sin = np.flatnonzero(family == "cos"), np.flatnonzero(family == "sin")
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
    keep = f <= fmax_hz
    return f[keep], vec[:, keep]


def harmonic_labels(plate: AnnularPlate, mats: PlateMatrices, vectors: np.ndarray):
    """``"(m,n)"`` label and family of each mode (module docstring).

    Parameters
    ----------
    vectors : ndarray, shape (n_dof, n)

    Returns
    -------
    labels, families : tuple of str, each length n
    """
    nr = plate.n_radial
    nh = len(plate.harmonics)
    M0 = mats.M0
    energy = np.empty((nh, vectors.shape[1]))
    for j in range(nh):
        sl = slice(j * nr, (j + 1) * nr)
        energy[j] = np.einsum("ij,ik,kj->j", vectors[sl], M0[sl, sl], vectors[sl])
    dom = np.argmax(energy, axis=0)
    labels, families, count = [], [], {}
    for j in dom:
        mm, fam = plate.harmonics[j]
        n = count.get((mm, fam), 0)
        count[(mm, fam)] = n + 1
        labels.append(f"({mm},{n})")
        families.append(fam)
    return tuple(labels), tuple(families)


def frequency_derivative(f: np.ndarray, vectors: np.ndarray, dK, dM) -> np.ndarray:
    """Exact ``df/dq`` [Hz per unit of q] of mass-normalised modes for matrix derivatives ``dK, dM``.

    :math:`df/dq = \\phi^T(dK - \\lambda\\, dM)\\phi / (8\\pi^2 f)`, :math:`\\lambda = (2\\pi f)^2`.

    Parameters
    ----------
    f : ndarray, shape (n,) [Hz]
    vectors : ndarray, shape (n_dof, n)
    dK, dM : ndarray, shape (n_dof, n_dof), or None (zero)

    Returns
    -------
    ndarray, shape (n,)
    """
    lam = (_TWO_PI * f) ** 2
    dl = np.zeros(f.size)
    if dK is not None:
        dl += np.einsum("ij,ik,kj->j", vectors, dK, vectors)
    if dM is not None:
        dl -= lam * np.einsum("ij,ik,kj->j", vectors, dM, vectors)
    return dl / (2.0 * _TWO_PI**2 * f)
