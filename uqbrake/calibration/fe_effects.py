"""Enrichment matrices of the FE brake, rebuilt from what :class:`oracle.fe.BrakeModel` exposes.

The candidate effects of :mod:`uqbrake.calibration.fe_adapter` need single parts of ``K_fixed``
and ``M`` (one spring family, one element group, one lumped body). Where the model exposes a part
(``BrakeModel.springs``: the spring families; ``BrakeModel.lumped``: the rigid calliper and
bracket with their rotary inertia) it is taken from there; otherwise it is rebuilt from the
model's geometry and spec the way :func:`oracle.fe.build_model` assembled it before the lumped
bodies had rotations (point springs, point masses). Tests check each part against the entries of
``K_fixed`` / ``M`` that only it fills.

All functions are pure: a model in, a sparse matrix (shape ``(n_free, n_free)``) out.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = [
    "node_offsets",
    "component_block",
    "flange_stiffness",
    "abutment_springs",
    "calliper_springs",
    "lumped_mass",
    "free_projector",
    "ring_sector_stiffness",
]


def node_offsets(model) -> np.ndarray:
    """First node of rotor, inner pad, outer pad, calliper, bracket, shape (6,) (the last entry is
    the node after the bracket's translation node)."""
    geo = model.geometry
    return np.cumsum([0, geo.rotor.n_nodes, geo.inner_pad.n_nodes, geo.outer_pad.n_nodes, 1, 1])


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


def _spring_triplets(a3, b3, d, k):
    """Triplets of a spring ``k`` along unit ``d`` between DOF triples ``a3`` and ``b3``."""
    kd = k * np.outer(d, d)
    ends = ((np.asarray(a3), 1.0), (np.asarray(b3), -1.0))
    rows, cols, vals = [], [], []
    for da, sa in ends:
        for db, sb in ends:
            rows.append(np.repeat(da, 3))
            cols.append(np.tile(db, 3))
            vals.append((sa * sb * kd).ravel())
    return rows, cols, vals


def _assemble(model, triplets) -> sp.csr_matrix:
    n = 3 * model.n_nodes
    r = np.concatenate([t[0] for t in triplets]) if triplets else np.zeros(0, int)
    c = np.concatenate([t[1] for t in triplets]) if triplets else np.zeros(0, int)
    v = np.concatenate([t[2] for t in triplets]) if triplets else np.zeros(0)
    return free_projector(model, sp.coo_matrix((v, (r, c)), shape=(n, n)))


def _dofs3(node: int) -> np.ndarray:
    return 3 * int(node) + np.arange(3)


def abutment_springs(model) -> sp.csr_matrix:
    """Abutment clip springs between the backplate ears and the bracket [N/m], free DOFs.

    Tangential, radial and axial springs (``abutment.*_stiffness`` of the spec), shared equally by
    the ear nodes of each backplate end: ``model.springs["abutment"]`` where the model has it
    (attached to the rigid bracket), else rebuilt as springs to the bracket's point node.
    """
    from oracle.fe.geometry import PAD_TAGS

    springs = getattr(model, "springs", None) or {}
    if "abutment" in springs:
        return sp.csr_matrix(springs["abutment"])

    s, geo = model.spec, model.geometry
    off = node_offsets(model)
    bracket = int(off[4])
    trip = []
    for pm, o in ((geo.inner_pad, off[1]), (geo.outer_pad, off[2])):
        pol = pm.polar
        zb = pol[pm.element_nodes()[:, pm.element_tags == PAD_TAGS["backplate"]].ravel(), 2]
        zlo, zhi = zb.min(), zb.max()
        for th in geo.backplate_theta:
            ear = np.nonzero((np.abs(pol[:, 1] - th) < 1e-9) & (pol[:, 2] >= zlo - 1e-12) & (pol[:, 2] <= zhi + 1e-12))[0]
            w = 1.0 / ear.size
            dirs = ((np.array([-np.sin(th), np.cos(th), 0.0]), s["abutment.tangential_stiffness"]),
                    (np.array([np.cos(th), np.sin(th), 0.0]), s["abutment.radial_stiffness"]),
                    (np.array([0.0, 0.0, 1.0]), s["abutment.axial_stiffness"]))
            for nd in ear:
                for d, k in dirs:
                    trip.append(_spring_triplets(_dofs3(o + nd), _dofs3(bracket), d, k * w))
    return _assemble(model, [tuple(np.concatenate(x) for x in t) for t in trip])


def calliper_springs(model) -> sp.csr_matrix:
    """Piston (inboard back face) and finger (outboard back face) springs to the calliper node
    [N/m], free DOFs: axial springs weighted by the consistent back-face area
    (``model.springs["piston_finger"]`` where the model has it)."""
    from oracle.fe.assembly import facet_weights

    springs = getattr(model, "springs", None) or {}
    if "piston_finger" in springs:
        return sp.csr_matrix(springs["piston_finger"])

    s, geo = model.spec, model.geometry
    off = node_offsets(model)
    calliper = int(off[3])
    ez = np.array([0.0, 0.0, 1.0])
    trip = []
    for pm, o, plane, kname in ((geo.inner_pad, off[1], geo.planes["inner_back"], "calliper.piston_stiffness"),
                                (geo.outer_pad, off[2], geo.planes["outer_back"], "calliper.finger_stiffness")):
        w = facet_weights(pm, plane, geo.lining_theta)
        idx = np.nonzero(w > 0)[0]
        for nd, wi in zip(idx, w[idx] / w.sum()):
            trip.append(_spring_triplets(_dofs3(o + nd), _dofs3(calliper), ez, s[kname] * wi))
    return _assemble(model, [tuple(np.concatenate(x) for x in t) for t in trip])


def lumped_mass(model, component: str) -> sp.csr_matrix:
    """Mass matrix of a lumped body per kg of its mass [kg per kg], free DOFs.

    ``component`` is ``"calliper"`` or ``"bracket"``: unit mass on its three translations and,
    where the body is rigid with rotations (``model.lumped``), its rotary inertia divided by its
    mass on the rotation DOFs (the radii of gyration held: a mass error of the whole body).
    """
    lumped = getattr(model, "lumped", None) or {}
    if component not in ("calliper", "bracket"):
        raise ValueError(f"lumped component must be 'calliper' or 'bracket', got {component!r}")
    n = 3 * model.n_nodes
    if component in lumped:
        b = lumped[component]
        t, r = _dofs3(b.node), _dofs3(b.rotation_node)
        rows = np.concatenate([t, np.repeat(r, 3)])
        cols = np.concatenate([t, np.tile(r, 3)])
        vals = np.concatenate([np.ones(3), (np.asarray(b.inertia, float) / b.mass).ravel()])
    else:
        off = node_offsets(model)
        node = {"calliper": int(off[3]), "bracket": int(off[4])}[component]
        rows = cols = _dofs3(node)
        vals = np.ones(3)
    return free_projector(model, sp.coo_matrix((vals, (rows, cols)), shape=(n, n)))


def ring_sector_stiffness(model, *, factor: float, theta_range: tuple[float, float]) -> sp.csr_matrix:
    """Stiffness change [N/m] of scaling the friction-ring elements of one angular sector by ``factor``.

    A local modification *outside* the candidate library (a casting flaw, a crack-weakened or a
    locally stiffer region of the ring): ``(factor - 1)`` times the elastic stiffness of the ring
    elements whose centroid angle lies in ``theta_range`` [rad] (``(lo, hi)``, ``-pi <= lo < hi <= pi``),
    free DOFs. It breaks the rotor's axial symmetry, which no candidate does.
    """
    from oracle.fe.assembly import stiffness_matrices
    from oracle.fe.geometry import ROTOR_TAGS
    from oracle.fe.materials import transversely_isotropic_D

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
    D = transversely_isotropic_D(s["rotor.ring_material.E_in_plane"], s["rotor.ring_material.E_normal"],
                                 s["rotor.ring_material.G_transverse"], s["rotor.ring_material.nu_in_plane"],
                                 s["rotor.ring_material.nu_normal"])
    (K,) = stiffness_matrices(rot, [D], sel)
    n = 3 * model.n_nodes
    K = K.tocoo()
    return (float(factor) - 1.0) * free_projector(model, sp.coo_matrix((K.data, (K.row, K.col)), shape=(n, n)))
