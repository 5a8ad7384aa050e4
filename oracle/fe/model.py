"""The assembled brake model with a fixed topology: DOF map, mass, stiffness parts, contact pairs.

:func:`build_model` does everything that does not depend on a realisation, once per spec:
meshes, the consistent mass, the elastic stiffness of every non-lining part, the five lining
stiffness matrices of :func:`oracle.fe.materials.voigt_basis` (so any lining
``E_x, E_z, G_xz`` costs a linear combination), springs (abutment clips, calliper, bracket, hub),
the pressure load per pascal, the node-to-node contact pairs and the observation DOFs.

DOF layout: node ``k`` of the whole model owns DOFs ``3k, 3k+1, 3k+2``. Nodes are numbered rotor,
inboard pad, outboard pad, calliper, bracket, calliper rotation, bracket rotation. The solid nodes
and the two lumped *translation* nodes carry displacements (x, y, z) [m]; the two *rotation* nodes
(:data:`COMPONENTS` ``"calliper_rotation"``, ``"bracket_rotation"``, last, so the DOF indices of
everything else do not depend on them) carry the small rotations (about x, y, z) [rad] of the
lumped body. Matrices are returned on the *free* DOFs (``BrakeModel.free``; the bolt-circle clamp
removes the rest); ``observation_dofs`` and the contact-pair DOFs are free-DOF indices.

Lumped bodies (calliper, bracket) are rigid bodies of 6 DOFs: translation ``u`` of a reference
point ``x_b`` (its centre of mass) and rotation ``theta``, with mass ``m`` and a diagonal rotary
inertia ``m k_i^2`` about the radial, tangential and axial axes at the pads' centre angle
(radii of gyration ``k_i`` from the spec). Every spring of a lumped body is a zero-length spring
between a point ``x`` of another part and the body's material point at the same place, which moves
by rigid-body kinematics,

.. math:: u(x) = u_b + \\theta \\times (x - x_b),

so a rigid motion of the whole brake strains no spring: abutment clips act at the backplate-ear
nodes, piston and fingers at the backplate back-face nodes, the two guide pins at two points
``pin_spacing`` apart tangentially, shared by calliper and bracket. The grounded bracket sits on a
6-DOF bushing at its reference point (``mount_stiffness`` per direction, ``mount_stiffness *
mount_lever**2`` per rotation axis). A body whose rotations were left out would be a point that
cannot turn, i.e. rotations held by ground: a free-free brake would then have three rigid modes,
not six.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from oracle.fe.assembly import cylindrical_stiffness, element_volumes, facet_weights, mass_matrix, stiffness_matrices
from oracle.fe.cylindrical import cylindrically_orthotropic_D
from oracle.fe.geometry import PAD_TAGS, ROTOR_TAGS, BrakeGeometry, build_geometry, ring_cheek_elements
from oracle.fe.materials import isotropic_D, transversely_isotropic_D, voigt_basis, voigt_coefficients
from oracle.fe.spec import RING_ORTHOTROPY, BrakeSpec

__all__ = ["BrakeModel", "ContactPairs", "LumpedBody", "build_model", "lining_D", "rigid_body_motions", "rotor_stiffness",
           "ring_material_D", "rigid_attachment", "COMPONENTS", "ENERGY_GROUPS", "LUMPED_BODIES"]

#: component labels, in node-numbering order; the last two label the rotation nodes of the lumped bodies
COMPONENTS = ("rotor", "inner_pad", "outer_pad", "calliper", "bracket", "calliper_rotation", "bracket_rotation")
#: the lumped rigid bodies: name -> (translation component, rotation component), indices into COMPONENTS
LUMPED_BODIES = {"calliper": (3, 5), "bracket": (4, 6)}
#: finer labels for modal energy fractions (DESIGN.md: rotor, in-plane, top hat, pads, calliper, bracket)
ENERGY_GROUPS = ("rotor_out_of_plane", "rotor_in_plane", "top_hat", "inner_pad", "outer_pad", "calliper", "bracket")


def lining_D(E_x: float, E_z: float, G_xz: float, nu_xy: float, nu_zx: float) -> np.ndarray:
    """Voigt matrix of the pad lining (transversely isotropic about the pad normal z), (6, 6) [Pa]."""
    return transversely_isotropic_D(E_x, E_z, G_xz, nu_xy, nu_zx)


@dataclass(frozen=True)
class ContactPairs:
    """Node-to-node contact pairs between lining faces and rotor faces.

    Attributes (all shape (n_pairs,))
    ----------
    pad_dof, rotor_dof : ndarray of int
        Free-DOF index of the z DOF of the lining node and of the facing rotor node.
    pad_xy, rotor_xy : ndarray of int, shape (n_pairs, 2)
        Free-DOF indices of their x and y DOFs.
    sign : ndarray of float
        +1 for the inboard pad (its normal towards the rotor is +z), -1 for the outboard pad.
    area : ndarray [m^2]
        Consistent tributary area of the lining node.
    radius, theta : ndarray [m, rad]
        Polar position of the pair.
    pad : ndarray of int
        0 inboard, 1 outboard.
    """

    pad_dof: np.ndarray
    rotor_dof: np.ndarray
    pad_xy: np.ndarray
    rotor_xy: np.ndarray
    sign: np.ndarray
    area: np.ndarray
    radius: np.ndarray
    theta: np.ndarray
    pad: np.ndarray

    @property
    def n(self) -> int:
        return int(self.pad_dof.size)


@dataclass(frozen=True)
class LumpedBody:
    """A lumped rigid body (calliper or bracket) of the model.

    Attributes
    ----------
    name : str
        ``"calliper"`` or ``"bracket"``.
    node, rotation_node : int
        Whole-model node of its translations (x, y, z) [m] and of its rotations (about x, y, z) [rad].
    position : ndarray, shape (3,) [m]
        Reference point (centre of mass); also the coordinates of both nodes.
    mass : float [kg]
    inertia : ndarray, shape (3, 3) [kg m^2]
        Rotary inertia about the reference point in global axes, ``Q diag(m k^2) Q^T`` with ``Q``
        the radial, tangential and axial unit vectors at the pads' centre angle.
    """

    name: str
    node: int
    rotation_node: int
    position: np.ndarray
    mass: float
    inertia: np.ndarray


@dataclass(frozen=True)
class BrakeModel:
    """Everything of the brake FE model that no realisation changes.

    Attributes
    ----------
    spec : BrakeSpec
    geometry : BrakeGeometry
    n_nodes : int
        All nodes, lumped ones included.
    coords : ndarray, shape (n_nodes, 3) [m]
    node_component : ndarray of int, shape (n_nodes,)
        Index into :data:`COMPONENTS`.
    free : ndarray of int, shape (n_free,)
        All-DOF index of every free DOF.
    M : csr_matrix, shape (n_free, n_free) [kg]
    K_fixed : csr_matrix [N/m]
        Elastic stiffness of rotor and backplates plus all springs (dynamic model).
    K_lining : tuple of 5 csr_matrix [m]
        Lining stiffness per unit Voigt coefficient (D11, D12, D13, D33, D44).
    K_static_fixed : csr_matrix [N/m]
        Like ``K_fixed`` without calliper springs and axial clip springs (static preload model).
    static_dofs : ndarray of int
        Free DOFs of the static model (calliper DOFs excluded).
    f_pressure : ndarray, shape (n_free,) [N/Pa]
        Load of a unit pressure on both backplates, towards the rotor.
    loaded_area : ndarray, shape (2,) [m^2]
        Pressurised area per pad (inboard, outboard).
    pairs : ContactPairs
    observation_dofs : ndarray of int
        Free DOFs kept in mode shapes of every realisation (all 3 DOFs of the nodes of
        :func:`_observation_nodes` and the translations of the two lumped bodies; their
        rotations are not observed), sorted.
    dof_group : ndarray of int, shape (n_free,)
        Index into :data:`ENERGY_GROUPS`.
    volumes : dict of str -> float [m^3]
        Per part: ``rotor_ring`` (the friction ring's ``ring_material``: the whole ring when it is
        homogenised, the vane layer when ``rotor.cheek_thickness > 0``), ``ring_cheeks`` (0 when
        homogenised), ``top_hat``, and each pad's lining and backplate.
    densities : dict of str -> float [kg/m^3]
        The same parts' densities.
    masses : dict of str -> float [kg]
        Per component of :data:`COMPONENTS` but the rotation nodes, from ``M`` (translations).
    lumped : dict of str -> LumpedBody
        ``"calliper"`` and ``"bracket"``.
    springs : dict of str -> csr_matrix, each (n_free, n_free) [N/m]
        The spring families summed into ``K_fixed`` (dynamic model): ``"abutment"`` (clips),
        ``"piston_finger"``, ``"pins"``, ``"mount"`` (bracket to ground, zero when free) and
        ``"hub"`` (rotor hub springs, zero unless ``rotor.mounting = "hub_spring"``).
    """

    spec: BrakeSpec
    geometry: BrakeGeometry
    n_nodes: int
    coords: np.ndarray
    node_component: np.ndarray
    free: np.ndarray
    M: sp.csr_matrix
    K_fixed: sp.csr_matrix
    K_lining: tuple
    K_static_fixed: sp.csr_matrix
    static_dofs: np.ndarray
    f_pressure: np.ndarray
    loaded_area: np.ndarray
    pairs: ContactPairs
    observation_dofs: np.ndarray
    dof_group: np.ndarray
    volumes: dict
    densities: dict
    masses: dict
    lumped: dict = field(default_factory=dict)
    springs: dict = field(default_factory=dict, repr=False, compare=False)
    timings: dict = field(default_factory=dict)
    cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_dof(self) -> int:
        """Number of free DOFs."""
        return int(self.free.size)

    def lining_coefficients(self, E_x: float, E_z: float, G_xz: float) -> np.ndarray:
        """Coefficients [Pa] of ``K_lining`` for the given moduli [Pa]: the lining stiffness is
        ``sum_k c[k] * K_lining[k]`` (Poisson ratios from the spec)."""
        return np.asarray(voigt_coefficients(lining_D(E_x, E_z, G_xz, self.spec["pads.lining.nu_xy"],
                                                      self.spec["pads.lining.nu_zx"])), float)

    def lining_stiffness(self, E_x: float, E_z: float, G_xz: float) -> sp.csr_matrix:
        """Lining stiffness of both pads for the given moduli [Pa], Poisson ratios from the spec."""
        c = self.lining_coefficients(E_x, E_z, G_xz)
        K = self.K_lining[0] * c[0]
        for ck, Kk in zip(c[1:], self.K_lining[1:]):
            K = K + Kk * ck
        return K.tocsr()

    @property
    def rotation_dofs(self) -> np.ndarray:
        """Free DOFs that are rotations [rad] of the lumped bodies (the rest are displacements [m])."""
        comp = self.node_component[self.free // 3]
        return np.nonzero(np.isin(comp, [r for _, r in LUMPED_BODIES.values()]))[0]

    def rigid_body_motions(self, about=(0.0, 0.0, 0.0)) -> np.ndarray:
        """The six analytic rigid-body motions on the free DOFs, shape (n_free, 6).

        See :func:`rigid_body_motions`; clamped DOFs are dropped (the vectors are then rigid
        motions of the free-free model only).
        """
        return rigid_body_motions(self.coords, self.node_component, about)[self.free]

    def free_index(self, all_dofs) -> np.ndarray:
        """Free-DOF index of all-DOF indices (-1 where clamped)."""
        inv = np.full(3 * self.n_nodes, -1, dtype=np.int64)
        inv[self.free] = np.arange(self.free.size)
        return inv[np.asarray(all_dofs, dtype=np.int64)]


def _skew(r) -> np.ndarray:
    """Cross-product matrix of ``r``: ``_skew(r) @ v == np.cross(r, v)``, shape (3, 3)."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def rigid_attachment(body: LumpedBody, point) -> tuple[np.ndarray, np.ndarray]:
    """DOFs and kinematics of the material point of a rigid lumped body at ``point``.

    Parameters
    ----------
    body : LumpedBody
    point : array_like, shape (3,) [m]

    Returns
    -------
    dofs : ndarray of int, shape (6,)
        All-DOF indices (translations, then rotations of the body).
    G : ndarray, shape (3, 6)
        ``u(point) = G @ q`` with ``q`` the six body DOFs: ``[I | -skew(point - position)]``,
        i.e. :math:`u_b + \\theta \\times (x - x_b)`.
    """
    r = np.asarray(point, float) - body.position
    dofs = np.concatenate([_dofs3(body.node), _dofs3(body.rotation_node)])
    return dofs, np.hstack([np.eye(3), -_skew(r)])


