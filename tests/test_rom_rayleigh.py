"""The shipped Rayleigh-damped brake spec (oracle/fe/default_brake_rayleigh.toml) and its fit."""

import re

import numpy as np
import pytest

from oracle.fe.spec import default_spec_path, load_spec
from oracle.rom.rayleigh import RAYLEIGH_SPEC_PATH, fit_rayleigh, rayleigh_ratio, rayleigh_spec_text


def test_fit_recovers_exact_rayleigh_damping():
    f = np.array([800.0, 1500.0, 3000.0, 7000.0])
    fit = fit_rayleigh(f, rayleigh_ratio(f, 120.0, 3e-8))
    assert fit.alpha == pytest.approx(120.0, rel=1e-10) and fit.beta == pytest.approx(3e-8, rel=1e-10)
    assert fit.max_error < 1e-14
    with pytest.raises(ValueError, match="at least 2 modes"):
        fit_rayleigh([1000.0], [0.01])


def test_shipped_spec_loads_and_its_damping_fits_table_1():
    default = load_spec(default_spec_path())
    f, z = default.table("damping.table_frequency"), default.table("damping.table_ratio")
    assert f.size == 12  # the paper's Table 1(b)
    fit = fit_rayleigh(f, z)
    s = load_spec(RAYLEIGH_SPEC_PATH)
    assert s.choice("damping.model") == "rayleigh"
    alpha, beta = s["damping.rayleigh_alpha"], s["damping.rayleigh_beta"]
    assert alpha == pytest.approx(fit.alpha, rel=1e-9) and beta == pytest.approx(fit.beta, rel=1e-9)
    # least squares: the residual is orthogonal to both basis functions (interior optimum)
    assert alpha > 0 and beta > 0
    w = 2 * np.pi * f
    e = rayleigh_ratio(f, alpha, beta) - z
    for col in (1 / (2 * w), w / 2):
        assert abs(col @ e) <= 1e-8 * np.linalg.norm(col) * np.linalg.norm(z)
    # the fitted ratios reproduce Table 1 within the fit error stated in the file
    stated = float(re.search(r"^# fit_max_error = (\S+)$", RAYLEIGH_SPEC_PATH.read_text(), flags=re.M).group(1))
    assert stated == pytest.approx(fit.max_error, rel=1e-9)
    assert np.all(np.abs(e) <= stated * (1 + 1e-9)), (np.abs(e).max(), stated)
    assert np.sqrt(np.mean(e**2)) == pytest.approx(fit.rms_error, rel=1e-6)
    # everything else as the default
    for k, v in default.values.items():
        if not k.startswith("damping.rayleigh"):
            assert s.values[k] == v, k


def test_shipped_spec_is_current():
    default = load_spec(default_spec_path())
    fit = fit_rayleigh(default.table("damping.table_frequency"), default.table("damping.table_ratio"))
    expected = rayleigh_spec_text(default_spec_path().read_text(), fit)
    assert RAYLEIGH_SPEC_PATH.read_text() == expected, \
        "oracle/fe/default_brake_rayleigh.toml is stale: run `python -m oracle.rom.rayleigh`"


def test_rom_adapter_takes_the_shipped_spec():
    from oracle.fe.model import build_model
    from oracle.rom.fe import fe_parametric_qep

    s = load_spec(RAYLEIGH_SPEC_PATH, level="coarse")
    prob = fe_parametric_qep(build_model(s))
    th = prob.theta({})
    assert th["C_mass"] == s["damping.rayleigh_alpha"] and th["C_fixed"] == s["damping.rayleigh_beta"]
