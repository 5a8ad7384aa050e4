r"""The joints of the FE calliper and bracket: springs between coincident nodes of two parts.

With ``calliper.model = "fe"`` (:mod:`oracle.fe.housing`) the calliper and the bracket are solid
parts whose faces have nodes coincident with the pads' and with each other's; every joint is a
zero-length spring between two coincident nodes (or a node and ground), along a fixed direction,
so a rigid motion of the whole brake strains none. The same spring families and spec stiffnesses
as the rigid bodies' (:mod:`oracle.fe.springs`), now spread over the faces that touch:

``piston_finger``
    the inboard backplate's back face to the piston housing's face (axial
    ``calliper.piston_stiffness``), the outboard backplate's back face, where the fingers cover
    it (radii above ``housing.finger_inner_radius``), to the fingers (axial
    ``calliper.finger_stiffness``); both over the lining's arc, weighted by the consistent
    face area of the backplate (dynamic model only, like the rigid calliper's);
``abutment``
    every backplate-ear node to the coincident node of the bracket's abutment, tangential,
    radial and axial ``abutment.*_stiffness`` shared equally by the ear's nodes (the static
    model keeps the in-plane two);
``pins``
    each guide-pin boss of the calliper to the bracket arm beneath it, over their common face:
    tangential and radial ``calliper.pin_stiffness``, axial ``calliper.pin_axial_stiffness``, half
    of each per pin, weighted by the boss face's consistent area (dynamic only);
``mount``
    the bracket's two mounting bosses' inboard faces to ground (the knuckle), ``bracket.mount_stiffness``
    per direction in all, weighted by face area (dynamic and static); the rotational stiffness
    about each axis follows from the faces' spread (``bracket.mount_lever`` is the rigid
    bracket's and is not used).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from oracle.fe.assembly import facet_weights
from oracle.fe.geometry import BrakeGeometry
from oracle.fe.housing import HousingParts
from oracle.fe.spec import BrakeSpec
from oracle.fe.springs import AXIAL, SpringSet, ear_nodes, hub_springs, node_dofs, unit_radial, unit_tangential

__all__ = ["coincident_nodes", "housing_spring_matrices"]

#: largest distance [m] between two nodes taken as one point
TOLERANCE = 1e-8


def coincident_nodes(points: np.ndarray, coords: np.ndarray, candidates: np.ndarray, what: str) -> np.ndarray:
    """The node of ``candidates`` at each of ``points``.

    Parameters
    ----------
    points : ndarray, shape (n, 3) [m]
    coords : ndarray, shape (n_nodes, 3) [m]
        Whole-model node coordinates.
    candidates : ndarray of int
        Whole-model nodes to search.
    what : str
        Names the joint in the error.

    Returns
    -------
    ndarray of int, shape (n,)
        Whole-model nodes.

    Raises
    ------
    ValueError
        Where a point has no candidate within :data:`TOLERANCE`.
    """
    dist, j = cKDTree(coords[candidates]).query(np.asarray(points, float))
    if np.any(dist > TOLERANCE):
        raise ValueError(f"{what}: {int(np.sum(dist > TOLERANCE))} of {dist.size} node(s) have no coincident node "
                         f"(largest gap {dist.max():.3g} m, expected below {TOLERANCE:g} m)")
    return np.asarray(candidates)[j]


def _face_springs(springs: SpringSet, nodes_a, nodes_b, weights, directions_and_k) -> None:
    """Springs node ``a_i`` to node ``b_i`` (or ground where ``nodes_b`` is None), stiffness ``k w_i``
    along each direction."""
    for i, (na, wi) in enumerate(zip(nodes_a, weights, strict=True)):
        b = None if nodes_b is None else node_dofs(nodes_b[i])
        for d, k in directions_and_k:
            springs.add(node_dofs(na), b, d, k * wi)


def housing_spring_matrices(s: BrakeSpec, geo: BrakeGeometry, off: np.ndarray, coords: np.ndarray,
                            parts: HousingParts, pad_angle: float, on_bolt: np.ndarray):
    """The spring families of the FE calliper and bracket (module docstring), all DOFs.

    Parameters
    ----------
    s : BrakeSpec
    geo : BrakeGeometry
    off : ndarray of int, shape (8,)
        First node of each of ``oracle.fe.model.COMPONENTS`` in the whole model, then the node count
        (calliper nodes from ``off[3]``, bracket nodes from ``off[4]``).
    coords : ndarray, shape (n_nodes, 3) [m]
    parts : HousingParts
    pad_angle : float [rad]
        Centre angle of the pads (the guide pins' tangential and radial directions).
    on_bolt : ndarray of int
        Rotor nodes on the bolt circle (hub springs when ``rotor.mounting = "hub_spring"``).

    Returns
    -------
    families : dict of str -> csr_matrix, each (n, n) [N/m]
        ``"abutment"``, ``"piston_finger"``, ``"pins"``, ``"mount"``, ``"hub"``.
    K_static : csr_matrix, shape (n, n) [N/m]
    """
    n = 3 * int(off[-1])
    g = parts.grid
    cal = np.arange(off[3], off[4])
    brk = np.arange(off[4], off[5])
    families = {name: SpringSet() for name in ("abutment", "piston_finger", "pins", "mount", "hub")}
    stat = SpringSet()
    # piston and fingers: the backplates' back faces to the calliper
    for pm, o, plane, kname, r_lo in ((geo.inner_pad, off[1], geo.planes["inner_back"], "calliper.piston_stiffness",
                                       -np.inf),
                                      (geo.outer_pad, off[2], geo.planes["outer_back"], "calliper.finger_stiffness",
                                       g.radii["finger"])):
        w = facet_weights(pm, plane, geo.lining_theta, r_range=(r_lo, np.inf))
        idx = np.nonzero(w > 0)[0]
        mate = coincident_nodes(coords[o + idx], coords, cal, f"calliper face of {kname}")
        _face_springs(families["piston_finger"], o + idx, mate, w[idx] / w.sum(), [(AXIAL, s[kname])])
    # abutment clips: the backplate ears to the bracket
    for pm, o in ((geo.inner_pad, off[1]), (geo.outer_pad, off[2])):
        for th_end in geo.backplate_theta:
            ear = o + ear_nodes(pm, th_end)
            mate = coincident_nodes(coords[ear], coords, brk, "bracket abutment")
            wk = np.full(ear.size, 1.0 / ear.size)
            in_plane = [(unit_tangential(th_end), s["abutment.tangential_stiffness"]),
                        (unit_radial(th_end), s["abutment.radial_stiffness"])]
            _face_springs(families["abutment"], ear, mate, wk, in_plane + [(AXIAL, s["abutment.axial_stiffness"])])
            _face_springs(stat, ear, mate, wk, in_plane)
    # guide pins: each pin boss's outboard face to the bracket arm
    pin_dirs = [(unit_tangential(pad_angle), 0.5 * s["calliper.pin_stiffness"]),
                (unit_radial(pad_angle), 0.5 * s["calliper.pin_stiffness"]),
                (AXIAL, 0.5 * s["calliper.pin_axial_stiffness"])]
    for side in ((g.theta[0], g.span[0]), (g.span[1], g.theta[-1])):
        w = facet_weights(parts.calliper, g.planes["inner_back"], side, r_range=(g.radii["clear"], np.inf))
        idx = np.nonzero(w > 0)[0]
        mate = coincident_nodes(coords[off[3] + idx], coords, brk, "guide pin")
        _face_springs(families["pins"], off[3] + idx, mate, w[idx] / w.sum(), pin_dirs)
    # the bracket bolted to the knuckle
    if s.choice("bracket.mounting") == "grounded":
        w = facet_weights(parts.bracket, g.planes["housing"])
        idx = np.nonzero(w > 0)[0]
        mount = [(d, s["bracket.mount_stiffness"]) for d in np.eye(3)]
        _face_springs(families["mount"], off[4] + idx, None, w[idx] / w.sum(), mount)
        _face_springs(stat, off[4] + idx, None, w[idx] / w.sum(), mount)
    if s.choice("rotor.mounting") == "hub_spring":
        hub_springs(s, on_bolt, families["hub"], stat)
    return {name: f.matrix(n) for name, f in families.items()}, stat.matrix(n)
