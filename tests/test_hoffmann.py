"""Hoffmann's 2-dof model through the dense CEA against its closed-form flutter onsets."""

import numpy as np
import pytest

from oracle.cea import solve_dense
from oracle.lumped import (
    critical_friction_by_cea,
    hoffmann_char_poly,
    hoffmann_onset,
    hoffmann_onset_equal_damping,
    hoffmann_onset_undamped,
    hoffmann_qep,
)

DEFAULTS = dict(m=1.0, k11=1.0, k12=0.1, k21=0.1, k22=1.2, k3=1.0)
OTHER = dict(m=2.5, k11=3.0, k12=0.4, k21=0.7, k22=2.2, k3=1.5)
STIFF = {k: v for k, v in DEFAULTS.items() if k != "m"}


def _onset_by_cea(params, **damping):
    return critical_friction_by_cea(lambda mu: hoffmann_qep(mu, **params, **damping), 0.0, 2.0)


def test_qep_matrices():
    M, C, K = hoffmann_qep(0.3, **DEFAULTS, c1=0.02, c2=0.01)
    np.testing.assert_array_equal(M, np.eye(2))
    np.testing.assert_array_equal(C, np.diag([0.02, 0.01]))
    np.testing.assert_allclose(K, [[1.0, 0.1 - 0.3], [0.1, 1.2]], rtol=1e-15)


@pytest.mark.parametrize("params", [DEFAULTS, OTHER], ids=["defaults", "other"])
def test_characteristic_polynomial_roots_are_the_cea_eigenvalues(params):
    res = solve_dense(*hoffmann_qep(0.5, **params, c1=0.03, c2=0.07))
    roots = np.roots(hoffmann_char_poly(0.5, **params, c1=0.03, c2=0.07))
    roots = np.sort_complex(roots[roots.imag > 0])
    np.testing.assert_allclose(np.sort_complex(res.eigenvalues), roots, rtol=1e-12)


@pytest.mark.parametrize("params", [DEFAULTS, OTHER], ids=["defaults", "other"])
def test_undamped_onset_by_cea_equals_closed_form(params):
    mu_c = hoffmann_onset_undamped(**{k: v for k, v in params.items() if k != "m"})
    assert _onset_by_cea(params) == pytest.approx(mu_c, rel=1e-8, abs=0)
    assert mu_c == pytest.approx(hoffmann_onset(**params), rel=1e-15)


def test_square_root_growth_past_onset():
    mu_c = hoffmann_onset_undamped(**STIFF)
    dmu = np.logspace(-6, -2, 9)
    sigma = np.array([solve_dense(*hoffmann_qep(mu_c + d)).growth_rate.max() for d in dmu])
    slope = np.polyfit(np.log(dmu), np.log(sigma), 1)[0]
    assert slope == pytest.approx(0.5, abs=0.02)
    # and the prefactor: sigma ~ sqrt(k21 k3 dmu) / (2 sqrt(m (k11 + k22) / 2)); the next term is
    # O(k21 k3 dmu / ((k11 + k22)/2)^2) relative, below 1e-3 over this range
    pred = np.sqrt(0.1 * 1.0 * dmu) / (2 * np.sqrt(1.0 * 2.2 / 2))
    np.testing.assert_allclose(sigma, pred, rtol=1e-3)
    # below the onset the real parts are zero up to round-off
    below = solve_dense(*hoffmann_qep(mu_c - 1e-4)).growth_rate
    assert np.abs(below).max() < 1e-12


@pytest.mark.parametrize("c", [0.005, 0.02, 0.1])
@pytest.mark.parametrize("params", [DEFAULTS, OTHER], ids=["defaults", "other"])
def test_equal_damping_onset(params, c):
    closed = hoffmann_onset_equal_damping(c, **params)
    assert hoffmann_onset(**params, c1=c, c2=c) == pytest.approx(closed, rel=1e-12)
    assert _onset_by_cea(params, c1=c, c2=c) == pytest.approx(closed, rel=1e-7, abs=0)


@pytest.mark.parametrize("c1, c2", [(0.03, 0.01), (0.01, 0.03), (0.01, 0.0), (0.0, 0.02), (0.1, 0.05)])
@pytest.mark.parametrize("params", [DEFAULTS, OTHER], ids=["defaults", "other"])
def test_unequal_damping_onset(params, c1, c2):
    closed = hoffmann_onset(**params, c1=c1, c2=c2)
    assert _onset_by_cea(params, c1=c1, c2=c2) == pytest.approx(closed, rel=1e-7, abs=0)
    # at the onset a pair sits on the imaginary axis: sigma crosses zero there
    s_below = solve_dense(*hoffmann_qep(closed * (1 - 1e-4), **params, c1=c1, c2=c2)).growth_rate.max()
    s_above = solve_dense(*hoffmann_qep(closed * (1 + 1e-4), **params, c1=c1, c2=c2)).growth_rate.max()
    assert s_below < 0 < s_above


def test_destabilisation_paradox():
    mu_c = hoffmann_onset_undamped(**STIFF)
    for eps in [1e-2, 1e-3, 1e-4]:
        assert hoffmann_onset(**DEFAULTS, c1=eps, c2=eps) > mu_c  # equal damping: up
        assert hoffmann_onset(**DEFAULTS, c1=3 * eps, c2=eps) < mu_c  # unequal: down
    # the drop does not vanish with the damping: limit a0* = r (k11 + k22 - r),
    # r = (c1 k22 + c2 k11) / (c1 + c2) (here c1 = 3 c2: r = (3 * 1.2 + 1.0) / 4 = 1.15)
    r = (3 * 1.2 + 1.0) / 4
    limit = (r * (2.2 - r) - 1.2 + 0.1 * 0.1) / (0.1 * 1.0)
    assert limit < mu_c - 0.01
    gaps = [abs(hoffmann_onset(**DEFAULTS, c1=3 * e, c2=e) - limit) for e in (1e-2, 1e-3, 1e-4)]
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 1e-6
    # the CEA agrees that the undamped system is stable where the slightly damped one is not
    mu = 0.5 * (limit + mu_c)
    assert not solve_dense(*hoffmann_qep(mu)).unstable.any()
    assert solve_dense(*hoffmann_qep(mu, c1=3e-4, c2=1e-4), unstable_tol=0.0).unstable.any()


def test_bracket_errors():
    build = lambda mu: hoffmann_qep(mu)  # noqa: E731
    with pytest.raises(ValueError, match=r"already unstable at mu_lo = 0\.5"):
        critical_friction_by_cea(build, 0.5, 1.0)
    with pytest.raises(ValueError, match=r"still stable at mu_hi = 0\.1"):
        critical_friction_by_cea(build, 0.0, 0.1)
    with pytest.raises(ValueError, match=r"mu_lo < mu_hi, got mu_lo = 1\.0, mu_hi = 0\.0"):
        critical_friction_by_cea(build, 1.0, 0.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(k21=0.0), r"k21 \* k3 > 0, got k21 = 0\.0"),
        (dict(k3=-1.0), r"k3 = -1\.0"),
        (dict(m=0.0), r"mass m must be > 0, got 0\.0"),
        (dict(c1=-0.1), r"damping must be >= 0, got c1 = -0\.1"),
    ],
)
def test_onset_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        hoffmann_onset(**{**DEFAULTS, **kwargs})
