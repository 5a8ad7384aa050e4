r"""Finite-element calliper and bracket: swept hexahedral meshes on the pads' polar grid.

A fist calliper and its bracket, meshed like the rotor and the pads (:mod:`oracle.fe.mesh`): the
cells of one polar tensor grid are kept by a tag function per part. The grid holds every radius,
angle and axial plane of the pads' meshes, so the calliper's piston-housing face and finger face
have nodes coincident with the backplates' back-face nodes, the bracket's abutments with the
backplate ears' end faces, and the calliper's guide-pin bosses with the bracket arms' inboard
faces: the connecting springs (piston, fingers, abutment clips, guide pins) join coincident nodes.

With the pads' angular span (backplate with ears) :math:`[\theta_0, \theta_1]`, the side sectors
:math:`[\theta_0 - \Delta, \theta_0]` and :math:`[\theta_1, \theta_1 + \Delta]` (``side_arc`` at
the pads' mean radius), the rotor's outer radius :math:`R`, the pads' radii
:math:`[r_i, r_o]` and the axial zones housing (inboard of the inboard backplate), inboard pad,
rotor ring, outboard pad and fingers (outboard of the outboard backplate):

calliper (:data:`CALLIPER_TAGS`)
    ``housing``: the backplate span, housing zone, :math:`r > r_i`; ``bridge``: the backplate span
    over the pads and the ring, :math:`r > R + c`; ``fingers``: the backplate span, finger zone,
    :math:`r >` ``finger_inner_radius``; ``pin_boss``: the side sectors, housing zone,
    :math:`r > R + c`.
bracket (:data:`BRACKET_TAGS`)
    ``arm``: the side sectors in both pad zones for :math:`r > r_o` and over the ring for
    :math:`r > R + c`; ``abutment``: the side sectors in both pad zones at the pads' radii (facing
    the ears); ``tie_bar``: the whole span, inboard pad zone, :math:`r_i - t < r < r_i`;
    ``mount_boss``: the side sectors, housing zone, below :math:`r_i` (bolted to the knuckle on its
    inboard face).

The two parts share no cell, and the free space left is the rotor's and the pads'. Materials are
isotropic (:data:`HOUSING_MATERIALS`). :func:`part_matrices` gives a part's free-free stiffness and
mass, whose six rigid-body modes and total mass the tests check against the geometry.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import scipy.sparse as sp

from oracle.fe.assembly import mass_matrix, stiffness_matrices
from oracle.fe.geometry import BrakeGeometry
from oracle.fe.materials import isotropic_D
from oracle.fe.mesh import SweptMesh, subdivide, swept_hex_mesh
from oracle.fe.spec import HOUSING_DEFAULTS, HOUSING_PRESETS, BrakeSpec

__all__ = ["HousingDims", "HousingMaterial", "HOUSING_MATERIALS", "CALLIPER_TAGS", "BRACKET_TAGS", "HousingGrid",
           "housing_grid", "refined_grid", "calliper_tag", "bracket_tag", "calliper_mesh", "bracket_mesh",
           "part_matrices", "cell_volumes", "HousingParts", "housing_parts", "housing_material"]

#: element tags of the FE calliper
CALLIPER_TAGS = {"bridge": 0, "fingers": 1, "housing": 2, "pin_boss": 3}
#: element tags of the FE bracket
BRACKET_TAGS = {"arm": 0, "abutment": 1, "tie_bar": 2, "mount_boss": 3}


@dataclass(frozen=True)
class HousingMaterial:
    """An isotropic housing material.

    Attributes
    ----------
    density : float [kg/m^3]
    E : float [Pa]
    nu : float [-]
    """

    density: float
    E: float
    nu: float


#: the material presets of :data:`oracle.fe.spec.HOUSING_PRESETS` (cast iron, aluminium)
HOUSING_MATERIALS = {name: HousingMaterial(**v) for name, v in HOUSING_PRESETS.items()}


@dataclass(frozen=True)
class HousingDims:
    """Dimensions of the FE calliper and bracket [m].

    Attributes
    ----------
    radial_clearance : float
        Between the rotor's outer radius and the calliper bridge / bracket arms.
    bridge_thickness : float
        Radial thickness of the calliper bridge and the bracket arms above the ring.
    housing_thickness : float
        Axial thickness of the piston housing (and the pin and mount bosses), inboard of the
        inboard backplate.
    finger_thickness : float
        Axial thickness of the fingers, outboard of the outboard backplate.
    finger_inner_radius : float
        Lowest radius of the fingers (snapped to a grid line of the pads).
    side_arc : float
        Tangential width of the bracket arms and pin bosses beyond the backplate ears, at the
        pads' mean radius (rounded to whole cells, at least one).
    tie_bar_depth : float
        Radial depth of the bracket's tie bar below the pads.
    """

    radial_clearance: float = HOUSING_DEFAULTS["radial_clearance"]
    bridge_thickness: float = HOUSING_DEFAULTS["bridge_thickness"]
    housing_thickness: float = HOUSING_DEFAULTS["housing_thickness"]
    finger_thickness: float = HOUSING_DEFAULTS["finger_thickness"]
    finger_inner_radius: float = HOUSING_DEFAULTS["finger_inner_radius"]
    side_arc: float = HOUSING_DEFAULTS["side_arc"]
    tie_bar_depth: float = HOUSING_DEFAULTS["tie_bar_depth"]

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"housing dimension {f.name} must be positive and finite [m], got {v}")

    @classmethod
    def from_spec(cls, spec: BrakeSpec) -> "HousingDims":
        """The dimensions of a spec's ``[housing]`` section (:data:`oracle.fe.spec.HOUSING_DEFAULTS`)."""
        return cls(**{f.name: spec[f"housing.{f.name}"] for f in fields(cls)})


