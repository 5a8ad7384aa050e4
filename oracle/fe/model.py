"""The assembled brake model with a fixed topology: DOF map, mass, stiffness parts, contact pairs.

:func:`build_model` does everything that does not depend on a realisation, once per spec:
meshes, the consistent mass, the elastic stiffness of every non-lining part, the five lining
stiffness matrices of :func:`oracle.fe.materials.voigt_basis` (so any lining
``E_x, E_z, G_xz`` costs a linear combination), springs (abutment clips, calliper, bracket, hub),
the pressure load per pascal, the node-to-node contact pairs and the observation DOFs.

``calliper.model = "fe"`` replaces the two lumped bodies by the finite-element calliper and bracket
of :mod:`oracle.fe.housing` (their nodes are the ``calliper`` and ``bracket`` components, the two
rotation components are empty) joined by the springs of :mod:`oracle.fe.housing_joints`; what
follows describes the default, ``"rigid"``.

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
(:mod:`oracle.fe.springs`) between a point ``x`` of another part and the body's material point at
the same place, which moves by rigid-body kinematics,

.. math:: u(x) = u_b + \\theta \\times (x - x_b),

so a rigid motion of the whole brake strains no spring: abutment clips act at the backplate-ear
nodes, piston and fingers at the backplate back-face nodes, the two guide pins at two points
``pin_spacing`` apart tangentially, shared by calliper and bracket. The grounded bracket sits on a
6-DOF bushing at its reference point (``mount_stiffness`` per direction, ``mount_stiffness *
mount_lever**2`` per rotation axis). A body whose rotations were left out would be a point that
cannot turn, i.e. rotations held by ground: a free-free brake would then have three rigid modes,
not six.

:func:`build_model` composes one function per step: node layout and lumped bodies, elastic parts
and mass (rotor materials in :mod:`oracle.fe.rotor_material`), springs, the clamp, pressure load
and contact pairs, observation DOFs (:mod:`oracle.fe.observation`), energy groups and the static
model. Its :attr:`BrakeModel.cache` (:mod:`oracle.fe.model_cache`) holds what realisations
compute once per model.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from oracle.fe.assembly import element_volumes, facet_weights, mass_matrix, stiffness_matrices
from oracle.fe.geometry import PAD_TAGS, ROTOR_TAGS, BrakeGeometry, build_geometry, ring_cheek_elements
from oracle.fe.materials import isotropic_D, transversely_isotropic_D, voigt_basis, voigt_coefficients
from oracle.fe.housing import HousingParts, housing_parts, part_matrices
from oracle.fe.housing_joints import housing_spring_matrices
from oracle.fe.model_cache import ModelCache
from oracle.fe.observation import observation_nodes, spread_nodes
from oracle.fe.rotor_material import rotor_stiffness
from oracle.fe.spec import BrakeSpec
from oracle.fe.springs import node_dofs, spring_matrices, unit_radial, unit_tangential

__all__ = ["BrakeModel", "ContactPairs", "LumpedBody", "build_model", "lining_D", "rigid_body_motions", "COMPONENTS",
           "ENERGY_GROUPS", "LUMPED_BODIES"]

#: component labels, in node-numbering order; the last two label the rotation nodes of the lumped bodies
COMPONENTS = ("rotor", "inner_pad", "outer_pad", "calliper", "bracket", "calliper_rotation", "bracket_rotation")
#: the lumped rigid bodies: name -> (translation component, rotation component), indices into COMPONENTS
LUMPED_BODIES = {"calliper": (3, 5), "bracket": (4, 6)}
#: observed nodes of each FE part (calliper, bracket) in the mode shapes
HOUSING_OBSERVED = 24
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
        :func:`oracle.fe.observation.observation_nodes` and the translations of the two lumped bodies; their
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
        ``"calliper"`` and ``"bracket"`` when they are rigid (``calliper.model = "rigid"``), empty
        when they are finite elements.
    springs : dict of str -> csr_matrix, each (n_free, n_free) [N/m]
        The spring families summed into ``K_fixed`` (dynamic model): ``"abutment"`` (clips),
        ``"piston_finger"``, ``"pins"``, ``"mount"`` (bracket to ground, zero when free) and
        ``"hub"`` (rotor hub springs, zero unless ``rotor.mounting = "hub_spring"``).
    timings : dict of str -> float [s]
        Build times (:func:`build_model`).
    cache : ModelCache
        What realisations compute once per model and reuse (nominal modes, static bases, the
        rotor's condensed contact stiffness, ...): every slot and its key in
        :mod:`oracle.fe.model_cache`. Created empty with the model; not part of its value
        (``repr=False, compare=False``).
    housing : HousingParts or None
        The FE calliper and bracket (``calliper.model = "fe"``, :mod:`oracle.fe.housing`), else None.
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
    cache: ModelCache = field(default_factory=ModelCache, repr=False, compare=False)
    housing: HousingParts | None = field(default=None, repr=False, compare=False)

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
        for ck, Kk in zip(c[1:], self.K_lining[1:], strict=True):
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


def _block(A: sp.spmatrix, offset: int, n: int) -> sp.csr_matrix:
    A = A.tocoo()
    return sp.coo_matrix((A.data, (A.row + offset, A.col + offset)), shape=(n, n)).tocsr()


@dataclass(frozen=True)
class _Layout:
    """Node numbering and lumped bodies of a model (the first step of :func:`build_model`).

    Attributes
    ----------
    off : ndarray of int, shape (8,)
        First node of each of :data:`COMPONENTS` in the whole model, then the node count.
    coords : ndarray, shape (n_nodes, 3) [m]
    node_component : ndarray of int, shape (n_nodes,)
    lumped : dict of str -> LumpedBody
    pad_radius, pad_angle : float [m], [rad]
        Middle radius and centre angle of the pads.
    """

    off: np.ndarray
    coords: np.ndarray
    node_component: np.ndarray
    lumped: dict
    pad_radius: float
    pad_angle: float

    @property
    def n_nodes(self) -> int:
        return int(self.off[-1])

    @property
    def n(self) -> int:
        """All DOFs (3 per node)."""
        return 3 * self.n_nodes


def _node_layout(s: BrakeSpec, geo: BrakeGeometry, housing: HousingParts | None) -> _Layout:
    """Number the nodes (rotor, pads, then calliper and bracket) and place the lumped rigid bodies.

    With ``housing`` (``calliper.model = "fe"``) the calliper and bracket components are its two
    meshes' nodes and the rotation components are empty; else each lumped body has one
    translation and one rotation node.
    """
    rot, ip, op = geo.rotor, geo.inner_pad, geo.outer_pad
    if housing is None:
        off = np.cumsum([0, rot.n_nodes, ip.n_nodes, op.n_nodes, 1, 1, 1, 1])
    else:
        off = np.cumsum([0, rot.n_nodes, ip.n_nodes, op.n_nodes, housing.calliper.n_nodes, housing.bracket.n_nodes,
                         0, 0])
    n_nodes = int(off[-1])
    coords = np.zeros((n_nodes, 3))
    coords[off[0]:off[1]] = rot.coords
    coords[off[1]:off[2]] = ip.coords
    coords[off[2]:off[3]] = op.coords
    th_c = 0.5 * (geo.lining_theta[0] + geo.lining_theta[1])
    r_c = 0.5 * (s["pads.inner_radius"] + s["pads.outer_radius"])
    z_mid = 0.5 * s["rotor.ring_thickness"]
    axes = np.column_stack([unit_radial(th_c), unit_tangential(th_c), [0.0, 0.0, 1.0]])  # radial, tangential, axial
    lumped = {}
    node_component = np.repeat(np.arange(len(COMPONENTS)), np.diff(off))
    if housing is not None:
        coords[off[3]:off[4]] = housing.calliper.coords
        coords[off[4]:off[5]] = housing.bracket.coords
        return _Layout(off=off, coords=coords, node_component=node_component, lumped=lumped, pad_radius=r_c,
                       pad_angle=th_c)
    for name, r_ref in (("calliper", r_c), ("bracket", r_c - 0.05)):
        tc, rc = LUMPED_BODIES[name]
        k = np.array([s[f"{name}.gyration_radius_{a}"] for a in ("radial", "tangential", "axial")])
        m_b = s[f"{name}.mass"]
        lumped[name] = LumpedBody(name=name, node=int(off[tc]), rotation_node=int(off[rc]),
                                  position=np.array([r_ref * np.cos(th_c), r_ref * np.sin(th_c), z_mid]),
                                  mass=m_b, inertia=axes @ np.diag(m_b * k**2) @ axes.T)
        coords[off[tc]] = coords[off[rc]] = lumped[name].position
    return _Layout(off=off, coords=coords, node_component=node_component, lumped=lumped, pad_radius=r_c,
                   pad_angle=th_c)


def _part_densities(s: BrakeSpec) -> dict:
    """Densities [kg/m^3] of the ring material, the hat's cast iron, the lining and the backplate.

    A ventilated ring's cheeks are solid cast iron like the hat (one casting); the vane layer
    between them (or the whole homogenised ring) is ``rotor.ring_material``.
    """
    return {"ring": s["rotor.ring_material.density"], "hat": s["rotor.hat_material.density"],
            "lining": s["pads.lining.density"], "backplate": s["pads.backplate.density"]}


def _elastic_parts(s: BrakeSpec, geo: BrakeGeometry, lay: _Layout, rho: dict, housing: HousingParts | None):
    """Elastic stiffness, lining stiffness per Voigt coefficient and mass of the solid parts.

    Returns
    -------
    K_el : csr_matrix, shape (n, n) [N/m]
        Rotor, backplates and, with ``housing``, the FE calliper and bracket (all DOFs).
    K_lin : list of 5 csr_matrix, shape (n, n) [m]
        Both linings per unit Voigt coefficient (:func:`oracle.fe.materials.voigt_basis`).
    M_all : csr_matrix, shape (n, n) [kg]
        Consistent mass of the solids plus the lumped bodies' masses and rotary inertias.
    volumes : dict of str -> float [m^3]
        See ``BrakeModel.volumes``.
    """
    rot, ip, op, off, n = geo.rotor, geo.inner_pad, geo.outer_pad, lay.off, lay.n
    D_bp = isotropic_D(s["pads.backplate.E"], s["pads.backplate.nu"])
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
        M_all = M_all + _block(mass_matrix(pm, rho["lining"], lin_el) + mass_matrix(pm, rho["backplate"], ~lin_el),
                               3 * o, n)
        v = element_volumes(pm)
        vol[f"{name}_lining"] = float(v[lin_el].sum())
        vol[f"{name}_backplate"] = float(v[~lin_el].sum())
    if housing is not None:
        for name, mesh, mat, o in (("calliper", housing.calliper, housing.calliper_material, off[3]),
                                   ("bracket", housing.bracket, housing.bracket_material, off[4])):
            K_p, M_p = part_matrices(mesh, mat)
            K_el = K_el + _block(K_p, 3 * o, n)
            M_all = M_all + _block(M_p, 3 * o, n)
            vol[name] = float(element_volumes(mesh).sum())
        return K_el, K_lin, M_all.tocsr(), vol
    md = np.zeros(n)
    rr, cc, vv = [], [], []
    for b in lay.lumped.values():
        md[node_dofs(b.node)] = b.mass
        rd = node_dofs(b.rotation_node)
        rr.append(np.repeat(rd, 3))
        cc.append(np.tile(rd, 3))
        vv.append(b.inertia.ravel())
    M_rotary = sp.coo_matrix((np.concatenate(vv), (np.concatenate(rr), np.concatenate(cc))), shape=(n, n))
    M_all = (M_all + sp.diags(md) + M_rotary).tocsr()
    return K_el, K_lin, M_all, vol


def _bolt_nodes(s: BrakeSpec, rot) -> np.ndarray:
    """Rotor nodes on the bolt circle of the flange (clamped, or on the hub springs)."""
    return np.nonzero((np.abs(rot.polar[:, 0] - s["rotor.bolt_circle_radius"]) < 1e-9)
                      & (rot.polar[:, 2] > s["rotor.hat_height"] - s["rotor.flange_thickness"] - 1e-9))[0]


def _free_dofs(s: BrakeSpec, on_bolt: np.ndarray, n: int) -> np.ndarray:
    """All-DOF indices of the free DOFs: all but the bolt circle's when ``rotor.mounting = "bolt_circle"``."""
    fixed = np.zeros(n, dtype=bool)
    if s.choice("rotor.mounting") == "bolt_circle":
        fixed[(3 * on_bolt[:, None] + np.arange(3)).ravel()] = True
    return np.nonzero(~fixed)[0]


