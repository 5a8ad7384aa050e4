r"""Zero-length springs between solid nodes and the material points of rigid lumped bodies.

A lumped body (calliper, bracket) is rigid with 6 DOFs: translation :math:`u_b` of its reference
point :math:`x_b` and rotation :math:`\theta`; its material point at :math:`x` moves by

.. math:: u(x) = u_b + \theta \times (x - x_b)

(:func:`rigid_attachment`). A spring of stiffness ``k`` along a unit vector ``d`` between two such
ends stores :math:`\tfrac k2 (d\cdot(u_a - u_b))^2` (:class:`SpringSet`), so a rigid motion of the
whole brake strains no spring. :func:`spring_matrices` places every spring family of the brake.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from oracle.fe.assembly import facet_weights
from oracle.fe.geometry import PAD_TAGS, BrakeGeometry
from oracle.fe.spec import BrakeSpec

__all__ = ["SpringSet", "rigid_attachment", "spring_matrices", "node_dofs", "unit_radial", "unit_tangential",
           "ear_nodes", "hub_springs", "AXIAL"]


def node_dofs(node) -> np.ndarray:
    """All-DOF indices ``3 node + (0, 1, 2)`` of a node's three DOFs, shape (3,)."""
    return 3 * int(node) + np.arange(3)


def unit_tangential(th) -> np.ndarray:
    """Unit vector along increasing polar angle ``th`` [rad] in the rotor plane, shape (3,)."""
    return np.array([-np.sin(th), np.cos(th), 0.0])


def unit_radial(th) -> np.ndarray:
    """Outward radial unit vector at polar angle ``th`` [rad] in the rotor plane, shape (3,)."""
    return np.array([np.cos(th), np.sin(th), 0.0])


def _skew(r) -> np.ndarray:
    """Cross-product matrix of ``r``: ``_skew(r) @ v == np.cross(r, v)``, shape (3, 3)."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def rigid_attachment(body, point) -> tuple[np.ndarray, np.ndarray]:
    """DOFs and kinematics of the material point of a rigid lumped body at ``point``.

    Parameters
    ----------
    body : oracle.fe.model.LumpedBody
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
    dofs = np.concatenate([node_dofs(body.node), node_dofs(body.rotation_node)])
    return dofs, np.hstack([np.eye(3), -_skew(r)])


class SpringSet:
    """Collects spring stiffness triplets between attachment points (or to ground).

    An *end* is ``(dofs, G)``: the displacement of the spring's end point is ``G @ q[dofs]``
    (``G`` of shape (3, len(dofs))); a solid node is ``(its 3 DOFs, I)``, a point of a lumped
    rigid body :func:`rigid_attachment`. A spring of stiffness ``k`` along unit ``d`` stores the
    energy ``k/2 (d . (u_a - u_b))^2``.
    """

    def __init__(self):
        # COO triplets of every spring added, in order (the matrix sums duplicates)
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

    def matrix(self, n: int) -> sp.csr_matrix:
        """The summed stiffness of every spring added, shape (n, n) [N/m] (all-DOF indices)."""
        if not self.r:
            return sp.csr_matrix((n, n))
        return sp.coo_matrix((np.concatenate(self.v), (np.concatenate(self.r), np.concatenate(self.c))),
                             shape=(n, n)).tocsr()


def spring_matrices(s: BrakeSpec, geo: BrakeGeometry, off: np.ndarray, coords: np.ndarray, lumped: dict,
                    pad_angle: float, on_bolt: np.ndarray):
    """The spring families of the dynamic model and the springs of the static model (all DOFs).

    Zero-length springs from a solid node (or a point) to the lumped body's material point there:
    abutment clips (the static model keeps their in-plane springs), piston and fingers (dynamic
    only), guide pins (dynamic only), the bracket's 6-DOF bushing to ground when
    ``bracket.mounting = "grounded"``, and the hub springs when ``rotor.mounting = "hub_spring"``.

    Parameters
    ----------
    s : BrakeSpec
    geo : BrakeGeometry
    off : ndarray of int, shape (8,)
        First node of each component in the whole model, then the node count.
    coords : ndarray, shape (n_nodes, 3) [m]
    lumped : dict of str -> LumpedBody
        ``"calliper"`` and ``"bracket"``.
    pad_angle : float [rad]
        Centre angle of the pads.
    on_bolt : ndarray of int
        Rotor nodes on the bolt circle.

    Returns
    -------
    families : dict of str -> csr_matrix, each (n, n) [N/m]
        ``"abutment"``, ``"piston_finger"``, ``"pins"``, ``"mount"``, ``"hub"``.
    K_static : csr_matrix, shape (n, n) [N/m]
    """
    n = 3 * int(off[-1])
    calliper, bracket = lumped["calliper"], lumped["bracket"]
    families = {name: SpringSet() for name in ("abutment", "piston_finger", "pins", "mount", "hub")}
    stat = SpringSet()
    _abutment_springs(s, geo, off, coords, bracket, families["abutment"], stat)
    _piston_finger_springs(s, geo, off, coords, calliper, families["piston_finger"])
    _pin_springs(s, calliper, bracket, pad_angle, families["pins"])
    if s.choice("bracket.mounting") == "grounded":  # "free": no spring to ground (free-free checks)
        _mount_springs(s, bracket, families["mount"], stat)
    if s.choice("rotor.mounting") == "hub_spring":
        hub_springs(s, on_bolt, families["hub"], stat)
    return {name: f.matrix(n) for name, f in families.items()}, stat.matrix(n)