@dataclass(frozen=True)
class HousingGrid:
    """The shared polar tensor grid of the calliper and the bracket and its zone boundaries.

    Attributes
    ----------
    r, theta, z : ndarray
        Grid lines [m, rad, m].
    span : (float, float) [rad]
        The backplates' angular span; the side sectors lie outside it.
    radii : dict of str -> float [m]
        ``tie`` (tie-bar bottom), ``pad_inner``, ``pad_outer``, ``finger``, ``clear`` (rotor outer
        radius plus clearance), ``top``.
    planes : dict of str -> float [m]
        ``housing`` (inboard face of the housing), ``inner_back``, ``inner_contact``,
        ``outer_contact``, ``outer_back``, ``fingers`` (outboard face of the fingers).
    """

    r: np.ndarray
    theta: np.ndarray
    z: np.ndarray
    span: tuple
    radii: dict
    planes: dict


def _vertex_lines(values: np.ndarray) -> np.ndarray:
    """Vertex grid lines of a quadratic swept mesh from all its node coordinates (every other
    distinct value: mid-side nodes lie half-way in the parameter coordinates)."""
    u = np.unique(np.round(np.asarray(values, float), 12))
    return u[::2]


def housing_grid(geom: BrakeGeometry, *, rotor_outer_radius: float, h_radial: float, h_axial: float,
                 dims: HousingDims = HousingDims()) -> HousingGrid:
    """The polar grid of the housings around the pads of ``geom``.

    Parameters
    ----------
    geom : BrakeGeometry
        The rotor and pads (their grid lines are kept).
    rotor_outer_radius : float [m]
    h_radial, h_axial : float [m]
        Target cell sizes beyond the pads' own lines.
    dims : HousingDims

    Returns
    -------
    HousingGrid
    """
    pad = geom.inner_pad.polar
    r_pad = _vertex_lines(pad[:, 0])
    th_pad = _vertex_lines(pad[:, 1])
    z_in = _vertex_lines(geom.inner_pad.polar[:, 2])
    z_out = _vertex_lines(geom.outer_pad.polar[:, 2])
    r_i, r_o = float(r_pad[0]), float(r_pad[-1])
    clear = rotor_outer_radius + dims.radial_clearance
    top = clear + dims.bridge_thickness
    if not r_o < clear:
        raise ValueError(f"the pads' outer radius {r_o:.4g} m must lie inside the rotor's outer radius plus the "
                         f"clearance, {clear:.4g} m")
    if not r_i < dims.finger_inner_radius < r_o:
        raise ValueError(f"finger_inner_radius {dims.finger_inner_radius:.4g} m must lie between the pads' radii "
                         f"{r_i:.4g} and {r_o:.4g} m")
    if not dims.tie_bar_depth < r_i:
        raise ValueError(f"tie_bar_depth {dims.tie_bar_depth:.4g} m must be below the pads' inner radius {r_i:.4g} m")
    finger = float(r_pad[np.argmin(np.abs(r_pad - dims.finger_inner_radius))])
    if finger <= r_i:
        finger = float(r_pad[1])
    tie = r_i - dims.tie_bar_depth
    r = np.unique(np.concatenate([subdivide([tie, r_i], h_radial), r_pad, subdivide([r_o, clear, top], h_radial)]))
    dth = float(np.mean(np.diff(th_pad)))
    k_side = max(1, int(round(dims.side_arc / (0.5 * (r_i + r_o) * dth))))
    theta = th_pad[0] + dth * np.arange(-k_side, th_pad.size + k_side)
    inner_back, outer_back = float(z_in[0]), float(z_out[-1])
    t_r = float(z_out[0])
    housing = inner_back - dims.housing_thickness
    fingers = outer_back + dims.finger_thickness
    z = np.unique(np.concatenate([subdivide([housing, inner_back], h_axial), z_in, subdivide([0.0, t_r], h_axial),
                                  z_out, subdivide([outer_back, fingers], h_axial)]))
    return HousingGrid(r=r, theta=theta, z=z, span=(float(th_pad[0]), float(th_pad[-1])),
                       radii={"tie": tie, "pad_inner": r_i, "pad_outer": r_o, "finger": finger, "clear": clear,
                              "top": top},
                       planes={"housing": housing, "inner_back": inner_back, "inner_contact": 0.0,
                               "outer_contact": t_r, "outer_back": outer_back, "fingers": fingers})


