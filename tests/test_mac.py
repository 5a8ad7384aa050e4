"""MAC utilities: identities that hold exactly, and the subspace form."""

import numpy as np
import pytest

from uqbrake.modes.mac import auto_mac, mac_matrix, mac_pairs, subspace_mac


def _shapes(rng, n_dof=12, n_modes=4):
    return rng.standard_normal((n_dof, n_modes)) + 1j * rng.standard_normal((n_dof, n_modes))


def test_identical_orthogonal_and_complex_scaled_shapes():
    rng = np.random.default_rng(11)
    a = _shapes(rng)
    q, _ = np.linalg.qr(a)  # orthonormal columns: mutually orthogonal shapes
    c = (2.5 - 1.7j) * np.exp(1j * rng.uniform(0, 2 * np.pi, 4))
    m = mac_matrix(q, q * c)
    np.testing.assert_allclose(np.diag(m), 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(m - np.diag(np.diag(m)), 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(auto_mac(q), np.eye(4), atol=1e-12)
    np.testing.assert_allclose(mac_pairs(a, 3j * a), 1.0, atol=1e-12)


def test_mac_matches_the_definition_and_ignores_phase():
    rng = np.random.default_rng(5)
    a, b = _shapes(rng, 9, 3), _shapes(rng, 9, 5)
    m = mac_matrix(a, b)
    i, j = 2, 4
    ref = abs(np.vdot(a[:, i], b[:, j])) ** 2 / (np.vdot(a[:, i], a[:, i]).real * np.vdot(b[:, j], b[:, j]).real)
    assert m.shape == (3, 5)
    assert m[i, j] == pytest.approx(ref, rel=1e-12)
    np.testing.assert_allclose(mac_matrix(b, a), m.T, rtol=1e-12)
    # the complex MAC is not the real MAC of real parts: a 90-degree phase difference still gives 1
    x = rng.standard_normal(9)
    assert mac_matrix(x, 1j * x)[0, 0] == pytest.approx(1.0, abs=1e-14)
    # a shape at 60 degrees to another: MAC = cos^2(60) = 0.25
    e1, e2 = np.eye(9)[:, 0], np.eye(9)[:, 1]
    assert mac_matrix(e1, np.cos(np.pi / 3) * e1 + np.sin(np.pi / 3) * e2)[0, 0] == pytest.approx(0.25, abs=1e-14)


def test_subspace_mac_of_a_mixed_shape_in_a_two_shape_span():
    rng = np.random.default_rng(2)
    q, _ = np.linalg.qr(_shapes(rng, 10, 3))
    mix = 0.6 * q[:, 0] + (0.8j) * q[:, 1]
    assert mac_matrix(mix, q[:, 0])[0, 0] == pytest.approx(0.36, abs=1e-12)
    assert subspace_mac(mix, q[:, :2])[0] == pytest.approx(1.0, abs=1e-12)
    # one-column basis: the ordinary MAC
    assert subspace_mac(mix, q[:, 1])[0] == pytest.approx(0.64, abs=1e-12)
    # nearly parallel basis (coalescing pair): rank truncation, no spurious second direction
    basis = np.column_stack([q[:, 0], q[:, 0] + 1e-14 * q[:, 2]])
    assert subspace_mac(q[:, 2], basis)[0] == pytest.approx(0.0, abs=1e-12)


def test_errors_show_the_offending_sizes():
    with pytest.raises(ValueError, match="a has 3 DOFs, b has 4"):
        mac_matrix(np.ones(3), np.ones(4))
    with pytest.raises(ValueError, match=r"zero shapes \(columns \[1\]\)"):
        mac_matrix(np.ones((3, 2)) * [1, 0], np.ones(3))
