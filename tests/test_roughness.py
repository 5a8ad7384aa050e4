"""Roughness: full KL reproduces the correlation matrix, truncation keeps exact marginals, the
field's correlation matches the kernel, i.i.d. heights are seeded; KL latents in a spec."""

import numpy as np
import pytest
from scipy import special, stats

from uqbrake.inputs.distributions import Beta
from uqbrake.inputs.roughness import (correlation_matrix, iid_heights, initial_gaps, kl_basis, kl_gaussian_field,
                               kl_heights, latent_values)
from uqbrake.study.spec import parse_spec

ROUGH = Beta(35.79, 15.39, loc=0.0, scale=360.0)


def grid_coords(nx=8, ny=5, h=1.0):
    x, y = np.meshgrid(np.arange(nx) * h, np.arange(ny) * h, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel()])


@pytest.mark.parametrize("kernel", ["squared_exponential", "exponential"])
def test_full_expansion_reproduces_correlation(kernel):
    X = grid_coords()
    b = kl_basis(X, 2.5, X.shape[0], kernel)
    R = correlation_matrix(X, 2.5, kernel)
    assert np.abs(b.modes @ b.modes.T - R).max() < 1e-10
    assert b.energy_fraction == pytest.approx(1.0, abs=1e-12)
    assert np.allclose(b.node_std, 1.0, atol=1e-10)


def test_energy_grows_with_terms_and_smooth_fields_need_few():
    X = grid_coords()
    e = [kl_basis(X, 3.0, k).energy_fraction for k in (1, 3, 6, 12)]
    assert all(a < b for a, b in zip(e, e[1:], strict=False))
    assert e[-1] > 0.95          # squared-exponential, l = 3 node spacings: 12 terms keep > 95 %
    assert kl_basis(X, 0.5, 12).energy_fraction < 0.6  # a rough (short-l) field does not


def test_truncated_field_keeps_exact_beta_marginal_at_every_node():
    X = grid_coords()
    b = kl_basis(X, 3.0, 4)
    xi = np.random.default_rng(1).standard_normal((2000, 4))
    h = kl_heights(b, xi, ROUGH)

    def cdf(x):
        return special.betainc(35.79, 15.39, np.clip(x / 360.0, 0, 1))

    for node in (0, 17, 39):
        assert stats.kstest(h[:, node], cdf).pvalue > 1e-3
    assert h.min() >= 0 and h.max() <= 360


def test_field_correlation_follows_kernel():
    X = grid_coords()
    b = kl_basis(X, 3.0, X.shape[0])
    g = kl_gaussian_field(b, np.random.default_rng(2).standard_normal((4000, b.n_terms)))
    for i, j in ((0, 1), (0, 6), (0, 39)):
        d = np.linalg.norm(X[i] - X[j])
        # sample correlation of 4000 draws: standard error <= 1/sqrt(4000) = 0.016; 4 sigma
        assert np.corrcoef(g[:, i], g[:, j])[0, 1] == pytest.approx(np.exp(-0.5 * (d / 3.0) ** 2), abs=0.064)


def test_iid_heights_seeded_and_gaps():
    a, b = iid_heights(500, ROUGH, seed=4), iid_heights(500, ROUGH, seed=np.random.default_rng(4))
    assert a.tobytes() == b.tobytes()
    assert stats.kstest(a, lambda x: special.betainc(35.79, 15.39, np.clip(x / 360.0, 0, 1))).pvalue > 1e-3
    g = initial_gaps(a)
    assert g.min() == 0.0 and np.allclose(g + a.min(), a)


def test_spec_with_kl_roughness_adds_standard_normal_latents():
    text = """
[study]
name = "r"
seed = 0
n = 8
[design]
method = "lhs"
[oracle]
name = "python"
function = "study_doubles:slow"
[parameters.mu]
dist = "uniform"
low = 0.1
high = 0.4
[roughness]
model = "kl"
corr_length = 5.0
n_terms = 3
marginal = {dist = "beta", alpha = 35.79, beta = 15.39, scale = 360.0}
unit = "um"
"""
    s = parse_spec(text)
    assert s.parameter_names == ("mu", "rough_1", "rough_2", "rough_3")
    assert s.parameters["rough_2"].to_dict() == {"dist": "normal", "mean": 0.0, "std": 1.0}
    assert s.roughness.marginal == ROUGH
    assert s.parameter_groups() == {"mu": ["mu"], "roughness": ["rough_1", "rough_2", "rough_3"]}
    assert np.array_equal(latent_values({"rough_1": 1.0, "rough_2": 2.0, "rough_3": 3.0, "mu": 0}, 3), [1, 2, 3])
    from uqbrake.study.spec import SpecError

    with pytest.raises(SpecError, match="roughness.n_terms: expected an integer in"):
        parse_spec(text.replace("n_terms = 3", "n_terms = 0"))
    with pytest.raises(SpecError, match="roughness.corr_length: expected a correlation length > 0"):
        parse_spec(text.replace("corr_length = 5.0", "corr_length = -1.0"))
