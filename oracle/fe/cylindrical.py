"""Materials orthotropic in the cylindrical frame (r, theta, z) of the rotor axis.

A ventilated friction ring's vane layer is such a material: its radial vanes are plates in the
r-z plane, so radially and axially they carry load by their own section (``E_r``, ``E_z``,
``G_rz`` about the vane solidity times the iron's), while circumferentially the layer is open
between the vanes (``E_theta``, ``G_r_theta`` small) and shear across the vanes (``G_theta_z``) is
carried by vane bending. Unlike the transversely isotropic materials of
:mod:`oracle.fe.materials`, its Cartesian D turns with the polar angle theta.

Voigt order is that of :mod:`oracle.fe.materials`: ``(xx, yy, zz, yz, xz, xy)``, engineering
shear strains; in the local frame it reads ``(rr, tt, zz, tz, rz, rt)``. Rotating a 4th-order
tensor about z by theta only has the harmonics 0, 2 and 4 in theta, so

.. math:: D(\\theta) = A_0 + A_{2c}\\cos 2\\theta + A_{2s}\\sin 2\\theta + A_{4c}\\cos 4\\theta + A_{4s}\\sin 4\\theta

exactly, with five constant matrices (:func:`z_rotation_harmonics`); assembly weights each by
its harmonic at the quadrature points (:func:`oracle.fe.assembly.cylindrical_stiffness`).
"""

from __future__ import annotations

import numpy as np

from oracle.fe.materials import voigt_matrix, voigt_tensor

__all__ = ["cylindrically_orthotropic_D", "rotated_about_z", "z_rotation_harmonics", "harmonic_values", "HARMONICS"]

#: (order, kind) of the five harmonics of :func:`z_rotation_harmonics`, in its order
HARMONICS = ((0, "c"), (2, "c"), (2, "s"), (4, "c"), (4, "s"))

def cylindrically_orthotropic_D(E_r: float, E_t: float, E_z: float, G_tz: float, G_rz: float, G_rt: float,
                                nu_rt: float, nu_zr: float, nu_zt: float) -> np.ndarray:
    """Voigt stiffness in the local frame (r, theta, z), shape (6, 6) [Pa].

    Parameters
    ----------
    E_r, E_t, E_z : float [Pa]
        Young's moduli along r, theta and z.
    G_tz, G_rz, G_rt : float [Pa]
        Shear moduli in the theta-z, r-z and r-theta planes.
    nu_rt : float [-]
        Circumferential contraction under a radial stress, ``eps_t = -nu_rt * sigma_r / E_r``.
    nu_zr, nu_zt : float [-]
        Radial and circumferential contraction under an axial stress,
        ``eps_r = -nu_zr * sigma_z / E_z`` and ``eps_t = -nu_zt * sigma_z / E_z``.

    Raises
    ------
    ValueError
        A non-positive modulus, or Poisson ratios that make the compliance not positive definite.
    """
    for name, val in (("E_r", E_r), ("E_t", E_t), ("E_z", E_z), ("G_tz", G_tz), ("G_rz", G_rz), ("G_rt", G_rt)):
        if not np.isfinite(val) or val <= 0:
            raise ValueError(f"{name} must be a positive finite modulus [Pa], got {val!r}")
    S = np.zeros((6, 6))
    S[0, 0], S[1, 1], S[2, 2] = 1.0 / E_r, 1.0 / E_t, 1.0 / E_z
    S[0, 1] = S[1, 0] = -nu_rt / E_r
    S[0, 2] = S[2, 0] = -nu_zr / E_z
    S[1, 2] = S[2, 1] = -nu_zt / E_z
    S[3, 3], S[4, 4], S[5, 5] = 1.0 / G_tz, 1.0 / G_rz, 1.0 / G_rt
    eig = np.linalg.eigvalsh(S[:3, :3])
    if eig.min() <= 0:
        raise ValueError(
            f"compliance not positive definite for E_r={E_r:.4g}, E_t={E_t:.4g}, E_z={E_z:.4g}, nu_rt={nu_rt}, "
            f"nu_zr={nu_zr}, nu_zt={nu_zt} (smallest normal-block eigenvalue {eig.min():.3g}, expected > 0)"
        )
    D = np.linalg.inv(S)
    return 0.5 * (D + D.T)


def rotated_about_z(D_local: np.ndarray, theta: float) -> np.ndarray:
    """Cartesian Voigt D of a material whose local axes (r, theta, z) sit at polar angle ``theta`` [rad]."""
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # columns: e_r, e_theta, e_z
    C = np.einsum("ia,jb,kc,ld,abcd->ijkl", R, R, R, R, voigt_tensor(D_local), optimize=True)
    return voigt_matrix(C)


def z_rotation_harmonics(D_local: np.ndarray) -> np.ndarray:
    """The five matrices of the harmonic expansion of :func:`rotated_about_z`, shape (5, 6, 6) [Pa].

    ``rotated_about_z(D, t) = sum(h_k(t) * A[k])`` with ``h`` = 1, cos 2t, sin 2t, cos 4t, sin 4t
    (:data:`HARMONICS`); found by a discrete Fourier transform of eight rotations over half a turn,
    which is exact because nothing above the 4th harmonic exists.
    """
    t = np.arange(8) * np.pi / 8
    Ds = np.array([rotated_about_z(D_local, a) for a in t])
    A = [Ds.mean(axis=0)]
    for order, kind in HARMONICS[1:]:
        h = np.cos(order * t) if kind == "c" else np.sin(order * t)
        A.append(np.tensordot(h, Ds, axes=1) / 4.0)
    return np.array(A)


def harmonic_values(theta: np.ndarray) -> np.ndarray:
    """The five harmonics of :data:`HARMONICS` at angles ``theta`` [rad], shape (5,) + theta.shape."""
    theta = np.asarray(theta, float)
    return np.array([np.ones_like(theta) if o == 0 else (np.cos(o * theta) if k == "c" else np.sin(o * theta))
                     for o, k in HARMONICS])
