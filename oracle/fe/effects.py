"""Enrichment matrices of the FE brake, rebuilt from what :class:`oracle.fe.BrakeModel` exposes.

The candidate effects of :mod:`uqbrake.calibration.fe_adapter` need single parts of ``K_fixed``
and ``M`` (one spring family, one element group, one lumped body). Where the model exposes a part
(``BrakeModel.springs``: the spring families; ``BrakeModel.lumped``: the rigid calliper and
bracket with their rotary inertia) it is taken from there, else rebuilt from the model's
geometry and spec. Tests check each part against the entries of ``K_fixed`` / ``M`` that only
it fills.

All functions are pure: a model in, a sparse matrix (shape ``(n_free, n_free)``) out.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = [
    "component_block",
    "flange_stiffness",
    "abutment_springs",
    "calliper_springs",
    "lumped_mass",
    "body_mass",
    "free_projector",
    "ring_sector_stiffness",
]


def free_projector(model, all_dof_matrix: sp.spmatrix) -> sp.csr_matrix:
    """Restrict a matrix on all DOFs (``3 n_nodes`` square) to the free DOFs (clamped rows dropped)."""
    A = sp.csr_matrix(all_dof_matrix)
    return A[model.free][:, model.free].tocsr()


def component_block(model, A: sp.spmatrix, component: int) -> sp.csr_matrix:
    """Entries of free-DOF matrix ``A`` whose row and column both belong to ``component``
    (index into :data:`oracle.fe.COMPONENTS`)."""
    d = (model.node_component[model.free // 3] == component).astype(float)
    R = sp.diags(d)
    return (R @ sp.csr_matrix(A) @ R).tocsr()


def flange_stiffness(model) -> sp.csr_matrix:
    """Elastic stiffness of the hat-flange elements (tag ``flange``) [N/m], free DOFs.

    The flange carries the bolt-circle clamp; a fractional loss of its stiffness is a mounting
    (bolted-joint) compliance between the hat and the hub.
    """
    from oracle.fe.assembly import stiffness_matrices
    from oracle.fe.geometry import ROTOR_TAGS
    from oracle.fe.materials import isotropic_D

    s, rot = model.spec, model.geometry.rotor
    D = isotropic_D(s["rotor.hat_material.E"], s["rotor.hat_material.nu"])
    (K,) = stiffness_matrices(rot, [D], rot.element_tags == ROTOR_TAGS["flange"])
    n = 3 * model.n_nodes
    K = K.tocoo()
    return free_projector(model, sp.coo_matrix((K.data, (K.row, K.col)), shape=(n, n)))


def abutment_springs(model) -> sp.csr_matrix:
    """Abutment clip springs between the backplate ears and the rigid bracket [N/m], free DOFs
    (``model.springs["abutment"]``: tangential, radial and axial ``abutment.*_stiffness`` shared
    equally by the ear nodes of each backplate end)."""
    return sp.csr_matrix(_spring_family(model, "abutment"))


def calliper_springs(model) -> sp.csr_matrix:
    """Piston (inboard back face) and finger (outboard back face) springs to the rigid calliper
    [N/m], free DOFs (``model.springs["piston_finger"]``: axial springs weighted by the consistent
    back-face area)."""
    return sp.csr_matrix(_spring_family(model, "piston_finger"))


def _spring_family(model, name: str):
    springs = getattr(model, "springs", None) or {}
    if name not in springs:
        raise ValueError(f"the model exposes no spring family {name!r} (BrakeModel.springs has "
                         f"{sorted(springs)}); expected an oracle.fe BrakeModel with rigid lumped bodies")
    return springs[name]


def _dofs3(node: int) -> np.ndarray:
    return 3 * int(node) + np.arange(3)


def lumped_mass(model, component: str) -> sp.csr_matrix:
    """Mass matrix of a lumped body per kg of its mass [kg per kg], free DOFs.

    ``component`` is ``"calliper"`` or ``"bracket"``: unit mass on its three translations and,
    where the body is rigid with rotations (``model.lumped``), its rotary inertia divided by its
    mass on the rotation DOFs (the radii of gyration held: a mass error of the whole body). For
    the FE calliper or bracket it is the part's consistent mass divided by its mass (the density
    scaled: the same mass error spread over the part).
    """
    lumped = getattr(model, "lumped", None) or {}
    if component not in ("calliper", "bracket"):
        raise ValueError(f"lumped component must be 'calliper' or 'bracket', got {component!r}")
    if component not in lumped and getattr(model, "housing", None) is not None:
        return body_mass(model, component) / model.masses[component]
    if component not in lumped:
        raise ValueError(f"the model exposes no lumped body {component!r} (BrakeModel.lumped has "
                         f"{sorted(lumped)}); expected an oracle.fe BrakeModel with rigid lumped bodies")
    n = 3 * model.n_nodes
    b = lumped[component]
    t, r = _dofs3(b.node), _dofs3(b.rotation_node)
    rows = np.concatenate([t, np.repeat(r, 3)])
    cols = np.concatenate([t, np.tile(r, 3)])
    vals = np.concatenate([np.ones(3), (np.asarray(b.inertia, float) / b.mass).ravel()])
    return free_projector(model, sp.coo_matrix((vals, (rows, cols)), shape=(n, n)))


def body_mass(model, component: str) -> sp.csr_matrix:
    """The whole mass matrix [kg] of the calliper or the bracket, free DOFs: the rigid body's
    (``model.lumped[component].mass`` times :func:`lumped_mass`) or the FE part's consistent mass
    (its block of ``model.M``); ``(s - 1)`` times it is the change of scaling its density by ``s``."""
    from oracle.fe.model import COMPONENTS

    if component not in ("calliper", "bracket"):
        raise ValueError(f"component must be 'calliper' or 'bracket', got {component!r}")
    lumped = getattr(model, "lumped", None) or {}
    if component in lumped:
        return lumped[component].mass * lumped_mass(model, component)
    return component_block(model, model.M, COMPONENTS.index(component))


def ring_sector_stiffness(model, *, factor: float, theta_range: tuple[float, float]) -> sp.csr_matrix:
    """Stiffness change [N/m] of scaling the friction-ring elements of one angular sector by ``factor``.

    A local modification *outside* the candidate library (a casting flaw, a crack-weakened or a
    locally stiffer region of the ring): ``(factor - 1)`` times the elastic stiffness of the ring
    elements whose centroid angle lies in ``theta_range`` [rad] (``(lo, hi)``, ``-pi <= lo < hi <= pi``),
    free DOFs. It breaks the rotor's axial symmetry, which no candidate does.
    """
    from oracle.fe.geometry import ROTOR_TAGS
    from oracle.fe.rotor_material import rotor_stiffness

    lo, hi = theta_range
    if not (-np.pi <= lo < hi <= np.pi):
        raise ValueError(f"theta_range must satisfy -pi <= lo < hi <= pi [rad], got {theta_range}")
    s, rot = model.spec, model.geometry.rotor
    nodes = rot.element_nodes()  # (27, n_el)
    c = rot.coords[nodes].mean(axis=0)  # (n_el, 3) centroids
    th = np.arctan2(c[:, 1], c[:, 0])
    sel = (rot.element_tags == ROTOR_TAGS["ring"]) & (th >= lo) & (th <= hi)
    if not sel.any():
        raise ValueError(f"no ring element has its centroid in theta_range {theta_range}")
    K = rotor_stiffness(s, rot, sel)  # vane layer and solid cheeks, each with its material
    n = 3 * model.n_nodes
    K = K.tocoo()
    return (float(factor) - 1.0) * free_projector(model, sp.coo_matrix((K.data, (K.row, K.col)), shape=(n, n)))
