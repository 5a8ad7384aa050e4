"""The nodes whose displacements every realisation's mode shapes keep (the observation set).

Three rings on each friction face of the rotor, one on the top hat and a grid on each pad's
lining and backplate (:func:`observation_nodes`); :func:`oracle.fe.model.build_model` adds the
lumped bodies' translations, or for the FE calliper and bracket nodes spread over each
(:func:`spread_nodes`), and maps them to free DOFs (``BrakeModel.observation_dofs``).
"""

from __future__ import annotations

import numpy as np

from oracle.fe.geometry import BrakeGeometry
from oracle.fe.spec import BrakeSpec

__all__ = ["observation_nodes", "spread_nodes"]


def _nearest_on(polar: np.ndarray, cand: np.ndarray, r: float, th: float, r_ref: float) -> int:
    """Node of ``cand`` nearest to the polar point ``(r, th)`` (arc length measured at ``r_ref``)."""
    dth = np.angle(np.exp(1j * (polar[cand, 1] - th)))
    return int(cand[np.argmin(np.hypot(polar[cand, 0] - r, r_ref * dth))])


def observation_nodes(s: BrakeSpec, geo: BrakeGeometry, off: np.ndarray, pad_centre: tuple) -> list:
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


def spread_nodes(coords: np.ndarray, candidates: np.ndarray, k: int) -> np.ndarray:
    """``k`` nodes of ``candidates`` spread over their extent (farthest-point sampling).

    The first is the candidate farthest from their centroid; each next the one farthest from
    those chosen, so extremities and corners come first and the set covers the part evenly.

    Parameters
    ----------
    coords : ndarray, shape (n_nodes, 3) [m]
    candidates : ndarray of int
    k : int
        At most the number of candidates.

    Returns
    -------
    ndarray of int, shape (k,)
        Whole-model nodes, in the order chosen.
    """
    cand = np.asarray(candidates, dtype=np.int64)
    if not 1 <= k <= cand.size:
        raise ValueError(f"cannot spread {k} nodes over {cand.size} candidate(s)")
    X = coords[cand]
    d = np.linalg.norm(X - X.mean(axis=0), axis=1)
    chosen = [int(np.argmax(d))]
    d = np.linalg.norm(X - X[chosen[0]], axis=1)
    for _ in range(k - 1):
        j = int(np.argmax(d))
        chosen.append(j)
        d = np.minimum(d, np.linalg.norm(X - X[j], axis=1))
    return cand[chosen]
