"""The FE calliper and bracket (oracle/fe/housing.py): where the parts sit, the coincident nodes
their springs join, total mass against the exact polar volume, six rigid-body modes free-free,
and the first elastic frequencies converging under refinement of the same geometry."""

import numpy as np
import pytest
import scipy.sparse.linalg as sla
from scipy.spatial import cKDTree

from oracle.fe.geometry import build_geometry
from oracle.fe.housing import (BRACKET_TAGS, CALLIPER_TAGS, HOUSING_MATERIALS, HousingDims, bracket_mesh,
                               bracket_tag, calliper_mesh, calliper_tag, cell_volumes, housing_grid, part_matrices,
                               refined_grid)
from oracle.fe.spec import load_spec


@pytest.fixture(scope="module")
def coarse():
    s = load_spec(level="coarse")
    mp = s.mesh_params()
    geom = build_geometry(s)
    g = housing_grid(geom, rotor_outer_radius=s["rotor.outer_radius"], h_radial=mp["h_radial"],
                     h_axial=mp["h_axial"])
    return s, geom, g


def _free_modes_hz(mesh, material, k=10):
    K, M = part_matrices(mesh, material)
    ev = sla.eigsh(K, k=k, M=M, sigma=-1e3, which="LM", return_eigenvectors=False)
    return np.sort(np.sqrt(np.abs(ev)) * np.sign(ev)) / (2 * np.pi), M


def test_parts_leave_the_rotor_and_pads_free_and_share_no_cell(coarse):
    s, geom, g = coarse
    rc, tc, zc = (0.5 * (a[1:] + a[:-1]) for a in (g.r, g.theta, g.z))
    R, T, Z = np.meshgrid(rc, tc, zc, indexing="ij")
    c, b = calliper_tag(g, R, T, Z), bracket_tag(g, R, T, Z)
    assert not np.any((c >= 0) & (b >= 0))
    ring = (R < s["rotor.outer_radius"] + 1e-9) & (Z > 0) & (Z < s["rotor.ring_thickness"])
    pads = ((R > g.radii["pad_inner"]) & (R < g.radii["pad_outer"]) & (T > g.span[0]) & (T < g.span[1])
            & (Z > g.planes["inner_back"]) & (Z < g.planes["outer_back"]))
    assert not np.any((ring | pads) & ((c >= 0) | (b >= 0)))
    assert set(np.unique(c[c >= 0])) == set(CALLIPER_TAGS.values())
    assert set(np.unique(b[b >= 0])) == set(BRACKET_TAGS.values())


def test_spring_faces_have_coincident_nodes(coarse):
    """Piston housing on the inboard backplate's back face, fingers on the outboard one's, the bracket
    abutments at the backplate ears' end faces, the pin bosses on the bracket arms."""
    _s, geom, g = coarse
    cal, br = calliper_mesh(g), bracket_mesh(g)

    def covered(a, b):   # every point of a has a node of b within 1e-9 m
        d, _ = cKDTree(b).query(a)
        return bool(np.all(d < 1e-9))

    ip, op = geom.inner_pad, geom.outer_pad
    back_in = ip.coords[np.abs(ip.polar[:, 2] - g.planes["inner_back"]) < 1e-12]
    assert back_in.shape[0] > 0 and covered(back_in, cal.coords)
    back_out = op.polar[np.abs(op.polar[:, 2] - g.planes["outer_back"]) < 1e-12]
    fingers = op.coords[np.abs(op.polar[:, 2] - g.planes["outer_back"]) < 1e-12][back_out[:, 0] >= g.radii["finger"]]
    assert fingers.shape[0] > 0 and covered(fingers, cal.coords)
    for pad in (ip, op):
        ear_end = pad.coords[np.abs(pad.polar[:, 1] - g.span[0]) < 1e-12]
        assert ear_end.shape[0] > 0 and covered(ear_end, br.coords)
    boss = cal.coords[(np.abs(cal.polar[:, 2] - g.planes["inner_back"]) < 1e-12)
                      & ((cal.polar[:, 1] < g.span[0] - 1e-12) | (cal.polar[:, 1] > g.span[1] + 1e-12))]
    assert boss.shape[0] > 0 and covered(boss, br.coords)


@pytest.mark.parametrize("part, mesh_of, tag_of", [("calliper", calliper_mesh, calliper_tag),
                                                   ("bracket", bracket_mesh, bracket_tag)])
def test_mass_and_six_rigid_modes_free_free(coarse, part, mesh_of, tag_of):
    _s, _geom, g = coarse
    mat = HOUSING_MATERIALS["cast_iron"]
    f, M = _free_modes_hz(mesh_of(g), mat)
    ux = np.zeros(M.shape[0])
    ux[0::3] = 1.0
    exact = mat.density * sum(cell_volumes(g, tag_of).values())
    m_fe = ux @ (M @ ux)
    assert m_fe == pytest.approx(exact, rel=1e-4)                 # quadratic arcs: 1e-5 here
    assert np.all(np.abs(f[:6]) < 1e-3 * f[6]) and f[6] > 100.0
    light = HOUSING_MATERIALS["aluminium"]
    assert (ux @ (part_matrices(mesh_of(g), light)[1] @ ux)) == pytest.approx(m_fe * light.density / mat.density,
                                                                             rel=1e-12)


def test_first_elastic_frequencies_converge_under_refinement(coarse):
    """The same geometry with every cell cut in two: the bracket's first three elastic frequencies
    move down (a finer mesh is softer) by less than 4.5 % (quadratic elements; measured 1.4-3.8 %
    from the coarse grid to cut 2, 0.2-0.4 % from cut 2 to cut 3)."""
    _s, _geom, g = coarse
    mat = HOUSING_MATERIALS["cast_iron"]
    f1 = _free_modes_hz(bracket_mesh(g), mat)[0][6:9]
    f2 = _free_modes_hz(bracket_mesh(refined_grid(g, 2)), mat)[0][6:9]
    assert np.all(f2 <= f1 * (1 + 1e-9)) and np.all((f1 - f2) / f2 < 0.045)
    assert refined_grid(g, 1).r.tolist() == g.r.tolist()
    with pytest.raises(ValueError, match="at least 1"):
        refined_grid(g, 0)


def test_bad_dimensions_are_refused(coarse):
    s, geom, _g = coarse
    with pytest.raises(ValueError, match="must be positive"):
        HousingDims(bridge_thickness=0.0)
    with pytest.raises(ValueError, match="finger_inner_radius"):
        housing_grid(geom, rotor_outer_radius=s["rotor.outer_radius"], h_radial=0.03, h_axial=0.03,
                     dims=HousingDims(finger_inner_radius=0.5))
