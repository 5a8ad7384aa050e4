"""Designs: stratification of LHS, Sobol balance, MC prefix property, grid midpoints, seeding."""

import numpy as np
import pytest
from scipy.stats import qmc

from uqbrake.inputs.design import map_to_inputs, unit_design
from uqbrake.inputs.distributions import LogNormal, Uniform


def test_lhs_has_one_point_per_stratum_and_optimisation_lowers_discrepancy():
    n, d = 64, 3
    U = unit_design("lhs", n, d, seed=5)
    for j in range(d):
        assert np.array_equal(np.sort(np.floor(U[:, j] * n).astype(int)), np.arange(n))
    plain = unit_design("lhs", n, d, seed=5, optimization=None)
    assert qmc.discrepancy(U, method="CD") < qmc.discrepancy(plain, method="CD")


def test_sobol_power_of_two_is_balanced():
    U = unit_design("sobol", 64, 2, seed=1)
    # a (t, m, s)-net: each of the 8 x 8 elementary boxes holds exactly one point (t = 0 for d = 2)
    cells = np.floor(U * 8).astype(int)
    assert len({tuple(c) for c in cells}) == 64


def test_mc_rows_are_a_prefix_of_a_larger_design():
    small, big = unit_design("mc", 10, 2, seed=3), unit_design("mc", 50, 2, seed=3)
    assert np.array_equal(small, big[:10])


def test_grid_midpoints_and_size_check():
    U = unit_design("grid", 6, 2, levels=[2, 3])
    assert np.allclose(U[:, 0], [0.25, 0.25, 0.25, 0.75, 0.75, 0.75])
    assert np.allclose(U[:, 1], [1 / 6, 0.5, 5 / 6] * 2)
    with pytest.raises(ValueError, match="has 6 points, but n = 5"):
        unit_design("grid", 5, 2, levels=[2, 3])


@pytest.mark.parametrize("method", ["lhs", "sobol", "mc"])
def test_same_seed_same_bits_other_seed_other_points(method):
    a = unit_design(method, 32, 2, seed=np.random.default_rng(9))
    b = unit_design(method, 32, 2, seed=9)
    c = unit_design(method, 32, 2, seed=10)
    assert a.tobytes() == b.tobytes()
    assert not np.allclose(a, c)


def test_map_to_inputs_uses_each_marginals_inverse_cdf():
    U = np.array([[0.5, 0.5], [0.25, 0.75]])
    X = map_to_inputs(U, {"mu": Uniform(0.1, 0.4), "E": LogNormal(10.0, 0.2)})
    s = np.sqrt(np.log(1.04))
    assert X[0, 0] == pytest.approx(0.25) and X[1, 0] == pytest.approx(0.175)
    assert X[0, 1] == pytest.approx(10.0 * np.exp(-s * s / 2))  # lognormal median exp(m)


def test_unknown_method():
    with pytest.raises(ValueError, match="unknown design method 'halton'"):
        unit_design("halton", 4, 1)
