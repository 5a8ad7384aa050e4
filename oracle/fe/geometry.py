"""Swept meshes of the rotor and the two pads from a :class:`~oracle.fe.spec.BrakeSpec`.

The rotor cross-section (r, z) is three blocks on one tensor grid: the friction ring
``[ring_inner_radius, outer_radius] x [0, ring_thickness]``, the hat wall
``[ring_inner_radius - hat_wall_thickness, ring_inner_radius] x [0, hat_height]`` and the flange
``[hub_radius, hat wall] x [hat_height - flange_thickness, hat_height]``, swept over the full
circle. With ``rotor.cheek_thickness > 0`` the planes ``z = cheek_thickness`` and
``z = ring_thickness - cheek_thickness`` are grid planes too, so each ring element lies in one
cheek or in the vane layer between them (:func:`ring_cheek_elements`). Each pad is a lining block
on a backplate block, swept over an arc; its radii and angles are grid lines of the rotor grid, so
every lining contact-face node coincides with a rotor face node (node-to-node contact pairs). The
inboard pad sits below the ring (lining face on z = 0), the outboard pad above it (lining face on
z = ring_thickness).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from oracle.fe.mesh import SweptMesh, subdivide, swept_hex_mesh
from oracle.fe.spec import BrakeSpec

__all__ = ["BrakeGeometry", "build_geometry", "check_order", "ring_cheek_elements", "ROTOR_TAGS", "PAD_TAGS"]

#: element tags of the rotor mesh
ROTOR_TAGS = {"ring": 0, "hat_wall": 1, "flange": 2}
#: element tags of a pad mesh
PAD_TAGS = {"lining": 0, "backplate": 1}


@dataclass(frozen=True)
class BrakeGeometry:
    """Meshes and the key planes/angles of the brake.

    Attributes
    ----------
    rotor, inner_pad, outer_pad : SweptMesh
    lining_theta : (float, float) [rad]
        Angular range of the linings (whole rotor cells).
    backplate_theta : (float, float) [rad]
        Angular range of the backplates (lining plus ears).
    planes : dict of str -> float [m]
        z of ``inner_contact``, ``outer_contact``, ``inner_back``, ``outer_back``.
    """

    rotor: SweptMesh
    inner_pad: SweptMesh
    outer_pad: SweptMesh
    lining_theta: tuple
    backplate_theta: tuple
    planes: dict

    @property
    def lining_arc(self) -> float:
        """Lining arc actually meshed [rad]."""
        return self.lining_theta[1] - self.lining_theta[0]


def check_order(spec: BrakeSpec):
    """Refuse a spec whose radii do not increase outward or whose ring and hat thicknesses do not fit
    (``ValueError`` naming both quantities)."""
    s = spec
    chain = [
        ("rotor.hub_radius", s["rotor.hub_radius"]),
        ("rotor.bolt_circle_radius", s["rotor.bolt_circle_radius"]),
        ("hat wall inner radius", s["rotor.ring_inner_radius"] - s["rotor.hat_wall_thickness"]),
        ("rotor.ring_inner_radius", s["rotor.ring_inner_radius"]),
        ("pads.inner_radius", s["pads.inner_radius"]),
        ("pads.outer_radius", s["pads.outer_radius"]),
        ("rotor.outer_radius", s["rotor.outer_radius"]),
    ]
    for (na, a), (nb, b) in zip(chain[:-1], chain[1:], strict=True):
        if not a < b:
            raise ValueError(f"rotor/pad radii must increase: {na} = {a:.4g} m is not below {nb} = {b:.4g} m")
    if not 2 * s["rotor.cheek_thickness"] < s["rotor.ring_thickness"]:
        raise ValueError(
            f"two cheeks of rotor.cheek_thickness {s['rotor.cheek_thickness']:.4g} m must leave a vane layer "
            f"inside ring_thickness {s['rotor.ring_thickness']:.4g} m (expected cheek_thickness below "
            f"{0.5 * s['rotor.ring_thickness']:.4g} m)"
        )
    if not s["rotor.flange_thickness"] < s["rotor.hat_height"] - s["rotor.ring_thickness"]:
        raise ValueError(
            f"flange_thickness {s['rotor.flange_thickness']:.4g} m must be below hat_height - ring_thickness "
            f"= {s['rotor.hat_height'] - s['rotor.ring_thickness']:.4g} m"
        )


def build_geometry(spec: BrakeSpec) -> BrakeGeometry:
    """Mesh the rotor and both pads at the spec's refinement level.

    Parameters
    ----------
    spec : BrakeSpec

    Returns
    -------
    BrakeGeometry
    """
    check_order(spec)
    s = spec
    mp = s.mesh_params()
    n_theta, hr, hz = mp["n_theta"], mp["h_radial"], mp["h_axial"]
    if n_theta < 8:
        raise ValueError(f"n_theta must be at least 8, got {n_theta}")
    r_o, r_ri = s["rotor.outer_radius"], s["rotor.ring_inner_radius"]
    r_w0 = r_ri - s["rotor.hat_wall_thickness"]
    r_pi, r_po = s["pads.inner_radius"], s["pads.outer_radius"]
    t_r, H, t_f = s["rotor.ring_thickness"], s["rotor.hat_height"], s["rotor.flange_thickness"]
    r_grid = subdivide([s["rotor.hub_radius"], s["rotor.bolt_circle_radius"], r_w0, r_ri, r_pi, r_po, r_o], hr)
    t_c = s["rotor.cheek_thickness"]
    # a ventilated ring's cheek/vane-layer interfaces are grid planes (every element in one layer)
    z_grid = subdivide([0.0, *((t_c, t_r - t_c) if t_c > 0 else ()), t_r, H - t_f, H], hz)
    theta_grid = np.linspace(0.0, 2 * np.pi, n_theta + 1)

    def rotor_tag(r, th, z):
        tag = np.full(r.shape, -1, dtype=np.int64)
        tag[(r > r_ri) & (z < t_r)] = ROTOR_TAGS["ring"]
        tag[(r > r_w0) & (r < r_ri)] = ROTOR_TAGS["hat_wall"]
        tag[(r < r_w0) & (z > H - t_f)] = ROTOR_TAGS["flange"]
        return tag

    rotor = swept_hex_mesh(r_grid, theta_grid, z_grid, rotor_tag, full_circle=True)

    dth = 2 * np.pi / n_theta
    k_lin = max(1, int(round(s["pads.arc"] / dth)))
    k_ear = max(1, int(round(s["pads.ear_arc"] / dth)))
    i0 = int(round(s["pads.centre_angle"] / dth - k_lin / 2))
    lin = (i0 * dth, (i0 + k_lin) * dth)
    bp = ((i0 - k_ear) * dth, (i0 + k_lin + k_ear) * dth)
    th_pad = (i0 - k_ear + np.arange(k_lin + 2 * k_ear + 1)) * dth
    r_pad = r_grid[(r_grid >= r_pi - 1e-12) & (r_grid <= r_po + 1e-12)]
    t_l, t_b = s["pads.lining_thickness"], s["pads.backplate_thickness"]

    def pad(z_contact: float, direction: float) -> SweptMesh:
        # direction: +1 pad grows upward from the contact plane (outboard), -1 downward (inboard)
        zl = subdivide([0.0, t_l, t_l + t_b], hz)
        z_grid_p = np.sort(z_contact + direction * zl)

        def tag(r, th, z):
            depth = direction * (z - z_contact)
            out = np.where(depth < t_l, PAD_TAGS["lining"], PAD_TAGS["backplate"]).astype(np.int64)
            out[(depth < t_l) & ((th < lin[0]) | (th > lin[1]))] = -1
            return out

        return swept_hex_mesh(r_pad, th_pad, z_grid_p, tag, full_circle=False)

    planes = {
        "inner_contact": 0.0,
        "outer_contact": t_r,
        "inner_back": -(t_l + t_b),
        "outer_back": t_r + t_l + t_b,
    }
    return BrakeGeometry(
        rotor=rotor,
        inner_pad=pad(0.0, -1.0),
        outer_pad=pad(t_r, +1.0),
        lining_theta=lin,
        backplate_theta=bp,
        planes=planes,
    )


def ring_cheek_elements(spec: BrakeSpec, rotor: SweptMesh) -> np.ndarray:
    """Which rotor elements are friction-ring cheeks (solid cast iron) rather than vane layer.

    Parameters
    ----------
    spec : BrakeSpec
    rotor : SweptMesh
        The rotor mesh of :func:`build_geometry` for this spec.

    Returns
    -------
    ndarray of bool, shape (n_elements,)
        True for ring elements whose centroid lies within ``rotor.cheek_thickness`` of a friction
        face; all False when the cheek thickness is 0 (homogenised ring).
    """
    t_c, t_r = spec["rotor.cheek_thickness"], spec["rotor.ring_thickness"]
    ring = rotor.element_tags == ROTOR_TAGS["ring"]
    if t_c <= 0:
        return np.zeros(ring.shape, dtype=bool)
    zc = rotor.polar[rotor.element_nodes(), 2].mean(axis=0)  # (n_el,) centroid heights [m]
    return ring & ((zc < t_c) | (zc > t_r - t_c))
