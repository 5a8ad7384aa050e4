"""Marginals: samples against exact CDFs written out here (KS), truncated medians against
bisection on the analytic CDF, validation messages, the paper's inputs."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import special, stats

from uqbrake.inputs.design import unit_design
from uqbrake.inputs.distributions import (Beta, LogNormal, Normal, TruncatedCauchy, TruncatedNormal, Uniform,
                                   make_distribution)
from uqbrake.study.spec import load_parameter_file

PAPER = Path(__file__).resolve().parents[1] / "uqbrake" / "data" / "paper_inputs.toml"


# --- exact CDFs, independent of the code under test -------------------------------------------
def cauchy_cdf(x, x0, g):
    return 0.5 + math.atan((x - x0) / g) / math.pi


def normal_cdf(x, m, s):
    return 0.5 * (1.0 + math.erf((x - m) / (s * math.sqrt(2.0))))


def beta_cdf(x, a, b, loc=0.0, scale=1.0):
    z = min(max((x - loc) / scale, 0.0), 1.0)
    return float(special.betainc(a, b, z))


def lognormal_cdf(x, mean, cv):
    s2 = math.log(1 + cv * cv)
    return 0.0 if x <= 0 else normal_cdf(math.log(x), math.log(mean) - s2 / 2, math.sqrt(s2))


def truncate(cdf, lo, hi):
    Fa, Fb = cdf(lo), cdf(hi)
    return lambda x: min(max((cdf(x) - Fa) / (Fb - Fa), 0.0), 1.0)


def bisect_median(cdf, lo, hi, tol=1e-14):
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if cdf(mid) < 0.5:
            lo = mid
        else:
            hi = mid
        if hi - lo < tol * max(1.0, abs(mid)):
            break
    return 0.5 * (lo + hi)


CASES = [
    (Uniform(0.1, 0.4), lambda x: min(max((x - 0.1) / 0.3, 0.0), 1.0)),
    (Normal(2.0, 0.5), lambda x: normal_cdf(x, 2.0, 0.5)),
    (TruncatedNormal(0.0, 1.0, -0.5, 2.0), truncate(lambda x: normal_cdf(x, 0.0, 1.0), -0.5, 2.0)),
    (TruncatedNormal(0.0, 1.0, 3.0, 5.0), truncate(lambda x: normal_cdf(x, 0.0, 1.0), 3.0, 5.0)),  # upper tail
    (TruncatedCauchy(0.39, 0.034, 0.30, 0.55), truncate(lambda x: cauchy_cdf(x, 0.39, 0.034), 0.30, 0.55)),
    (TruncatedCauchy(3.9, 0.34, 0.30, 0.55), truncate(lambda x: cauchy_cdf(x, 3.9, 0.34), 0.30, 0.55)),
    (TruncatedCauchy(7.62, 0.45, 5.83, 8.51), truncate(lambda x: cauchy_cdf(x, 7.62, 0.45), 5.83, 8.51)),
    (Beta(362.26, 443.66, low=0.39, high=0.55), truncate(lambda x: beta_cdf(x, 362.26, 443.66), 0.39, 0.55)),
    (Beta(319.89, 517.23, low=0.33, high=0.39), truncate(lambda x: beta_cdf(x, 319.89, 517.23), 0.33, 0.39)),
    (Beta(35.79, 15.39, loc=0.0, scale=360.0), lambda x: beta_cdf(x, 35.79, 15.39, 0.0, 360.0)),
    (LogNormal(10.66, 0.2), lambda x: lognormal_cdf(x, 10.66, 0.2)),
    (LogNormal(2.48, 0.5), lambda x: lognormal_cdf(x, 2.48, 0.5)),
]


@pytest.mark.parametrize("dist, cdf", CASES, ids=lambda c: getattr(c, "kind", ""))
def test_ks_against_exact_cdf(dist, cdf):
    # 2000 inverse-CDF samples of seeded uniforms; a correct sampler gives a p-value that is
    # uniform on [0, 1], so p > 1e-3 fails a correct sampler with probability 1e-3 per case
    # (and the seed is fixed, so the outcome is deterministic).
    x = dist.ppf(unit_design("mc", 2000, 1, seed=7)[:, 0])
    p = stats.kstest(x, np.vectorize(cdf)).pvalue
    assert p > 1e-3
    # the test has power: the same sample shifted by a quarter of its standard deviation is rejected
    assert stats.kstest(x + 0.25 * np.std(x), np.vectorize(cdf)).pvalue < 1e-4


def test_truncated_cauchy_does_not_pile_on_bounds():
    # chaospy's Trunc(Cauchy) put more than half its samples on the upper bound; here the share
    # within 1e-9 of either bound must be (close to) zero
    x = TruncatedCauchy(3.9, 0.34, 0.30, 0.55).sample(5000, seed=3)
    assert np.mean(np.isclose(x, 0.55, atol=1e-9)) < 1e-3
    assert np.mean(np.isclose(x, 0.30, atol=1e-9)) < 1e-3
    assert x.min() >= 0.30 and x.max() <= 0.55


@pytest.mark.parametrize("dist, cdf, lo, hi", [
    (TruncatedCauchy(0.39, 0.034, 0.30, 0.55), truncate(lambda x: cauchy_cdf(x, 0.39, 0.034), 0.30, 0.55), 0.30, 0.55),
    (TruncatedCauchy(3.9, 0.34, 0.30, 0.55), truncate(lambda x: cauchy_cdf(x, 3.9, 0.34), 0.30, 0.55), 0.30, 0.55),
    (TruncatedCauchy(7.62, 0.45, 5.83, 8.51), truncate(lambda x: cauchy_cdf(x, 7.62, 0.45), 5.83, 8.51), 5.83, 8.51),
    (TruncatedNormal(1.0, 2.0, 2.0, 9.0), truncate(lambda x: normal_cdf(x, 1.0, 2.0), 2.0, 9.0), 2.0, 9.0),
    (Beta(362.26, 443.66, low=0.39, high=0.55), truncate(lambda x: beta_cdf(x, 362.26, 443.66), 0.39, 0.55),
     0.39, 0.55),
    (Beta(319.89, 517.23, low=0.33, high=0.39), truncate(lambda x: beta_cdf(x, 319.89, 517.23), 0.33, 0.39),
     0.33, 0.39),
])
def test_truncated_median_against_bisection(dist, cdf, lo, hi):
    expected = bisect_median(cdf, lo, hi)
    assert dist.median() == pytest.approx(expected, rel=1e-10, abs=1e-12)


def test_truncated_cauchy_median_closed_form():
    # F(m) = (F(a) + F(b)) / 2 for the parent: m = x0 + g tan(pi ((F(a) + F(b)) / 2 - 1/2))
    x0, g, a, b = 0.39, 0.034, 0.30, 0.55
    m = x0 + g * math.tan(math.pi * ((cauchy_cdf(a, x0, g) + cauchy_cdf(b, x0, g)) / 2 - 0.5))
    assert TruncatedCauchy(x0, g, a, b).median() == pytest.approx(m, rel=1e-12)


def test_lognormal_has_declared_mean_and_cv():
    d = LogNormal(2.99, 0.2)
    f = d._frozen()
    assert f.mean() == pytest.approx(2.99, rel=1e-12)
    assert f.std() / f.mean() == pytest.approx(0.2, rel=1e-12)


@pytest.mark.parametrize("kind, params, words", [
    ("uniform", dict(low=1.0, high=0.5), ["inverted", "1.0", "0.5"]),
    ("normal", dict(mean=0.0, std=0.0), ["std", "> 0", "0.0"]),
    ("normal", dict(mean=0.0, std=-1.0), ["std", "> 0", "-1.0"]),
    ("truncated_cauchy", dict(loc=0.0, scale=-1.0, low=0.0, high=1.0), ["scale", "> 0"]),
    ("truncated_normal", dict(mean=0.0, std=1.0, low=40.0, high=50.0), ["probability", "40.0", "50.0"]),
    ("beta", dict(alpha=2.0, beta=3.0, low=0.5, high=1.5), ["inside", "1.5"]),
    ("beta", dict(alpha=0.0, beta=3.0), ["alpha", "> 0"]),
    ("lognormal", dict(mean=-2.0, cv=0.2), ["mean", "> 0", "-2.0"]),
    ("gamma", dict(a=1.0), ["unknown distribution", "gamma"]),
    ("uniform", dict(low=0.0), ["missing", "high"]),
    ("uniform", dict(low=0.0, high=1.0, mode=0.3), ["unknown parameter", "mode"]),
])
def test_validation_messages(kind, params, words):
    with pytest.raises(ValueError) as info:
        make_distribution(kind, **params)
    for w in words:
        assert w in str(info.value)


def test_ppf_refuses_probabilities_outside_unit_interval():
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        Uniform(0, 1).ppf([0.5, 1.5])


@pytest.mark.parametrize("reading", ["ours", "literal"])
def test_paper_inputs_velocity_law_mu_s_above_mu_k(reading):
    _, m, units, rough = load_parameter_file(PAPER, reading)
    U = unit_design("lhs", 500, 2, seed=11)
    mu_s, mu_k = m["mu_s"].ppf(U[:, 0]), m["mu_k"].ppf(U[:, 1])
    assert np.all(mu_s > mu_k)
    assert units["E_x"] == "GPa" and rough.support == (0.0, 360.0)


def test_paper_inputs_our_reading():
    reading, m, _, rough = load_parameter_file(PAPER)
    assert reading == "ours"
    # Cauchy location 0.39 (factor-10 slip) lies inside [0.30, 0.55]; the literal 3.9 does not
    assert m["mu_c"].loc == 0.39 and 0.30 < m["mu_c"].median() < 0.55
    # swapped Beta pairs: untruncated means a / (a + b) fall inside each coefficient's own range
    for name in ("mu_s", "mu_k"):
        d = m[name]
        mean01 = d.alpha / (d.alpha + d.beta)
        assert d.low < mean01 < d.high, name
    _, lit, _, _ = load_parameter_file(PAPER, "literal")
    for name in ("mu_s", "mu_k"):
        d = lit[name]
        assert not d.low < d.alpha / (d.alpha + d.beta) < d.high, name
    # lognormal moduli: means as printed, coefficient of variation 0.2 / 0.2 / 0.5
    assert [(m[k].mean, m[k].cv) for k in ("E_x", "E_z", "G_xz")] == [(10.66, 0.2), (2.99, 0.2), (2.48, 0.5)]
    assert rough.alpha == 35.79 and rough.beta == 15.39