def rigid_body_motions(coords, node_component, about=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The six rigid-body motions of the whole model on all DOFs, shape (3 n_nodes, 6).

    Columns: unit translations along x, y, z [m]; unit rotations [rad] about the x, y, z axes
    through ``about``, i.e. :math:`e_j \\times (x - a)` on every displacement node and the unit
    rotation ``e_j`` on the rotation nodes of the lumped bodies (their translation nodes move
    like any point at their reference position).

    Parameters
    ----------
    coords : ndarray, shape (n_nodes, 3) [m]
    node_component : ndarray of int, shape (n_nodes,)
        Index into :data:`COMPONENTS`.
    about : array_like, shape (3,) [m]
    """
    X = np.asarray(coords, float) - np.asarray(about, float)
    is_rot = np.isin(node_component, [r for _, r in LUMPED_BODIES.values()])
    n = X.shape[0]
    R = np.zeros((n, 3, 6))
    for j in range(3):
        e = np.eye(3)[j]
        R[~is_rot, j, j] = 1.0
        R[~is_rot, :, 3 + j] = np.cross(e, X[~is_rot])
        R[is_rot, j, 3 + j] = 1.0
    return R.reshape(3 * n, 6)


class _Springs:
    """Collects spring stiffness triplets between attachment points (or to ground).

    An *end* is ``(dofs, G)``: the displacement of the spring's end point is ``G @ q[dofs]``
    (``G`` of shape (3, len(dofs))); a solid node is ``(its 3 DOFs, I)``, a point of a lumped
    rigid body :func:`rigid_attachment`. A spring of stiffness ``k`` along unit ``d`` stores the
    energy ``k/2 (d . (u_a - u_b))^2``.
    """

    def __init__(self):
        self.r, self.c, self.v = [], [], []

    def add(self, a, b, d, k):
        """Spring of stiffness ``k`` [N/m] along unit ``d`` between the ends ``a`` and ``b`` (None = ground).

        ``a`` and ``b`` are ends (see the class docstring) or bare DOF triples (a node, ``G = I``).
        """
        d = np.asarray(d, float)
        dofs, coef = [], []
        for end, sgn in ((a, 1.0), (b, -1.0)):
            if end is None:
                continue
            dd, G = end if isinstance(end, tuple) else (np.asarray(end), np.eye(3))
            dofs.append(np.asarray(dd, dtype=np.int64))
            coef.append(sgn * (d @ G))
        dofs, coef = np.concatenate(dofs), np.concatenate(coef)
        self.r.append(np.repeat(dofs, dofs.size))
        self.c.append(np.tile(dofs, dofs.size))
        self.v.append(k * np.outer(coef, coef).ravel())

    def matrix(self, n):
        if not self.r:
            return sp.csr_matrix((n, n))
        return sp.coo_matrix((np.concatenate(self.v), (np.concatenate(self.r), np.concatenate(self.c))),
                             shape=(n, n)).tocsr()


def _dofs3(node):
    return 3 * int(node) + np.arange(3)


def _unit_theta(th):
    return np.array([-np.sin(th), np.cos(th), 0.0])


def _unit_r(th):
    return np.array([np.cos(th), np.sin(th), 0.0])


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
    G_tz, nu_p, nu_z = s["rotor.ring_material.G_transverse"], s["rotor.ring_material.nu_in_plane"], s["rotor.ring_material.nu_normal"]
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


def _block(A: sp.spmatrix, offset: int, n: int) -> sp.csr_matrix:
    A = A.tocoo()
    return sp.coo_matrix((A.data, (A.row + offset, A.col + offset)), shape=(n, n)).tocsr()


def _nearest_on(polar: np.ndarray, cand: np.ndarray, r: float, th: float, r_ref: float) -> int:
    """Node of ``cand`` nearest to the polar point ``(r, th)`` (arc length measured at ``r_ref``)."""
    dth = np.angle(np.exp(1j * (polar[cand, 1] - th)))
    return int(cand[np.argmin(np.hypot(polar[cand, 0] - r, r_ref * dth))])


def _observation_nodes(s: BrakeSpec, geo: BrakeGeometry, off: np.ndarray, pad_centre: tuple) -> list:
    """Nodes (whole-model numbering) whose 3 DOFs are kept in the mode shapes, lumped nodes excluded.

    * rotor friction ring, both faces (``z = 0`` and ``z = ring_thickness``), on three rings: the
      ring's inner radius, the face radius nearest to the middle of the ring, its outer radius;
      each ring at the mesh's ``n_theta`` vertex angles (nodal diameters up to
      ``(n_theta - 1) // 2``, nodal circles from the radial profile);
    * top hat: one ring at the hat wall's inner radius, at the node height nearest to the middle of
      the wall between the friction ring and the flange, at the vertex angles;
    * each pad: lining contact surface and backplate back face, on a grid of 3 radii (pad inner,
      middle, outer) x 5 angles evenly across the lining arc (nearest nodes).

    On the coarse mesh (``n_theta = 24``) that is 144 + 24 + 60 nodes, on the default mesh
    (``n_theta = 60``) 360 + 60 + 60 nodes; with the two lumped nodes 690 and 1446 DOFs.

    Parameters
    ----------
    s : BrakeSpec
    geo : BrakeGeometry
    off : ndarray of int
        First node of rotor, inboard pad, outboard pad, calliper, bracket in the whole model.
    pad_centre : (float, float)
        Middle radius [m] and centre angle [rad] of the pads.

    Returns
    -------
    list of int
    """
    tol = 1e-9
    rot = geo.rotor
    pol = rot.polar
    vert = np.linspace(0.0, 2 * np.pi, s.mesh_params()["n_theta"], endpoint=False)
    nodes: list = []

    def ring(on_surface, r_target):
        radii = np.unique(pol[on_surface, 0])
        r = radii[np.argmin(np.abs(radii - r_target))]
        cand = on_surface[np.abs(pol[on_surface, 0] - r) < tol]
        return [_nearest_on(pol, cand, r, a, r) for a in vert]

    r_in, r_out = s["rotor.ring_inner_radius"], s["rotor.outer_radius"]
    for zf in (0.0, s["rotor.ring_thickness"]):
        face = np.nonzero((np.abs(pol[:, 2] - zf) < tol) & (pol[:, 0] >= r_in - tol))[0]
        for r_target in (r_in, 0.5 * (r_in + r_out), r_out):
            nodes.extend(ring(face, r_target))
    r_hat = r_in - s["rotor.hat_wall_thickness"]
    wall = np.nonzero(np.abs(pol[:, 0] - r_hat) < tol)[0]
    z_mid = 0.5 * (s["rotor.ring_thickness"] + s["rotor.hat_height"] - s["rotor.flange_thickness"])
    zs = np.unique(pol[wall, 2])
    z_hat = zs[np.argmin(np.abs(zs - z_mid))]
    nodes.extend(ring(wall[np.abs(pol[wall, 2] - z_hat) < tol], r_hat))

    r_c, _ = pad_centre
    radii = (s["pads.inner_radius"], r_c, s["pads.outer_radius"])
    angles = np.linspace(geo.lining_theta[0], geo.lining_theta[1], 5)
    for pm, o, planes in ((geo.inner_pad, off[1], ("inner_contact", "inner_back")),
                          (geo.outer_pad, off[2], ("outer_contact", "outer_back"))):
        for plane in planes:
            cand = np.nonzero(np.abs(pm.polar[:, 2] - geo.planes[plane]) < tol)[0]
            nodes.extend(int(o) + _nearest_on(pm.polar, cand, r, t, r_c) for r in radii for t in angles)
    return nodes


def build_model(spec: BrakeSpec) -> BrakeModel:
    """Assemble the brake model of a spec (see the module docstring).

    Parameters
    ----------
    spec : BrakeSpec

    Returns
    -------
    BrakeModel
    """
    import time

    t0 = time.perf_counter()
    s = spec
    geo: BrakeGeometry = build_geometry(spec)
    t_mesh = time.perf_counter() - t0
    rot, ip, op = geo.rotor, geo.inner_pad, geo.outer_pad
    off = np.cumsum([0, rot.n_nodes, ip.n_nodes, op.n_nodes, 1, 1, 1, 1])
    n_nodes = int(off[-1])
    n = 3 * n_nodes
    coords = np.zeros((n_nodes, 3))
    coords[off[0]:off[1]] = rot.coords
    coords[off[1]:off[2]] = ip.coords
    coords[off[2]:off[3]] = op.coords
    th_c = 0.5 * (geo.lining_theta[0] + geo.lining_theta[1])
    r_c = 0.5 * (s["pads.inner_radius"] + s["pads.outer_radius"])
    z_mid = 0.5 * s["rotor.ring_thickness"]
    axes = np.column_stack([_unit_r(th_c), _unit_theta(th_c), [0.0, 0.0, 1.0]])  # radial, tangential, axial
    lumped = {}
    for name, r_ref in (("calliper", r_c), ("bracket", r_c - 0.05)):
        tc, rc = LUMPED_BODIES[name]
        k = np.array([s[f"{name}.gyration_radius_{a}"] for a in ("radial", "tangential", "axial")])
        m_b = s[f"{name}.mass"]
        lumped[name] = LumpedBody(name=name, node=int(off[tc]), rotation_node=int(off[rc]),
                                  position=np.array([r_ref * np.cos(th_c), r_ref * np.sin(th_c), z_mid]),
                                  mass=m_b, inertia=axes @ np.diag(m_b * k**2) @ axes.T)
        coords[off[tc]] = coords[off[rc]] = lumped[name].position
    calliper, bracket = lumped["calliper"], lumped["bracket"]
    node_component = np.repeat(np.arange(len(COMPONENTS)), np.diff(off))

    # --- materials
    D_bp = isotropic_D(s["pads.backplate.E"], s["pads.backplate.nu"])
    # a ventilated ring's cheeks are solid cast iron like the hat (one casting); the vane layer
    # between them (or the whole homogenised ring) is ring_material
    rho = {"ring": s["rotor.ring_material.density"], "hat": s["rotor.hat_material.density"],
           "lining": s["pads.lining.density"], "backplate": s["pads.backplate.density"]}

    # --- elastic parts and mass
    t1 = time.perf_counter()
    ring_el = rot.element_tags == ROTOR_TAGS["ring"]
    hat_el = ~ring_el
    cheek_el = ring_cheek_elements(s, rot)
    core_el = ring_el & ~cheek_el
    iron_el = hat_el | cheek_el
    M_rot = mass_matrix(rot, rho["ring"], core_el) + mass_matrix(rot, rho["hat"], iron_el)
    K_el = _block(rotor_stiffness(s, rot, np.ones(rot.element_tags.shape, dtype=bool)), 0, n)
    M_all = _block(M_rot, 0, n)
    K_lin = [sp.csr_matrix((n, n)) for _ in range(5)]
    basis = voigt_basis()
    v_rot = element_volumes(rot)
    vol = {"rotor_ring": float(v_rot[core_el].sum()), "ring_cheeks": float(v_rot[cheek_el].sum()),
           "top_hat": float(v_rot[hat_el].sum())}
    for name, pm, o in (("inner", ip, off[1]), ("outer", op, off[2])):
        lin_el = pm.element_tags == PAD_TAGS["lining"]
        parts = stiffness_matrices(pm, list(basis), lin_el)
        for k in range(5):
            K_lin[k] = K_lin[k] + _block(parts[k], 3 * o, n)
        (K_b,) = stiffness_matrices(pm, [D_bp], ~lin_el)
        K_el = K_el + _block(K_b, 3 * o, n)
        M_all = M_all + _block(mass_matrix(pm, rho["lining"], lin_el) + mass_matrix(pm, rho["backplate"], ~lin_el), 3 * o, n)
        v = element_volumes(pm)
        vol[f"{name}_lining"] = float(v[lin_el].sum())
        vol[f"{name}_backplate"] = float(v[~lin_el].sum())
    md = np.zeros(n)
    rr, cc, vv = [], [], []
    for b in lumped.values():
        md[_dofs3(b.node)] = b.mass
        rd = _dofs3(b.rotation_node)
        rr.append(np.repeat(rd, 3))
        cc.append(np.tile(rd, 3))
        vv.append(b.inertia.ravel())
    M_rotary = sp.coo_matrix((np.concatenate(vv), (np.concatenate(rr), np.concatenate(cc))), shape=(n, n))
    M_all = (M_all + sp.diags(md) + M_rotary).tocsr()
    t_asm = time.perf_counter() - t1

    # --- springs: zero-length, from a solid node (or a point) to the lumped body's material point there
    families = {name: _Springs() for name in ("abutment", "piston_finger", "pins", "mount", "hub")}
    stat = _Springs()
    ez = np.array([0.0, 0.0, 1.0])
    for pm, o in ((ip, off[1]), (op, off[2])):
        pol = pm.polar
        zb = pol[pm.element_nodes()[:, pm.element_tags == PAD_TAGS["backplate"]].ravel(), 2]
        zlo, zhi = zb.min(), zb.max()
        for th_end in geo.backplate_theta:
            ear = np.nonzero((np.abs(pol[:, 1] - th_end) < 1e-9) & (pol[:, 2] >= zlo - 1e-12) & (pol[:, 2] <= zhi + 1e-12))[0]
            w = 1.0 / ear.size
            for nd in ear:
                a3 = _dofs3(o + nd)
                b6 = rigid_attachment(bracket, coords[o + nd])
                for d, k, in_static in ((_unit_theta(th_end), s["abutment.tangential_stiffness"], True),
                                        (_unit_r(th_end), s["abutment.radial_stiffness"], True),
                                        (ez, s["abutment.axial_stiffness"], False)):
                    families["abutment"].add(a3, b6, d, k * w)
                    if in_static:
                        stat.add(a3, b6, d, k * w)
    # calliper: piston on the inboard back face, fingers on the outboard back face (dynamic only)
    for pm, o, plane, kname in ((ip, off[1], geo.planes["inner_back"], "calliper.piston_stiffness"),
                                (op, off[2], geo.planes["outer_back"], "calliper.finger_stiffness")):
        w = facet_weights(pm, plane, geo.lining_theta)
        idx = np.nonzero(w > 0)[0]
        for nd, wi in zip(idx, w[idx] / w.sum()):
            families["piston_finger"].add(_dofs3(o + nd), rigid_attachment(calliper, coords[o + nd]), ez, s[kname] * wi)
    # guide pins: two points pin_spacing apart tangentially about the calliper's reference point,
    # each joining the calliper to the bracket with half the pin stiffnesses
    for sgn in (-1.0, 1.0):
        x_pin = calliper.position + sgn * 0.5 * s["calliper.pin_spacing"] * _unit_theta(th_c)
        a6, b6 = rigid_attachment(calliper, x_pin), rigid_attachment(bracket, x_pin)
        for d, kname in ((_unit_theta(th_c), "calliper.pin_stiffness"), (_unit_r(th_c), "calliper.pin_stiffness"),
                         (ez, "calliper.pin_axial_stiffness")):
            families["pins"].add(a6, b6, d, 0.5 * s[kname])
    if s.choice("bracket.mounting") == "grounded":  # "free": no spring to ground (free-free checks)
        # a 6-DOF bushing at the reference point: translations and rotations (lever^2 x stiffness)
        k_t = s["bracket.mount_stiffness"]
        k_r = k_t * s["bracket.mount_lever"] ** 2
        for d in np.eye(3):
            for ends, k in (((_dofs3(bracket.node), None), k_t), ((_dofs3(bracket.rotation_node), None), k_r)):
                families["mount"].add(*ends, d, k)
                stat.add(*ends, d, k)
    # rotor mounting
    mounting = s.choice("rotor.mounting")
    on_bolt = np.nonzero((np.abs(rot.polar[:, 0] - s["rotor.bolt_circle_radius"]) < 1e-9)
                         & (rot.polar[:, 2] > s["rotor.hat_height"] - s["rotor.flange_thickness"] - 1e-9))[0]
    fixed = np.zeros(n, dtype=bool)
    if mounting == "bolt_circle":
        fixed[(3 * on_bolt[:, None] + np.arange(3)).ravel()] = True
    elif mounting == "hub_spring":
        k_node = s["rotor.hub_stiffness"] / on_bolt.size
        for nd in on_bolt:
            for d in np.eye(3):
                families["hub"].add(_dofs3(nd), None, d, k_node)
                stat.add(_dofs3(nd), None, d, k_node)
    free = np.nonzero(~fixed)[0]
    inv = np.full(n, -1, dtype=np.int64)
    inv[free] = np.arange(free.size)

    def red(A):
        return A.tocsr()[free][:, free].tocsr()

    spring_parts = {name: f.matrix(n) for name, f in families.items()}
    K_dyn_springs = sum(spring_parts.values(), sp.csr_matrix((n, n)))
    K_stat_springs = stat.matrix(n)

    # --- pressure load and contact pairs
    f_all = np.zeros(n)
    loaded = np.zeros(2)
    pair_lists = []
    for p_id, (pm, o, back, contact, sgn) in enumerate(
        ((ip, off[1], geo.planes["inner_back"], geo.planes["inner_contact"], +1.0),
         (op, off[2], geo.planes["outer_back"], geo.planes["outer_contact"], -1.0))
    ):
        wb = facet_weights(pm, back, geo.lining_theta)
        f_all[3 * (o + np.arange(pm.n_nodes)) + 2] += sgn * wb
        loaded[p_id] = wb.sum()
        wc = facet_weights(pm, contact)
        lin_nodes = np.nonzero(wc > 0)[0]
        on_face = np.nonzero(np.abs(rot.polar[:, 2] - contact) < 1e-9)[0]
        rp = rot.polar[on_face]
        tree = cKDTree(np.column_stack([rp[:, 0] * np.cos(rp[:, 1]), rp[:, 0] * np.sin(rp[:, 1])]))
        lp = pm.polar[lin_nodes]
        dist, j = tree.query(np.column_stack([lp[:, 0] * np.cos(lp[:, 1]), lp[:, 0] * np.sin(lp[:, 1])]))
        if np.any(dist > 1e-9):
            raise RuntimeError(f"lining nodes do not face rotor nodes (max offset {dist.max():.3g} m)")
        rnode = on_face[j]
        pair_lists.append(dict(pad_node=o + lin_nodes, rotor_node=rnode, sign=np.full(lin_nodes.size, sgn),
                               area=wc[lin_nodes], radius=lp[:, 0], theta=np.mod(lp[:, 1], 2 * np.pi),
                               pad=np.full(lin_nodes.size, p_id)))
    cat = {k: np.concatenate([pl[k] for pl in pair_lists]) for k in pair_lists[0]}
    pn, rn = cat["pad_node"].astype(np.int64), cat["rotor_node"].astype(np.int64)
    if np.any(inv[3 * rn + 2] < 0):
        raise RuntimeError("a rotor contact node is clamped")
    pairs = ContactPairs(
        pad_dof=inv[3 * pn + 2], rotor_dof=inv[3 * rn + 2],
        pad_xy=np.column_stack([inv[3 * pn], inv[3 * pn + 1]]),
        rotor_xy=np.column_stack([inv[3 * rn], inv[3 * rn + 1]]),
        sign=cat["sign"], area=cat["area"], radius=cat["radius"], theta=cat["theta"], pad=cat["pad"].astype(np.int64),
    )

    # --- observation DOFs (see _observation_nodes); the lumped bodies' translations, not their
    # rotations (observations are displacements; the count and indices are those of the
    # translation-only lumped nodes of earlier model versions)
    obs_nodes = _observation_nodes(s, geo, off, (r_c, th_c)) + [calliper.node, bracket.node]
    obs_all = (3 * np.asarray(obs_nodes)[:, None] + np.arange(3)).ravel()
    observation_dofs = np.unique(inv[obs_all])
    observation_dofs = observation_dofs[observation_dofs >= 0]

    # --- energy groups per free DOF
    comp = node_component[free // 3]
    direction = free % 3
    group = np.empty(free.size, dtype=np.int64)
    rotor_node_tag = np.full(rot.n_nodes, 0)
    en = rot.element_nodes()
    rotor_node_tag[en[:, hat_el].ravel()] = 1
    rotor_node_tag[en[:, ring_el].ravel()] = 0  # nodes shared by ring and hat count as ring
    is_rot = comp == 0
    hat_node = np.zeros(free.size, dtype=bool)
    hat_node[is_rot] = rotor_node_tag[free[is_rot] // 3] == 1
    group[is_rot & ~hat_node & (direction == 2)] = 0
    group[is_rot & ~hat_node & (direction != 2)] = 1
    group[is_rot & hat_node] = 2
    for c in (1, 2, 3, 4):
        group[comp == c] = c + 2
    for name, (tc, rc) in LUMPED_BODIES.items():  # a body's rotary kinetic energy is its own
        group[comp == rc] = ENERGY_GROUPS.index(name)

    # --- static model: everything but the calliper (its translations and rotations)
    static_dofs = np.nonzero(~np.isin(node_component[free // 3], LUMPED_BODIES["calliper"]))[0]
    masses = {}
    M_red = red(M_all)
    for name in ("rotor", "inner_pad", "outer_pad", "calliper", "bracket"):  # translation DOFs: the mass
        ci = COMPONENTS.index(name)
        d = np.nonzero(node_component[np.arange(n) // 3] == ci)[0]
        masses[name] = float(M_all[d][:, d].sum() / 3.0)
    dens = {"rotor_ring": rho["ring"], "ring_cheeks": rho["hat"], "top_hat": rho["hat"], "inner_lining": rho["lining"], "outer_lining": rho["lining"],
            "inner_backplate": rho["backplate"], "outer_backplate": rho["backplate"]}
    return BrakeModel(
        spec=spec, geometry=geo, n_nodes=n_nodes, coords=coords, node_component=node_component, free=free,
        M=M_red, K_fixed=red(K_el + K_dyn_springs), K_lining=tuple(red(K) for K in K_lin),
        K_static_fixed=red(K_el + K_stat_springs), static_dofs=static_dofs, f_pressure=f_all[free],
        loaded_area=loaded, pairs=pairs, observation_dofs=observation_dofs, dof_group=group,
        volumes=vol, densities=dens, masses=masses, lumped=lumped,
        springs={name: red(K) for name, K in spring_parts.items()},
        timings={"mesh_s": t_mesh, "assembly_s": t_asm, "total_s": time.perf_counter() - t0},
    )
