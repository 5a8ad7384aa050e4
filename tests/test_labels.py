"""Labels: nodal diameters/circles of analytic rotor shapes, energy fractions of tagged shapes."""

import numpy as np
import pytest

from uqbrake.modes.labels import (
    FamilyLabel,
    RotorSurface,
    dominant_component,
    energy_fractions,
    label_shapes,
    nodal_counts,
    polar_coordinates,
)


def _polar_grid(n_rings=6, n_theta=40, r_in=0.08, r_out=0.16, rng=None):
    r = np.linspace(r_in, r_out, n_rings)
    th = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    R, T = np.meshgrid(r, th, indexing="ij")
    R, T = R.ravel(), T.ravel()
    if rng is not None:  # scramble node order: rings are found from radii, not from the order
        p = rng.permutation(R.size)
        R, T = R[p], T[p]
    return RotorSurface(np.arange(R.size), T, R), R, T


@pytest.mark.parametrize("m", range(0, 10))
def test_ring_shape_cos_m_theta_gives_m_nodal_diameters_and_no_circle(m):
    rng = np.random.default_rng(m)
    surf, R, T = _polar_grid(rng=rng)
    w = (R / R.max()) ** 2 * np.cos(m * T + 0.7) + 0.02 * rng.standard_normal(R.size)
    mm, nn = nodal_counts(w, surf)
    assert (mm[0], nn[0]) == (m, 0)


@pytest.mark.parametrize("m", [0, 2, 5, 9])
def test_radial_sign_change_gives_one_nodal_circle_also_for_travelling_waves(m):
    surf, R, T = _polar_grid(n_rings=7)
    r_mid = 0.5 * (R.min() + R.max())
    standing = (R - r_mid) * np.cos(m * T)
    travelling = (R - r_mid) * np.exp(1j * m * T) * np.exp(0.4j)  # complex mode shape
    two_circles = (R - 0.10) * (R - 0.14) * np.cos(m * T)
    mm, nn = nodal_counts(np.column_stack([standing, travelling, two_circles]), surf)
    np.testing.assert_array_equal(mm, [m, m, m])
    np.testing.assert_array_equal(nn, [1, 1, 2])


def test_one_ring_gives_nodal_diameters_and_unknown_circles():
    surf, R, T = _polar_grid(n_rings=1, n_theta=30)
    mm, nn = nodal_counts(np.cos(4 * T), surf)
    assert (mm[0], nn[0]) == (4, -1)
    assert FamilyLabel(0, "R", 0.9, 4, -1).text == "R (4,?)"


def test_polar_coordinates_about_each_axis():
    xyz = np.array([[0.0, 0.1, 0.5], [0.2, 0.0, -1.0]])
    th, r = polar_coordinates(xyz, axis=2)
    np.testing.assert_allclose(th, [np.pi / 2, 0.0])
    np.testing.assert_allclose(r, [0.1, 0.2])
    th, r = polar_coordinates(xyz, axis=0)  # (y, z) plane
    np.testing.assert_allclose(r, [np.hypot(0.1, 0.5), 1.0])


def test_energy_fractions_pick_the_dominant_component():
    rng = np.random.default_rng(1)
    comps = ["R"] * 6 + ["IP"] * 4 + ["OP"] * 4 + ["C"] * 2
    x = np.zeros((16, 2), complex)
    x[:6, 0] = 0.1 * rng.standard_normal(6)
    x[6:10, 0] = 1j * np.array([1.0, 2.0, 2.0, 1.0])  # inner pad: energy 10 of the total
    x[:6, 1] = np.array([3.0, -3.0, 3.0, -3.0, 3.0, -3.0])  # rotor: 54
    x[14:, 1] = 3.0  # calliper: 18
    frac, codes = energy_fractions(x, comps)
    assert codes == ["C", "IP", "OP", "R"]
    np.testing.assert_allclose(frac.sum(axis=1), 1.0)
    e_r0 = np.sum(np.abs(x[:6, 0]) ** 2)
    np.testing.assert_allclose(frac[0], [0, 10 / (10 + e_r0), 0, e_r0 / (10 + e_r0)])
    np.testing.assert_allclose(frac[1], [18 / 72, 0, 0, 54 / 72])
    assert dominant_component(frac, codes) == ["IP", "R"]
    # a heavy calliper (diagonal mass) takes over mode 1: 18 * 4 = 72 > 54
    w = np.where(np.array(comps) == "C", 4.0, 1.0)
    frac_m, _ = energy_fractions(x, comps, mass=w)
    assert dominant_component(frac_m, codes) == ["IP", "C"]
    # the same through a (diagonal) matrix
    np.testing.assert_allclose(energy_fractions(x, comps, mass=np.diag(w))[0], frac_m)


def test_label_shapes_combine_component_and_nodal_counts():
    surf, R, T = _polar_grid(n_rings=4, n_theta=24)
    n_s = R.size
    comps = ["R"] * n_s + ["IP"] * 5
    x = np.zeros((n_s + 5, 2), complex)
    x[:n_s, 0] = np.cos(3 * T)
    x[:n_s, 1] = 0.05 * np.cos(2 * T)
    x[n_s:, 1] = 1.0
    labs = label_shapes(x, components=comps, surface=surf, families=[4, 7])
    assert [(lb.family, lb.component, lb.mn) for lb in labs] == [(4, "R", "(3,0)"), (7, "IP", "(2,0)")]
    assert labs[0].text == "R (3,0)" and labs[0].fraction == pytest.approx(1.0)
    with pytest.raises(ValueError, match="component must be one of"):
        FamilyLabel(0, "XX", 0.5)


def test_plate_model_rotor_modes_get_m_and_n_right():
    """Kirchhoff annular rotor of uqbrake.calibration (an independent model, labels by harmonic
    energy and radial rank): its shapes at 3 radii x 24 angles give the same (m, n), incl. (m,0)
    for m = 2..9 and the first nodal-circle modes."""
    annular = pytest.importorskip("uqbrake.calibration.annular_rotor")
    model = annular.AnnularRotorModel()
    pred = model()
    th, r = polar_coordinates(model.observation_points)
    m, n = nodal_counts(pred.shapes, RotorSurface(np.arange(r.size), th, r))
    ours = [f"({a},{b})" for a, b in zip(m, n, strict=True)]
    assert ours == list(pred.labels)
    assert {f"({k},0)" for k in range(2, 10)} <= set(ours) and "(2,1)" in ours
