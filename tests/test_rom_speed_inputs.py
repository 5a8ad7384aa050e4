"""Inputs of ``benchmarks/rom_speed.py``: the unit-cube to parameter map and its ``--mu-min``/``--mu-max``."""

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import norm

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import rom_speed  # noqa: E402

NOMINAL = {"E_x": 2.0e9, "E_z": 1.0e9, "G_xz": 3.0e8}


def test_default_mu_range_is_the_committed_benchmarks_one():
    """Without a range the map is the one the committed rom_speed*.json were written with:
    mu_c = 0.30 + 0.25 u."""
    u = np.random.default_rng(3).random((7, 4))
    got = [p["mu_c"] for p in rom_speed._from_unit(u, NOMINAL)]
    np.testing.assert_allclose(got, 0.30 + 0.25 * u[:, 0], rtol=0, atol=1e-15)


def test_mu_range_maps_unit_interval_affinely_and_leaves_moduli_alone():
    u = np.array([[0.0, 0.5, 0.5, 0.5], [1.0, 0.5, 0.5, 0.5], [0.25, norm.cdf(1.0), norm.cdf(-1.0), norm.cdf(2.0)]])
    pts = rom_speed._from_unit(u, NOMINAL, (0.15, 0.55))
    np.testing.assert_allclose([p["mu_c"] for p in pts], [0.15, 0.55, 0.25], rtol=1e-14)
    # medians at u = 0.5, nominal x exp(z sigma) at the z-quantile
    for k in NOMINAL:
        assert pts[0][k] == pytest.approx(NOMINAL[k], rel=1e-12)
    s = rom_speed.SIGMA
    assert pts[2]["E_x"] == pytest.approx(NOMINAL["E_x"] * np.exp(s["E_x"]), rel=1e-10)
    assert pts[2]["E_z"] == pytest.approx(NOMINAL["E_z"] * np.exp(-s["E_z"]), rel=1e-10)
    assert pts[2]["G_xz"] == pytest.approx(NOMINAL["G_xz"] * np.exp(2 * s["G_xz"]), rel=1e-10)
    # the moduli do not depend on the friction range
    same = rom_speed._from_unit(u, NOMINAL)
    for a, b in zip(pts, same, strict=True):
        assert all(a[k] == b[k] for k in NOMINAL)


@pytest.mark.parametrize("rng", [(0.6, 0.55), (0.3, 0.3), (-0.1, 0.4)])
def test_bad_mu_range_is_refused_with_its_values(rng):
    with pytest.raises(ValueError, match=f"lo={float(rng[0])}, hi={float(rng[1])}"):
        rom_speed._from_unit(np.zeros(4), NOMINAL, rng)


def test_main_refuses_bad_range_before_building_the_model():
    """The check comes before the (minutes-long) model build: this returns at once."""
    with pytest.raises(ValueError, match="lo=0.6, hi=0.55"):
        rom_speed.main(["--mu-min", "0.6", "--mu-max", "0.55"])
