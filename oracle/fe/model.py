"""The assembled brake model with a fixed topology: DOF map, mass, stiffness parts, contact pairs.

:func:`build_model` does everything that does not depend on a realisation, once per spec:
meshes, the consistent mass, the elastic stiffness of every non-lining part, the five lining
stiffness matrices of :func:`oracle.fe.materials.voigt_basis` (so any lining
``E_x, E_z, G_xz`` costs a linear combination), springs (abutment clips, calliper, bracket, hub),
the pressure load per pascal, the node-to-node contact pairs and the observation DOFs.

DOF layout: node ``k`` of the whole model owns DOFs ``3k, 3k+1, 3k+2`` (x, y, z). Nodes are
numbered rotor, inboard pad, outboard pad, calliper (one lumped node), bracket (one lumped node).
Matrices are returned on the *free* DOFs (``BrakeModel.free``; the bolt-circle clamp removes the
rest); ``observation_dofs`` and the contact-pair DOFs are free-DOF indices.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from .assembly import element_volumes, facet_weights, mass_matrix, stiffness_matrices
from .geometry import PAD_TAGS, ROTOR_TAGS, BrakeGeometry, build_geometry
from .materials import isotropic_D, transversely_isotropic_D, voigt_basis, voigt_coefficients
from .spec import BrakeSpec

__all__ = ["BrakeModel", "ContactPairs", "build_model", "lining_D", "COMPONENTS", "ENERGY_GROUPS"]

#: component labels, in node-numbering order
COMPONENTS = ("rotor", "inner_pad", "outer_pad", "calliper", "bracket")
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
        :func:`_observation_nodes` and of the two lumped nodes), sorted.
    dof_group : ndarray of int, shape (n_free,)
        Index into :data:`ENERGY_GROUPS`.
    volumes : dict of str -> float [m^3]
    densities : dict of str -> float [kg/m^3]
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
    timings: dict = field(default_factory=dict)
    cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_dof(self) -> int:
        """Number of free DOFs."""
        return int(self.free.size)

    def lining_stiffness(self, E_x: float, E_z: float, G_xz: float) -> sp.csr_matrix:
        """Lining stiffness of both pads for the given moduli [Pa], Poisson ratios from the spec."""
        c = voigt_coefficients(lining_D(E_x, E_z, G_xz, self.spec["pads.lining.nu_xy"], self.spec["pads.lining.nu_zx"]))
        K = self.K_lining[0] * c[0]
        for ck, Kk in zip(c[1:], self.K_lining[1:]):
            K = K + Kk * ck
        return K.tocsr()

    def free_index(self, all_dofs) -> np.ndarray:
        """Free-DOF index of all-DOF indices (-1 where clamped)."""
        inv = np.full(3 * self.n_nodes, -1, dtype=np.int64)
        inv[self.free] = np.arange(self.free.size)
        return inv[np.asarray(all_dofs, dtype=np.int64)]


class _Springs:
    """Collects spring stiffness triplets between DOF triples (or to ground)."""

    def __init__(self):
        self.r, self.c, self.v = [], [], []

    def add(self, a3, b3, d, k):
        """Spring of stiffness ``k`` along unit ``d`` between node DOFs ``a3`` and ``b3`` (None = ground)."""
        d = np.asarray(d, float)
        kd = k * np.outer(d, d)
        ends = [(np.asarray(a3), 1.0)] + ([] if b3 is None else [(np.asarray(b3), -1.0)])
        for da, sa in ends:
            for db, sb in ends:
                self.r.append(np.repeat(da, 3))
                self.c.append(np.tile(db, 3))
                self.v.append((sa * sb * kd).ravel())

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
    off = np.cumsum([0, rot.n_nodes, ip.n_nodes, op.n_nodes, 1, 1])
    n_nodes = int(off[-1])
    n = 3 * n_nodes
    calliper_node, bracket_node = int(off[3]), int(off[4])
    coords = np.zeros((n_nodes, 3))
    coords[off[0]:off[1]] = rot.coords
    coords[off[1]:off[2]] = ip.coords
    coords[off[2]:off[3]] = op.coords
    th_c = 0.5 * (geo.lining_theta[0] + geo.lining_theta[1])
    r_c = 0.5 * (s["pads.inner_radius"] + s["pads.outer_radius"])
    coords[calliper_node] = [r_c * np.cos(th_c), r_c * np.sin(th_c), 0.5 * s["rotor.ring_thickness"]]
    coords[bracket_node] = [(r_c - 0.05) * np.cos(th_c), (r_c - 0.05) * np.sin(th_c), 0.5 * s["rotor.ring_thickness"]]
    node_component = np.repeat(np.arange(5), np.diff(off))

    # --- materials
    D_ring = transversely_isotropic_D(s["rotor.ring_material.E_in_plane"], s["rotor.ring_material.E_normal"],
                                      s["rotor.ring_material.G_transverse"], s["rotor.ring_material.nu_in_plane"],
                                      s["rotor.ring_material.nu_normal"])
    D_hat = isotropic_D(s["rotor.hat_material.E"], s["rotor.hat_material.nu"])
    D_bp = isotropic_D(s["pads.backplate.E"], s["pads.backplate.nu"])
    rho = {"ring": s["rotor.ring_material.density"], "hat": s["rotor.hat_material.density"],
           "lining": s["pads.lining.density"], "backplate": s["pads.backplate.density"]}

    # --- elastic parts and mass
    t1 = time.perf_counter()
    ring_el = rot.element_tags == ROTOR_TAGS["ring"]
    hat_el = ~ring_el
    (K_ring,) = stiffness_matrices(rot, [D_ring], ring_el)
    (K_hat,) = stiffness_matrices(rot, [D_hat], hat_el)
    M_rot = mass_matrix(rot, rho["ring"], ring_el) + mass_matrix(rot, rho["hat"], hat_el)
    K_el = _block(K_ring + K_hat, 0, n)
    M_all = _block(M_rot, 0, n)
    K_lin = [sp.csr_matrix((n, n)) for _ in range(5)]
    basis = voigt_basis()
    vol = {"rotor_ring": float(element_volumes(rot)[ring_el].sum()), "top_hat": float(element_volumes(rot)[hat_el].sum())}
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
    md[_dofs3(calliper_node)] = s["calliper.mass"]
    md[_dofs3(bracket_node)] = s["bracket.mass"]
    M_all = (M_all + sp.diags(md)).tocsr()
    t_asm = time.perf_counter() - t1

    # --- springs
    dyn, stat = _Springs(), _Springs()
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
                b3 = _dofs3(bracket_node)
                for d, k, in_static in ((_unit_theta(th_end), s["abutment.tangential_stiffness"], True),
                                        (_unit_r(th_end), s["abutment.radial_stiffness"], True),
                                        (ez, s["abutment.axial_stiffness"], False)):
                    dyn.add(a3, b3, d, k * w)
                    if in_static:
                        stat.add(a3, b3, d, k * w)
    # calliper: piston on the inboard back face, fingers on the outboard back face (dynamic only)
    for pm, o, plane, kname in ((ip, off[1], geo.planes["inner_back"], "calliper.piston_stiffness"),
                                (op, off[2], geo.planes["outer_back"], "calliper.finger_stiffness")):
        w = facet_weights(pm, plane, geo.lining_theta)
        idx = np.nonzero(w > 0)[0]
        for nd, wi in zip(idx, w[idx] / w.sum()):
            dyn.add(_dofs3(o + nd), _dofs3(calliper_node), ez, s[kname] * wi)
    for d in (_unit_theta(th_c), _unit_r(th_c)):
        dyn.add(_dofs3(calliper_node), _dofs3(bracket_node), d, s["calliper.pin_stiffness"])
    dyn.add(_dofs3(calliper_node), _dofs3(bracket_node), ez, s["calliper.pin_axial_stiffness"])
    if s.choice("bracket.mounting") == "grounded":  # "free": no spring to ground (free-free checks)
        for d in np.eye(3):
            dyn.add(_dofs3(bracket_node), None, d, s["bracket.mount_stiffness"])
            stat.add(_dofs3(bracket_node), None, d, s["bracket.mount_stiffness"])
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
                dyn.add(_dofs3(nd), None, d, k_node)
                stat.add(_dofs3(nd), None, d, k_node)
    free = np.nonzero(~fixed)[0]
    inv = np.full(n, -1, dtype=np.int64)
    inv[free] = np.arange(free.size)

    def red(A):
        return A.tocsr()[free][:, free].tocsr()

    K_dyn_springs = dyn.matrix(n)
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

    # --- observation DOFs (see _observation_nodes)
    obs_nodes = _observation_nodes(s, geo, off, (r_c, th_c)) + [calliper_node, bracket_node]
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

    # --- static model: everything but the calliper node
    static_dofs = np.nonzero(node_component[free // 3] != 3)[0]
    masses = {}
    M_red = red(M_all)
    for name in ("rotor", "inner_pad", "outer_pad", "calliper", "bracket"):
        ci = COMPONENTS.index(name)
        d = np.nonzero(node_component[np.arange(n) // 3] == ci)[0]
        masses[name] = float(M_all[d][:, d].sum() / 3.0)
    dens = {"rotor_ring": rho["ring"], "top_hat": rho["hat"], "inner_lining": rho["lining"], "outer_lining": rho["lining"],
            "inner_backplate": rho["backplate"], "outer_backplate": rho["backplate"]}
    return BrakeModel(
        spec=spec, geometry=geo, n_nodes=n_nodes, coords=coords, node_component=node_component, free=free,
        M=M_red, K_fixed=red(K_el + K_dyn_springs), K_lining=tuple(red(K) for K in K_lin),
        K_static_fixed=red(K_el + K_stat_springs), static_dofs=static_dofs, f_pressure=f_all[free],
        loaded_area=loaded, pairs=pairs, observation_dofs=observation_dofs, dof_group=group,
        volumes=vol, densities=dens, masses=masses,
        timings={"mesh_s": t_mesh, "assembly_s": t_asm, "total_s": time.perf_counter() - t0},
    )
