"""Growth-rate sensitivities of assembled models and the stabilising changes they suggest."""

import numpy as np
import pytest
import scipy.sparse as sp

from oracle.cea.dense import dense_eigenpairs
from oracle.lumped.hoffmann import hoffmann_onset, hoffmann_qep
from uqbrake.analysis.growth_sensitivity import growth_rate_sensitivities, matrix_derivatives, stabilising_changes
from uqbrake.oracles.lumped import HoffmannOracle

P = {"mu": 0.5, "m": 1.0, "k11": 1.0, "k12": 0.1, "k21": 0.1, "k22": 1.2, "k3": 1.0, "c1": 0.02, "c2": 0.02}


def _assemble(p):
    q = dict(p)
    return hoffmann_qep(q.pop("mu"), **q)


def _unstable(p):
    lam, _ = dense_eigenpairs(*_assemble(p))
    lam = lam[lam.imag > 0]
    return lam[np.argsort(-lam.real)][:1]


def test_matrix_derivatives_of_hoffmann_are_the_closed_form_entries():
    d = matrix_derivatives(_assemble, P, ["mu", "k22", "c2"])
    np.testing.assert_allclose(d["mu"][2], [[0.0, -1.0], [0.0, 0.0]], atol=1e-9)
    np.testing.assert_allclose(d["k22"][2], [[0.0, 0.0], [0.0, 1.0]], atol=1e-9)
    np.testing.assert_allclose(d["c2"][1], [[0.0, 0.0], [0.0, 1.0]], atol=1e-9)
    np.testing.assert_allclose(d["mu"][0], 0.0, atol=1e-12)
    with pytest.raises(KeyError, match="'nu' is not among"):
        matrix_derivatives(_assemble, P, ["nu"])


def test_growth_rate_sensitivities_match_eigenvalue_differences():
    lam = _unstable(P)
    names = ["mu", "k11", "k22", "c1", "c2", "m"]
    s = growth_rate_sensitivities(_assemble, P, lam, names)
    h = 1e-6
    for name in names:
        fd = (_unstable({**P, name: P[name] + h}) - _unstable({**P, name: P[name] - h})) / (2 * h)
        np.testing.assert_allclose(s.dlam[name], fd, rtol=1e-5, atol=1e-9, err_msg=name)


def test_the_friction_change_that_stabilises_hoffmann_points_at_its_onset():
    lam = _unstable(P)
    oracle = HoffmannOracle()
    s = growth_rate_sensitivities(_assemble, P, lam, ["mu", "c1", "k22"])
    changes = stabilising_changes(s, P, oracle=oracle)
    mu = next(c for c in changes if c.name == "mu")
    assert mu.delta < 0  # less friction stabilises
    # sigma grows like sqrt(mu - mu*) here, so the linear step overshoots the onset (it goes below it)
    assert P["mu"] + mu.delta < P["mu"] and abs(P["mu"] + mu.delta - hoffmann_onset(c1=0.02, c2=0.02)) < 0.3
    assert mu.checked_sigma is not None and mu.checked_sigma < mu.sigma
    assert "change mu by about" in mu.text("-")
    assert [abs(c.relative) for c in changes] == sorted(abs(c.relative) for c in changes)


def test_sparse_assemblies_give_the_dense_result():
    def sparse(p):
        return tuple(sp.csr_matrix(A) for A in _assemble(p))

    lam = _unstable(P)
    a = growth_rate_sensitivities(_assemble, P, lam, ["mu"])
    b = growth_rate_sensitivities(sparse, P, lam, ["mu"])
    np.testing.assert_allclose(b.dlam["mu"], a.dlam["mu"], rtol=1e-8)


def test_tu_berlin_growth_rate_sensitivities_match_cea_differences():
    """The TU Berlin brake's unstable mode: d lambda / d f (friction scale) and / d W (disc speed) from
    left and right eigenvectors against central differences of full-space CEAs."""
    from uqbrake.oracles.registry import build_oracle
    from uqbrake.resources import data_path
    from uqbrake.study.spec import load_spec

    spec = load_spec(data_path("studies/demo_tub.toml"))
    oracle = build_oracle(spec)
    p = {**spec.medians(), "f": 1.2}
    res = oracle(p)
    unstable = res.eigenvalues[res.eigenvalues.real > 1.0]
    assert unstable.size >= 1
    s = growth_rate_sensitivities(oracle.assemble, p, unstable, ["f", "W"])
    for name, h in (("f", 1e-4), ("W", 1e-3)):
        up = oracle({**p, name: p[name] + h}).eigenvalues
        dn = oracle({**p, name: p[name] - h}).eigenvalues
        for k, lk in enumerate(unstable):
            fd = (up[np.argmin(abs(up - lk))] - dn[np.argmin(abs(dn - lk))]) / (2 * h)
            np.testing.assert_allclose(s.dlam[name][k], fd, rtol=1e-5, err_msg=f"{name}, mode {k}")  # ~1e-8 seen
    assert np.all(s.dsigma("f") > 0)  # more friction coupling, faster growth