def _pressure_and_pairs(geo: BrakeGeometry, lay: _Layout, inv: np.ndarray):
    """The pressure load per pascal, the loaded areas and the node-to-node contact pairs.

    Parameters
    ----------
    inv : ndarray of int, shape (n,)
        Free-DOF index of every DOF (-1 where clamped).

    Returns
    -------
    f_all : ndarray, shape (n,) [N/Pa]
        On all DOFs: each backplate's back face pushed towards the rotor.
    loaded : ndarray, shape (2,) [m^2]
    pairs : ContactPairs
        Free-DOF indices.
    """
    rot, ip, op, off = geo.rotor, geo.inner_pad, geo.outer_pad, lay.off
    f_all = np.zeros(lay.n)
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
            raise RuntimeError(f"lining nodes do not face rotor nodes (max offset {dist.max():.3g} m, expected 0)")
        rnode = on_face[j]
        pair_lists.append(dict(pad_node=o + lin_nodes, rotor_node=rnode, sign=np.full(lin_nodes.size, sgn),
                               area=wc[lin_nodes], radius=lp[:, 0], theta=np.mod(lp[:, 1], 2 * np.pi),
                               pad=np.full(lin_nodes.size, p_id)))
    cat = {k: np.concatenate([pl[k] for pl in pair_lists]) for k in pair_lists[0]}
    pn, rn = cat["pad_node"].astype(np.int64), cat["rotor_node"].astype(np.int64)
    if np.any(inv[3 * rn + 2] < 0):
        raise RuntimeError(f"{int(np.sum(inv[3 * rn + 2] < 0))} rotor contact node(s) are clamped, expected none")
    pairs = ContactPairs(
        pad_dof=inv[3 * pn + 2], rotor_dof=inv[3 * rn + 2],
        pad_xy=np.column_stack([inv[3 * pn], inv[3 * pn + 1]]),
        rotor_xy=np.column_stack([inv[3 * rn], inv[3 * rn + 1]]),
        sign=cat["sign"], area=cat["area"], radius=cat["radius"], theta=cat["theta"], pad=cat["pad"].astype(np.int64),
    )
    return f_all, loaded, pairs


