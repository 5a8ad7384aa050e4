"""The rotor's materials: the friction ring's elasticity and the rotor's elastic stiffness.

The vane layer of a ventilated ring (the whole ring when it is homogenised) is
``rotor.ring_material``, transversely isotropic about the rotor axis or orthotropic in
(r, theta, z); the ring's cheeks, the hat wall and the flange are ``rotor.hat_material`` (the
rotor is one casting).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from oracle.fe.assembly import cylindrical_stiffness, stiffness_matrices
from oracle.fe.cylindrical import cylindrically_orthotropic_D
from oracle.fe.geometry import ROTOR_TAGS, ring_cheek_elements
from oracle.fe.materials import isotropic_D, transversely_isotropic_D
from oracle.fe.spec import RING_ORTHOTROPY, BrakeSpec

__all__ = ["ring_material_D", "rotor_stiffness"]


def ring_material_D(spec: BrakeSpec) -> tuple[np.ndarray, bool]:
    """Voigt D [Pa] of ``rotor.ring_material``, and whether it is orthotropic in (r, theta, z).

    Transversely isotropic about the rotor axis unless one of
    :data:`~oracle.fe.spec.RING_ORTHOTROPY` is above 0; then the D returned is in the local frame
    (rr, tt, zz, tz, rz, rt) of :func:`oracle.fe.cylindrical.cylindrically_orthotropic_D`, with
    ``nu_in_plane`` as the r-theta Poisson ratio and ``nu_normal`` for both contractions under an
    axial stress (the transversely isotropic D is its limit).

    Returns
    -------
    D : ndarray, shape (6, 6) [Pa]
    cylindrical : bool
    """
    s = spec
    E_p, E_z = s["rotor.ring_material.E_in_plane"], s["rotor.ring_material.E_normal"]
    G_tz, nu_p, nu_z = (s["rotor.ring_material.G_transverse"], s["rotor.ring_material.nu_in_plane"],
                        s["rotor.ring_material.nu_normal"])
    extra = [s[k] for k in RING_ORTHOTROPY]  # each >= 0, checked by BrakeSpec
    if not any(v > 0 for v in extra):
        return transversely_isotropic_D(E_p, E_z, G_tz, nu_p, nu_z), False
    E_t, G_rz, G_rt = extra
    D = cylindrically_orthotropic_D(E_p, E_t or E_p, E_z, G_tz, G_rz or G_tz, G_rt or E_p / (2.0 * (1.0 + nu_p)),
                                    nu_p, nu_z, nu_z)
    return D, True


def rotor_stiffness(spec: BrakeSpec, rotor, elements: np.ndarray) -> sp.csr_matrix:
    """Elastic stiffness [N/m] of the chosen rotor elements, each with its own material.

    The vane layer (the whole friction ring when it is homogenised) is ``rotor.ring_material``
    (:func:`ring_material_D`: transversely isotropic about the rotor axis, or orthotropic in
    (r, theta, z) and then assembled by :func:`~oracle.fe.assembly.cylindrical_stiffness`); the
    ring's cheeks, the hat wall and the flange are ``rotor.hat_material`` (the rotor is one casting;
    :func:`~oracle.fe.geometry.ring_cheek_elements`).

    Parameters
    ----------
    spec : BrakeSpec
    rotor : SweptMesh
        The rotor mesh of :func:`~oracle.fe.geometry.build_geometry` for this spec.
    elements : ndarray of bool, shape (n_elements,)
        Which rotor elements to assemble.

    Returns
    -------
    csr_matrix, shape (3 n_rotor_nodes, 3 n_rotor_nodes)
    """
    s = spec
    D_ring, cylindrical = ring_material_D(s)
    D_iron = isotropic_D(s["rotor.hat_material.E"], s["rotor.hat_material.nu"])
    core = (rotor.element_tags == ROTOR_TAGS["ring"]) & ~ring_cheek_elements(s, rotor)
    if cylindrical:
        K_core = cylindrical_stiffness(rotor, D_ring, elements & core)
    else:
        (K_core,) = stiffness_matrices(rotor, [D_ring], elements & core)
    (K_iron,) = stiffness_matrices(rotor, [D_iron], elements & ~core)
    return (K_core + K_iron).tocsr()