#: the axial unit vector (the rotor axis), shape (3,)
AXIAL = np.array([0.0, 0.0, 1.0])
AXIAL.setflags(write=False)


def ear_nodes(pm, th_end: float) -> np.ndarray:
    """Nodes of a pad mesh on the end face ``theta = th_end`` of its backplate ear (the backplate's
    axial extent), where the abutment clip bears."""
    pol = pm.polar
    zb = pol[pm.element_nodes()[:, pm.element_tags == PAD_TAGS["backplate"]].ravel(), 2]
    zlo, zhi = zb.min(), zb.max()
    on_ear = (np.abs(pol[:, 1] - th_end) < 1e-9) & (pol[:, 2] >= zlo - 1e-12) & (pol[:, 2] <= zhi + 1e-12)
    return np.nonzero(on_ear)[0]


def _abutment_springs(s, geo, off, coords, bracket, springs: SpringSet, stat: SpringSet) -> None:
    """Abutment clips: every backplate-ear node to the bracket, tangential, radial and axial; the
    static model keeps the in-plane two."""
    for pm, o in ((geo.inner_pad, off[1]), (geo.outer_pad, off[2])):
        for th_end in geo.backplate_theta:
            ear = ear_nodes(pm, th_end)
            w = 1.0 / ear.size
            for nd in ear:
                a3 = node_dofs(o + nd)
                b6 = rigid_attachment(bracket, coords[o + nd])
                for d, k, in_static in ((unit_tangential(th_end), s["abutment.tangential_stiffness"], True),
                                        (unit_radial(th_end), s["abutment.radial_stiffness"], True),
                                        (AXIAL, s["abutment.axial_stiffness"], False)):
                    springs.add(a3, b6, d, k * w)
                    if in_static:
                        stat.add(a3, b6, d, k * w)


def _piston_finger_springs(s, geo, off, coords, calliper, springs: SpringSet) -> None:
    """The calliper's piston on the inboard back face and fingers on the outboard back face (dynamic only)."""
    for pm, o, plane, kname in ((geo.inner_pad, off[1], geo.planes["inner_back"], "calliper.piston_stiffness"),
                                (geo.outer_pad, off[2], geo.planes["outer_back"], "calliper.finger_stiffness")):
        w = facet_weights(pm, plane, geo.lining_theta)
        idx = np.nonzero(w > 0)[0]
        for nd, wi in zip(idx, w[idx] / w.sum(), strict=True):
            springs.add(node_dofs(o + nd), rigid_attachment(calliper, coords[o + nd]), AXIAL, s[kname] * wi)


def _pin_springs(s, calliper, bracket, th_c: float, springs: SpringSet) -> None:
    """Guide pins: two points ``pin_spacing`` apart tangentially about the calliper's reference point,
    each joining the calliper to the bracket with half the pin stiffnesses."""
    for sgn in (-1.0, 1.0):
        x_pin = calliper.position + sgn * 0.5 * s["calliper.pin_spacing"] * unit_tangential(th_c)
        a6, b6 = rigid_attachment(calliper, x_pin), rigid_attachment(bracket, x_pin)
        for d, kname in ((unit_tangential(th_c), "calliper.pin_stiffness"),
                         (unit_radial(th_c), "calliper.pin_stiffness"),
                         (AXIAL, "calliper.pin_axial_stiffness")):
            springs.add(a6, b6, d, 0.5 * s[kname])


def _mount_springs(s, bracket, springs: SpringSet, stat: SpringSet) -> None:
    """The bracket's 6-DOF bushing to ground at its reference point: translations and rotations
    (lever^2 x stiffness)."""
    k_t = s["bracket.mount_stiffness"]
    k_r = k_t * s["bracket.mount_lever"] ** 2
    for d in np.eye(3):
        for ends, k in (((node_dofs(bracket.node), None), k_t), ((node_dofs(bracket.rotation_node), None), k_r)):
            springs.add(*ends, d, k)
            stat.add(*ends, d, k)


def hub_springs(s, on_bolt, springs: SpringSet, stat: SpringSet) -> None:
    """The rotor's hub springs to ground, the hub stiffness shared by the bolt-circle nodes ``on_bolt``
    (added to both spring sets: dynamic and static)."""
    k_node = s["rotor.hub_stiffness"] / on_bolt.size
    for nd in on_bolt:
        for d in np.eye(3):
            springs.add(node_dofs(nd), None, d, k_node)
            stat.add(node_dofs(nd), None, d, k_node)
