"""Friction laws: derivatives, LuGre linearisation (DC limit, high-frequency limit, time domain), validation."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from oracle.friction import (
    CoulombFriction,
    LuGreFriction,
    VelocityDependentFriction,
    velocity_mu,
)

VEL = VelocityDependentFriction(mu_s=0.45, mu_k=0.35, v_s=7.62)
LUGRE = LuGreFriction(mu_c=0.35, mu_s=0.45, v_s=1.0, sigma0=1e3, sigma1=0.05, sigma2=0.01)


def _central_difference(f, v, h):
    return (f(v + h) - f(v - h)) / (2 * h)


# Central differences with step h have truncation error h^2 |f'''| / 6 and round-off about
# eps |f| / h. With h = 1e-4 v_s, |f'''| <~ 10 (mu_s - mu_k) / v_s^3 and |f| <~ 1 this is about
# 2e-9 (mu_s - mu_k)/v_s + 1e-12 / v_s, far below the tolerance 1e-7 (mu_s - mu_k)/v_s used below
# (the slope itself is of size (mu_s - mu_k)/v_s, so a sign or factor error would fail by 1e6x).
@pytest.mark.parametrize("law", [CoulombFriction(0.39), VEL, LUGRE], ids=["coulomb", "velocity", "lugre"])
def test_slope_matches_central_difference(law):
    v_s = getattr(law, "v_s", 1.0)
    scale = (getattr(law, "mu_s", 0.4) - getattr(law, "mu_k", getattr(law, "mu_c", 0.3))) / v_s
    v = np.linspace(0.05, 3.0, 40) * v_s
    h = 1e-4 * v_s
    fd = _central_difference(law.mu, v, h)
    np.testing.assert_allclose(law.dmu_dv(v), fd, rtol=0, atol=1e-7 * scale)


def test_stribeck_slope_matches_central_difference():
    v = np.linspace(0.05, 3.0, 40)
    fd = _central_difference(LUGRE.g, v, 1e-4)
    np.testing.assert_allclose(LUGRE.dg_dv(v), fd, rtol=0, atol=1e-7 * 0.1)


def test_velocity_law_limits_and_shape():
    v = np.array([0.0, VEL.v_s, 100 * VEL.v_s])
    mu = VEL.mu(v)
    assert mu[0] == pytest.approx(VEL.mu_s, abs=1e-15)
    assert mu[1] == pytest.approx(VEL.mu_k + (VEL.mu_s - VEL.mu_k) / np.e, rel=1e-14)
    assert mu[2] == pytest.approx(VEL.mu_k, abs=1e-15)
    # steepest fall at v = v_s / sqrt(2), value -sqrt(2/e) (mu_s - mu_k) / v_s
    v_star = VEL.v_s / np.sqrt(2)
    assert VEL.dmu_dv(v_star) == pytest.approx(-np.sqrt(2 / np.e) * 0.1 / VEL.v_s, rel=1e-13)
    assert CoulombFriction(0.4).mu(np.zeros((2, 3))).shape == (2, 3)


def test_lugre_steady_state_is_fixed_point_of_bristle_ode():
    v = np.linspace(0.1, 3.0, 7)
    z = LUGRE.z_ss(v)
    zdot = v - LUGRE.sigma0 * v * z / LUGRE.g(v)
    np.testing.assert_allclose(zdot, 0.0, atol=1e-14)
    np.testing.assert_allclose(LUGRE.mu(v), LUGRE.sigma0 * z + LUGRE.sigma2 * v, rtol=1e-14)


@pytest.mark.parametrize("v0", [0.2, 0.7, 1.0, 2.5])
def test_lugre_dc_limit_equals_slope_law(v0):
    lin = LUGRE.linearize(v0)
    assert lin.dc_gain == pytest.approx(float(LUGRE.dmu_dv(v0)), rel=1e-12)
    H = LUGRE.frequency_response(v0, np.array([1e-9, 1e-6]) * lin.b)
    np.testing.assert_allclose(H.real, LUGRE.dmu_dv(v0), rtol=1e-5)
    assert lin.mu0 == pytest.approx(float(LUGRE.mu(v0)), rel=1e-15)


def test_lugre_high_frequency_limit():
    v0 = 0.7
    lin = LUGRE.linearize(v0)
    expected = LUGRE.sigma1 * v0 * float(LUGRE.dg_dv(v0)) / float(LUGRE.g(v0)) + LUGRE.sigma2
    assert lin.high_frequency_gain == pytest.approx(expected, rel=1e-14)
    # H(i w) - H(inf) = a (sigma0 - sigma1 b) / (i w + b) decays like 1/w
    w = np.array([1e2, 1e3, 1e4]) * lin.b
    err = np.abs(lin.frequency_response(w) - expected)
    np.testing.assert_allclose(err * w, abs(lin.a * (lin.sigma0 - lin.sigma1 * lin.b)), rtol=1e-3)


def _lugre_rhs_jacobian(law, v0, h=1e-6):
    """Numerical Jacobians of the nonlinear LuGre model at steady sliding (independent of linearize)."""

    def f(v, z):
        return v - law.sigma0 * abs(v) * z / float(law.g(v))

    def mu(v, z):
        return law.sigma0 * z + law.sigma1 * f(v, z) + law.sigma2 * v

    z0 = float(law.z_ss(v0))
    hz = h * z0
    fv = (f(v0 + h, z0) - f(v0 - h, z0)) / (2 * h)
    fz = (f(v0, z0 + hz) - f(v0, z0 - hz)) / (2 * hz)
    mv = (mu(v0 + h, z0) - mu(v0 - h, z0)) / (2 * h)
    mz = (mu(v0, z0 + hz) - mu(v0, z0 - hz)) / (2 * hz)
    return fz, fv, mz, mv


def test_lugre_state_space_matches_numerical_jacobian():
    v0 = 0.7
    A, B, C, D = LUGRE.linearize(v0).state_space()
    fz, fv, mz, mv = _lugre_rhs_jacobian(LUGRE, v0)
    # central differences with relative step 1e-6: truncation ~1e-12, round-off ~1e-10 relative
    np.testing.assert_allclose([A, B, C, D], [fz, fv, mz, mv], rtol=1e-7, atol=1e-9)


def test_lugre_frequency_response_matches_time_domain_simulation():
    """Drive the *nonlinear* LuGre ODE with v = v0 + eps sin(w t) and read gain and phase of mu."""
    v0, eps = 0.7, 1e-5
    lin = LUGRE.linearize(v0)
    w = lin.b  # the corner frequency, where H is farthest from both of its limits
    law = LUGRE

    def rhs(t, z):
        v = v0 + eps * np.sin(w * t)
        return [v - law.sigma0 * abs(v) * z[0] / float(law.g(v))]

    period = 2 * np.pi / w
    t_end = 40 * period  # transients decay like exp(-b t): exp(-40 * 2 pi) is nil
    t = np.linspace(t_end - 4 * period, t_end, 801)
    sol = solve_ivp(rhs, (0, t_end), [float(law.z_ss(v0))], t_eval=t, rtol=1e-12, atol=1e-18, method="DOP853")
    z = sol.y[0]
    v = v0 + eps * np.sin(w * t)
    mu = (law.sigma0 * z + law.sigma1 * np.array([rhs(ti, [zi])[0] for ti, zi in zip(t, z, strict=True)])
          + law.sigma2 * v)
    # least-squares fit mu - mu0 = eps (Re H sin + Im H cos)
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, mu, rcond=None)
    H_sim = (coef[0] + 1j * coef[1]) / eps
    H_lin = complex(lin.frequency_response(w))
    # quadratic nonlinear terms go to DC and 2w (orthogonal to the fit's sin/cos columns); the cubic
    # ones change the fundamental by O((eps/v0)^2) ~ 2e-10; measured agreement was about 5e-8
    # (integrator and sampling), so 1e-6 leaves margin while a wrong a, b or sigma term fails by > 1e-2
    assert abs(H_sim - H_lin) < 1e-6 * abs(H_lin)
    # and the response is genuinely frequency dependent here (not the slope law)
    assert abs(H_lin - lin.dc_gain) > 0.1 * abs(lin.dc_gain)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: VelocityDependentFriction(0.45, 0.35, 0.0), r"v_s must be > 0, got 0\.0"),
        (lambda: VelocityDependentFriction(0.45, 0.35, -2.0), r"v_s must be > 0, got -2\.0"),
        (lambda: VelocityDependentFriction(0.30, 0.35, 1.0), r"mu_s = 0\.3 must be >= .* mu_k = 0\.35"),
        (lambda: VelocityDependentFriction(0.45, float("nan"), 1.0), r"mu_k must be finite, got nan"),
        (lambda: CoulombFriction(-0.1), r"mu_c must be >= 0, got -0\.1"),
        (lambda: LuGreFriction(0.4, 0.3, 1.0, 1e5), r"mu_s = 0\.3 must be >= .* mu_c = 0\.4"),
        (lambda: LuGreFriction(0.3, 0.4, 1.0, 0.0), r"sigma0 must be > 0, got 0\.0"),
        (lambda: LuGreFriction(0.3, 0.4, 1.0, 1e5, sigma1=-1.0), r"sigma1 must be >= 0, got -1\.0"),
        (lambda: LUGRE.linearize(0.0), r"v0 .* must be > 0, got 0\.0"),
        (lambda: LUGRE.mu(np.array([0.1, -0.5])), r"v >= 0, got min v = -0\.5"),
    ],
)
def test_parameter_validation_names_the_value(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_non_number_parameter_is_type_error():
    with pytest.raises(TypeError, match=r"mu_c must be a real number, got 'a'"):
        CoulombFriction("a")


def test_laws_are_frozen_and_pure_function_agrees():
    with pytest.raises(AttributeError):
        VEL.mu_s = 0.5
    v = np.linspace(0, 20, 11)
    np.testing.assert_array_equal(VEL.mu(v), velocity_mu(v, 0.45, 0.35, 7.62))


def test_law_parameters_are_the_laws_required_fields():
    # the one table of each law's parameters (study specs and oracles read it) matches the dataclasses
    from dataclasses import MISSING, fields

    from oracle.friction import LAW_PARAMETERS

    classes = {"coulomb": CoulombFriction, "velocity": VelocityDependentFriction, "lugre": LuGreFriction}
    assert set(LAW_PARAMETERS) == set(classes)
    for law, cls in classes.items():
        required = tuple(f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING)
        assert LAW_PARAMETERS[law] == required, law