def refined_grid(g: HousingGrid, k: int) -> HousingGrid:
    """``g`` with every cell cut into ``k`` along each axis: the same parts (every zone boundary stays
    a grid line), a finer mesh (for convergence checks)."""
    if k < 1:
        raise ValueError(f"refinement factor must be at least 1, got {k}")

    def cut(a):
        t = np.linspace(0.0, 1.0, k + 1)[:-1]
        return np.append((a[:-1, None] + np.diff(a)[:, None] * t[None, :]).ravel(), a[-1])

    return HousingGrid(r=cut(g.r), theta=cut(g.theta), z=cut(g.z), span=g.span, radii=dict(g.radii),
                       planes=dict(g.planes))


def _zones(g: HousingGrid, r, th, z):
    R, P = g.radii, g.planes
    side = (th < g.span[0]) | (th > g.span[1])
    return {
        "side": side, "mid": ~side,
        "Zh": z < P["inner_back"], "Zi": (z > P["inner_back"]) & (z < 0.0),
        "Zr": (z > 0.0) & (z < P["outer_contact"]), "Zo": (z > P["outer_contact"]) & (z < P["outer_back"]),
        "Zf": z > P["outer_back"],
        "Rt": r < R["pad_inner"], "Rp": (r > R["pad_inner"]) & (r < R["pad_outer"]),
        "Rg": (r > R["pad_outer"]) & (r < R["clear"]), "Rb": r > R["clear"], "Rf": r > R["finger"],
    }


def calliper_tag(g: HousingGrid, r, th, z) -> np.ndarray:
    """Tag of each cell centre of ``g`` in the calliper (:data:`CALLIPER_TAGS`), -1 outside it."""
    s = _zones(g, r, th, z)
    tag = np.full(np.shape(r), -1, dtype=np.int64)
    tag[s["mid"] & s["Zh"] & ~s["Rt"]] = CALLIPER_TAGS["housing"]
    tag[s["mid"] & s["Rb"] & (s["Zi"] | s["Zr"] | s["Zo"])] = CALLIPER_TAGS["bridge"]
    tag[s["mid"] & s["Zf"] & s["Rf"]] = CALLIPER_TAGS["fingers"]
    tag[s["side"] & s["Zh"] & s["Rb"]] = CALLIPER_TAGS["pin_boss"]
    return tag


def bracket_tag(g: HousingGrid, r, th, z) -> np.ndarray:
    """Tag of each cell centre of ``g`` in the bracket (:data:`BRACKET_TAGS`), -1 outside it."""
    s = _zones(g, r, th, z)
    pads = s["Zi"] | s["Zo"]
    tag = np.full(np.shape(r), -1, dtype=np.int64)
    tag[s["side"] & pads & (s["Rg"] | s["Rb"])] = BRACKET_TAGS["arm"]
    tag[s["side"] & s["Zr"] & s["Rb"]] = BRACKET_TAGS["arm"]
    tag[s["side"] & pads & s["Rp"]] = BRACKET_TAGS["abutment"]
    tag[s["Zi"] & s["Rt"]] = BRACKET_TAGS["tie_bar"]
    tag[s["side"] & s["Zh"] & s["Rt"]] = BRACKET_TAGS["mount_boss"]
    return tag


