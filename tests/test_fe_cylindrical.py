"""Materials orthotropic in (r, theta, z): rotation, its harmonic expansion, and their assembly."""

import numpy as np
import pytest

from oracle.fe.assembly import cylindrical_stiffness, stiffness_matrices
from oracle.fe.cylindrical import cylindrically_orthotropic_D, harmonic_values, rotated_about_z, z_rotation_harmonics
from oracle.fe.materials import transversely_isotropic_D
from oracle.fe.mesh import swept_hex_mesh
from oracle.fe.rotor_material import ring_material_D
from oracle.fe.spec import load_spec

#: a strongly orthotropic "radial vane" material, every constant distinct
VANES = dict(E_r=40e9, E_t=2e9, E_z=30e9, G_tz=1e9, G_rz=16e9, G_rt=3e9, nu_rt=0.2, nu_zr=0.1, nu_zt=0.05)


def _annulus(r1, r2, t, n_theta, n_z):
    return swept_hex_mesh(np.linspace(r1, r2, 3), np.linspace(0.0, 2 * np.pi, n_theta + 1),
                          np.linspace(0.0, t, n_z + 1), lambda r, th, z: np.zeros(r.shape, int), full_circle=True)


def test_a_quarter_turn_swaps_radial_and_circumferential_moduli():
    D = cylindrically_orthotropic_D(**VANES)
    Dq = rotated_about_z(D, np.pi / 2)
    # at theta = 90 deg, x is -theta and y is r
    assert Dq[0, 0] == pytest.approx(D[1, 1], rel=1e-12)
    assert Dq[1, 1] == pytest.approx(D[0, 0], rel=1e-12)
    assert Dq[3, 3] == pytest.approx(D[4, 4], rel=1e-12)  # yz (rz there) from rz
    assert Dq[4, 4] == pytest.approx(D[3, 3], rel=1e-12)  # xz (tz there) from tz
    assert np.abs(rotated_about_z(D, 0.0) - D).max() == 0.0


def test_five_harmonics_reproduce_the_rotation_at_any_angle():
    D = cylindrically_orthotropic_D(**VANES)
    A = z_rotation_harmonics(D)
    for t in np.random.default_rng(3).uniform(-np.pi, np.pi, 7):
        err = np.abs(np.tensordot(harmonic_values(t), A, axes=1) - rotated_about_z(D, t)).max()
        assert err <= 1e-12 * np.abs(D).max()


def test_transversely_isotropic_limit_is_rotation_invariant_and_assembles_the_same():
    D = transversely_isotropic_D(40e9, 30e9, 5e9, 0.26, 0.15)
    same = cylindrically_orthotropic_D(40e9, 40e9, 30e9, 5e9, 5e9, 40e9 / (2 * 1.26), 0.26, 0.15, 0.15)
    assert np.abs(same - D).max() <= 1e-12 * np.abs(D).max()
    assert np.abs(rotated_about_z(D, 0.7) - D).max() <= 1e-12 * np.abs(D).max()
    m = _annulus(0.1, 0.15, 0.01, 16, 2)
    (K,) = stiffness_matrices(m, [D])
    assert abs(cylindrical_stiffness(m, D) - K).max() <= 1e-12 * abs(K).max()


@pytest.mark.parametrize("shear", ["theta-z", "r-z"])
def test_shear_fields_store_the_energy_of_their_own_shear_modulus(shear):
    """u_theta = c r z strains only theta-z (gamma = c r); u_z = c r^2 / 2 only r-z (gamma = c r).

    Energy = G c^2 / 2 * integral of r^2 over the annulus = G c^2 / 2 * 2 pi t (r2^4 - r1^4) / 4.
    Measured on this mesh: 1e-4 (theta-z, the field is not exactly in the curved quadratic
    elements' space) and 2e-7 (r-z); a material frame turned the wrong way would pick the other
    modulus, 16 times off.
    """
    r1, r2, t = 0.1, 0.15, 0.01
    m = _annulus(r1, r2, t, 16, 2)
    K = cylindrical_stiffness(m, cylindrically_orthotropic_D(**VANES))
    x, y, z = m.coords.T
    if shear == "theta-z":
        u, G = np.c_[-y * z, x * z, 0 * z], VANES["G_tz"]
    else:
        u, G = np.c_[0 * x, 0 * y, (x**2 + y**2) / 2], VANES["G_rz"]
    energy = 0.5 * u.ravel() @ (K @ u.ravel())
    assert energy == pytest.approx(0.5 * G * 2 * np.pi * t * (r2**4 - r1**4) / 4, rel=1e-3)


def test_the_default_vane_layer_is_orthotropic_and_negative_moduli_are_refused(tmp_path):
    spec = load_spec(None)
    D, cylindrical = ring_material_D(spec)
    assert cylindrical
    assert D[4, 4] == pytest.approx(spec["rotor.ring_material.G_radial_axial"], rel=1e-12)
    assert D[3, 3] == pytest.approx(spec["rotor.ring_material.G_transverse"], rel=1e-12)
    homog = load_spec(spec.source.replace("default_brake.toml", "homogenised_ring_brake.toml"))
    assert ring_material_D(homog)[1] is False
    text = open(spec.source).read().replace('G_radial_axial = "16 GPa"', 'G_radial_axial = "-16 GPa"')
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ValueError, match=r"G_radial_axial must be at least 0 Pa.*got -1\.6e\+10"):
        load_spec(p)


def test_a_negative_orthotropy_modulus_is_refused_by_replace_too():
    with pytest.raises(ValueError, match=r"E_circumferential must be at least 0 Pa.*got -1"):
        load_spec(None).replace(values={"rotor.ring_material.E_circumferential": -1.0})
