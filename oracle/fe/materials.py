"""Elasticity matrices (Voigt 6x6) of the brake materials, and their split into linear parts.

Voigt order is ``(xx, yy, zz, yz, xz, xy)`` with engineering shear strains, so that
:math:`\\sigma = D\\,\\varepsilon` and the strain energy density is :math:`\\tfrac12\\varepsilon^T D\\varepsilon`.

Every material here is *transversely isotropic about the global z axis* (the rotor axis, which is
also the pad normal): isotropic ones trivially, the pad lining (paper: tangential ``E_x``, normal
``E_z``, shear ``G_xz``; the radial modulus is taken equal to the tangential one) and the homogenised
vented friction ring. Such a D is invariant under rotation about z, so the cylindrical (r, theta, z)
and Cartesian (x, y, z) forms coincide and no per-point rotation is needed.

A transversely isotropic D is linear in its five independent entries
``(D11, D12, D13, D33, D44)`` (with ``D22 = D11``, ``D23 = D13``, ``D55 = D44``,
``D66 = (D11 - D12) / 2``). :func:`voigt_basis` returns the five constant matrices
:math:`E_k` with :math:`D = \\sum_k c_k E_k`, so a stiffness matrix assembled once per
:math:`E_k` gives the lining stiffness of any realisation as a linear combination.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "isotropic_D",
    "transversely_isotropic_D",
    "voigt_basis",
    "voigt_coefficients",
    "TI_COEFFICIENTS",
    "VOIGT_PAIRS",
    "voigt_tensor",
    "voigt_matrix",
]

#: Voigt index -> the (i, k) index pair of the tensor: xx yy zz yz xz xy
VOIGT_PAIRS = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
#: tensor index pair (i, k) -> Voigt index
_VOIGT = np.array([[0, 5, 4], [5, 1, 3], [4, 3, 2]])


def voigt_tensor(D: np.ndarray) -> np.ndarray:
    """The 4th-order tensor ``C[i, k, j, l]`` [Pa] of a Voigt ``D`` (engineering shear strains), (3, 3, 3, 3)."""
    return np.asarray(D, float)[_VOIGT[:, :, None, None], _VOIGT[None, None, :, :]]


def voigt_matrix(C: np.ndarray) -> np.ndarray:
    """The Voigt ``D`` (6, 6) [Pa] of a 4th-order elasticity tensor; inverse of :func:`voigt_tensor`."""
    return np.array([[C[i, k, j, m] for (j, m) in VOIGT_PAIRS] for (i, k) in VOIGT_PAIRS])


#: Names of the independent entries of a transversely isotropic D, in :func:`voigt_basis` order.
TI_COEFFICIENTS = ("D11", "D12", "D13", "D33", "D44")


def transversely_isotropic_D(E_p: float, E_z: float, G_pz: float, nu_p: float, nu_zp: float) -> np.ndarray:
    """Voigt stiffness of a material transversely isotropic about z.

    Parameters
    ----------
    E_p : float [Pa]
        Young's modulus in the plane normal to z (pad lining: the tangential ``E_x``).
    E_z : float [Pa]
        Young's modulus along z (pad lining: the normal ``E_z``).
    G_pz : float [Pa]
        Transverse shear modulus ``G_xz = G_yz``.
    nu_p : float [-]
        In-plane Poisson ratio ``nu_xy``.
    nu_zp : float [-]
        Poisson ratio ``nu_zx``: lateral (x) contraction under a z stress,
        ``eps_x = -nu_zp * sigma_z / E_z``.

    Returns
    -------
    D : ndarray, shape (6, 6) [Pa]

    Raises
    ------
    ValueError
        Non-positive moduli, or Poisson ratios that make the material not positive definite.
    """
    for name, val in (("E_p", E_p), ("E_z", E_z), ("G_pz", G_pz)):
        if not np.isfinite(val) or val <= 0:
            raise ValueError(f"{name} must be a positive finite modulus [Pa], got {val!r}")
    S = np.zeros((6, 6))
    S[0, 0] = S[1, 1] = 1.0 / E_p
    S[2, 2] = 1.0 / E_z
    S[0, 1] = S[1, 0] = -nu_p / E_p
    S[0, 2] = S[2, 0] = S[1, 2] = S[2, 1] = -nu_zp / E_z
    S[3, 3] = S[4, 4] = 1.0 / G_pz
    S[5, 5] = 2.0 * (1.0 + nu_p) / E_p
    eig = np.linalg.eigvalsh(S[:3, :3])
    if eig.min() <= 0 or S[5, 5] <= 0:
        raise ValueError(
            f"compliance not positive definite for E_p={E_p:.4g}, E_z={E_z:.4g}, nu_p={nu_p}, "
            f"nu_zp={nu_zp} (smallest normal-block eigenvalue {eig.min():.3g}); need |nu_p| < 1 and "
            f"2 nu_zp^2 E_p/E_z < 1 - nu_p"
        )
    D = np.linalg.inv(S)
    return 0.5 * (D + D.T)


def isotropic_D(E: float, nu: float) -> np.ndarray:
    """Voigt stiffness of an isotropic material, shape (6, 6) [Pa].

    Parameters
    ----------
    E : float [Pa]
        Young's modulus.
    nu : float [-]
        Poisson ratio, in (-1, 0.5).
    """
    if not (-1.0 < nu < 0.5):
        raise ValueError(f"isotropic Poisson ratio must lie in (-1, 0.5), got {nu}")
    return transversely_isotropic_D(E, E, E / (2.0 * (1.0 + nu)), nu, nu)


def voigt_basis() -> np.ndarray:
    """The five constant matrices spanning transversely isotropic D, shape (5, 6, 6).

    ``D = sum(c[k] * E[k])`` with ``c = voigt_coefficients(D)`` in :data:`TI_COEFFICIENTS` order.
    """
    E = np.zeros((5, 6, 6))
    # D11: (0,0), (1,1) and its half share of D66
    E[0, 0, 0] = E[0, 1, 1] = 1.0
    E[0, 5, 5] = 0.5
    # D12: (0,1), (1,0) and minus half of D66
    E[1, 0, 1] = E[1, 1, 0] = 1.0
    E[1, 5, 5] = -0.5
    # D13 = D23
    E[2, 0, 2] = E[2, 2, 0] = E[2, 1, 2] = E[2, 2, 1] = 1.0
    # D33
    E[3, 2, 2] = 1.0
    # D44 = D55
    E[4, 3, 3] = E[4, 4, 4] = 1.0
    return E


def voigt_coefficients(D: np.ndarray) -> np.ndarray:
    """Coefficients ``(D11, D12, D13, D33, D44)`` of a transversely isotropic D, shape (5,) [Pa].

    Raises
    ------
    ValueError
        ``D`` is not transversely isotropic about z (its reconstruction differs).
    """
    D = np.asarray(D, float)
    c = np.array([D[0, 0], D[0, 1], D[0, 2], D[2, 2], D[3, 3]])
    rebuilt = np.tensordot(c, voigt_basis(), axes=1)
    err = np.abs(rebuilt - D).max() / np.abs(D).max()
    if err > 1e-12:
        raise ValueError(f"D is not transversely isotropic about z: reconstruction error {err:.3g} (expected < 1e-12)")
    return c