def calliper_mesh(g: HousingGrid) -> SweptMesh:
    """The FE calliper on the grid ``g``."""
    return swept_hex_mesh(g.r, g.theta, g.z, lambda r, th, z: calliper_tag(g, r, th, z), full_circle=False)


def bracket_mesh(g: HousingGrid) -> SweptMesh:
    """The FE bracket on the grid ``g``."""
    return swept_hex_mesh(g.r, g.theta, g.z, lambda r, th, z: bracket_tag(g, r, th, z), full_circle=False)


def cell_volumes(g: HousingGrid, tag_of) -> dict:
    """Exact volume [m^3] of each tag's cells of ``g`` (polar cells: ``(r1^2 - r0^2)/2 dtheta dz``),
    from the grid alone (the FE mass is checked against it).

    Parameters
    ----------
    g : HousingGrid
    tag_of : callable
        :func:`calliper_tag` or :func:`bracket_tag` (``tag_of(g, r, th, z)``).

    Returns
    -------
    dict of int -> float
    """
    rc, tc, zc = (0.5 * (a[1:] + a[:-1]) for a in (g.r, g.theta, g.z))
    R, T, Z = np.meshgrid(rc, tc, zc, indexing="ij")
    dA = 0.5 * np.diff(g.r ** 2)
    V = dA[:, None, None] * np.diff(g.theta)[None, :, None] * np.diff(g.z)[None, None, :]
    tags = tag_of(g, R, T, Z)
    return {int(t): float(V[tags == t].sum()) for t in np.unique(tags) if t >= 0}


def part_matrices(mesh: SweptMesh, material: HousingMaterial) -> tuple:
    """Free-free stiffness [N/m] and consistent mass [kg] of one housing part, each shape
    (3 n_nodes, 3 n_nodes), node-major DOFs (x, y, z per node).

    Parameters
    ----------
    mesh : SweptMesh
    material : HousingMaterial

    Returns
    -------
    K, M : scipy.sparse.csr_matrix
    """
    (K,) = stiffness_matrices(mesh, [isotropic_D(material.E, material.nu)])
    M = mass_matrix(mesh, material.density)
    return sp.csr_matrix(K), sp.csr_matrix(M)


@dataclass(frozen=True)
class HousingParts:
    """The FE calliper and bracket of a brake spec (``calliper.model = "fe"``).

    Attributes
    ----------
    grid : HousingGrid
    calliper, bracket : SweptMesh
    calliper_material, bracket_material : HousingMaterial
    """

    grid: HousingGrid
    calliper: SweptMesh
    bracket: SweptMesh
    calliper_material: HousingMaterial
    bracket_material: HousingMaterial


def housing_parts(spec: BrakeSpec, geom: BrakeGeometry) -> HousingParts:
    """Mesh the FE calliper and bracket of ``spec`` around the pads of ``geom`` at the spec's mesh level
    (its ``h_radial``, ``h_axial``), with the dimensions of ``[housing]`` and the materials
    of ``housing.calliper_material`` and ``housing.bracket_material`` (:func:`housing_material`)."""
    mp = spec.mesh_params()
    g = housing_grid(geom, rotor_outer_radius=spec["rotor.outer_radius"], h_radial=mp["h_radial"],
                     h_axial=mp["h_axial"], dims=HousingDims.from_spec(spec))
    return HousingParts(grid=g, calliper=calliper_mesh(g), bracket=bracket_mesh(g),
                        calliper_material=housing_material(spec, "calliper"),
                        bracket_material=housing_material(spec, "bracket"))


def housing_material(spec: BrakeSpec, part: str) -> HousingMaterial:
    """The material of an FE part (``"calliper"`` or ``"bracket"``): ``housing.<part>_material.*`` of the
    spec (filled from the ``<part>.material`` preset where the spec does not give them)."""
    return HousingMaterial(**{q: spec[f"housing.{part}_material.{q}"] for q in ("density", "E", "nu")})