def _observation_dofs(s: BrakeSpec, geo: BrakeGeometry, lay: _Layout, inv: np.ndarray) -> np.ndarray:
    """Free DOFs of the mode shapes: the nodes of :func:`oracle.fe.observation.observation_nodes` and
    the lumped bodies' translations, not their rotations (observations are displacements: a lumped
    body is observed at three DOFs, as a point mass), or, for the FE calliper and bracket,
    :data:`HOUSING_OBSERVED` nodes spread over each (:func:`oracle.fe.observation.spread_nodes`), sorted."""
    obs_nodes = observation_nodes(s, geo, lay.off, (lay.pad_radius, lay.pad_angle))
    if lay.lumped:
        obs_nodes += [lay.lumped["calliper"].node, lay.lumped["bracket"].node]
    else:  # FE calliper and bracket: nodes spread over each part
        for c in (3, 4):
            part = np.arange(lay.off[c], lay.off[c + 1])
            obs_nodes += [int(x) for x in spread_nodes(lay.coords, part, HOUSING_OBSERVED)]
    obs_all = (3 * np.asarray(obs_nodes)[:, None] + np.arange(3)).ravel()
    observation_dofs = np.unique(inv[obs_all])
    return observation_dofs[observation_dofs >= 0]


def _energy_groups(rot, node_component: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Index into :data:`ENERGY_GROUPS` of every free DOF, shape (n_free,).

    Rotor DOFs split into the friction ring's out-of-plane (z) and in-plane DOFs and the top hat
    (nodes shared by ring and hat count as ring); a lumped body's rotations count as the body.
    """
    ring_el = rot.element_tags == ROTOR_TAGS["ring"]
    hat_el = ~ring_el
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
    for name, (_tc, rc) in LUMPED_BODIES.items():  # a body's rotary kinetic energy is its own
        group[comp == rc] = ENERGY_GROUPS.index(name)
    return group


def _component_masses(M_all: sp.csr_matrix, node_component: np.ndarray) -> dict:
    """Mass [kg] of each component but the rotation nodes, from the translation DOFs of ``M_all``."""
    n = M_all.shape[0]
    masses = {}
    for name in ("rotor", "inner_pad", "outer_pad", "calliper", "bracket"):
        ci = COMPONENTS.index(name)
        d = np.nonzero(node_component[np.arange(n) // 3] == ci)[0]
        masses[name] = float(M_all[d][:, d].sum() / 3.0)
    return masses


def _reduce(A: sp.spmatrix, free: np.ndarray) -> sp.csr_matrix:
    """``A`` restricted to the free DOFs (rows and columns)."""
    return A.tocsr()[free][:, free].tocsr()


def build_model(spec: BrakeSpec) -> BrakeModel:
    """Assemble the brake model of a spec (see the module docstring).

    Parameters
    ----------
    spec : BrakeSpec

    Returns
    -------
    BrakeModel
        Its ``timings`` hold ``mesh_s`` (geometry), ``assembly_s`` (elastic parts and mass) and
        ``total_s`` [s].
    """
    t0 = time.perf_counter()
    geo: BrakeGeometry = build_geometry(spec)
    housing = housing_parts(spec, geo) if spec.choice("calliper.model") == "fe" else None
    t_mesh = time.perf_counter() - t0
    lay = _node_layout(spec, geo, housing)
    rho = _part_densities(spec)
    t1 = time.perf_counter()
    K_el, K_lin, M_all, vol = _elastic_parts(spec, geo, lay, rho, housing)
    t_asm = time.perf_counter() - t1
    on_bolt = _bolt_nodes(spec, geo.rotor)
    if housing is None:
        spring_parts, K_stat_springs = spring_matrices(spec, geo, lay.off, lay.coords, lay.lumped, lay.pad_angle,
                                                       on_bolt)
    else:
        spring_parts, K_stat_springs = housing_spring_matrices(spec, geo, lay.off, lay.coords, housing,
                                                               lay.pad_angle, on_bolt)
    K_dyn_springs = sum(spring_parts.values(), sp.csr_matrix((lay.n, lay.n)))
    free = _free_dofs(spec, on_bolt, lay.n)
    inv = np.full(lay.n, -1, dtype=np.int64)
    inv[free] = np.arange(free.size)
    f_all, loaded, pairs = _pressure_and_pairs(geo, lay, inv)
    # the static model: everything but the calliper (its translations and rotations)
    static_dofs = np.nonzero(~np.isin(lay.node_component[free // 3], LUMPED_BODIES["calliper"]))[0]
    dens = {"rotor_ring": rho["ring"], "ring_cheeks": rho["hat"], "top_hat": rho["hat"], "inner_lining": rho["lining"],
            "outer_lining": rho["lining"], "inner_backplate": rho["backplate"], "outer_backplate": rho["backplate"]}
    if housing is not None:
        dens.update(calliper=housing.calliper_material.density, bracket=housing.bracket_material.density)
    return BrakeModel(
        spec=spec, geometry=geo, n_nodes=lay.n_nodes, coords=lay.coords, node_component=lay.node_component,
        free=free, M=_reduce(M_all, free), K_fixed=_reduce(K_el + K_dyn_springs, free),
        K_lining=tuple(_reduce(K, free) for K in K_lin), K_static_fixed=_reduce(K_el + K_stat_springs, free),
        static_dofs=static_dofs, f_pressure=f_all[free], loaded_area=loaded, pairs=pairs,
        observation_dofs=_observation_dofs(spec, geo, lay, inv),
        dof_group=_energy_groups(geo.rotor, lay.node_component, free),
        volumes=vol, densities=dens, masses=_component_masses(M_all, lay.node_component), lumped=lay.lumped,
        springs={name: _reduce(K, free) for name, K in spring_parts.items()}, housing=housing,
        timings={"mesh_s": t_mesh, "assembly_s": t_asm, "total_s": time.perf_counter() - t0},
    )
