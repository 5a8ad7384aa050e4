"""Growth-rate sensitivities of the FE brake from left and right eigenvectors of its reduced QEP.

The ``basis = "static"`` CEA solves a QEP on the span of each realisation's Ritz modes below the
cut-off (its modal damping lives there). :func:`oracle.fe.realisation.static_reduced_qep` writes that
QEP as dense matrices in the basis of the span closest to a reference realisation's (Procrustes),
so that differences of nearby parameters' matrices are the QEP's derivatives. Checked here on the
small mesh (tests/fe_helpers.py) with the modal damping table: the reduced QEP's eigenvalues equal
the oracle's, and the eigenvector derivatives equal central differences of the oracle's own
eigenvalues for friction and lining moduli (the span moves with the moduli: in the reference
realisation's coordinates frozen, without the alignment, the E_z derivative of the growth rate
came out with the wrong sign on this case).
"""

import re
from pathlib import Path

import numpy as np
import pytest

from oracle.fe import evaluate
from oracle.fe.realisation import static_reduced_qep
from uqbrake.analysis.growth_sensitivity import fe_reduced_assembly, growth_rate_sensitivities, stabilising_changes
from uqbrake.oracles.fe import FEBrakeOracle, fe_model

PARAMS = {"mu_c": 0.7, "E_x": 10e9, "E_z": 3.5e9, "G_xz": 3.0e9}


@pytest.fixture(scope="module")
def small_toml(tmp_path_factory):
    """The default brake with the small mesh of tests/fe_helpers.py as its coarse level, as a file
    (the FE oracle reads its model from a path)."""
    src = (Path(__file__).resolve().parents[1] / "oracle" / "fe" / "default_brake.toml").read_text()
    small = '[mesh.coarse]\nn_theta = 12\nh_radial = "60 mm"\nh_axial = "40 mm"\n\n'  # fe_helpers.SMALL_MESH
    text, k = re.subn(r'\[mesh\.coarse\][^\[]*', small, src, count=1)
    assert k == 1
    path = tmp_path_factory.mktemp("small_brake") / "brake.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def case(small_toml):
    model = fe_model(str(small_toml), "coarse")
    rough = np.random.default_rng(0).beta(35.79, 15.39, size=model.pairs.n) * 360e-6
    res, _ = evaluate(model, PARAMS, rough, basis="static")
    red = static_reduced_qep(model, PARAMS, rough)
    return model, rough, res, red


def _nearest(lam, target):
    lam = np.asarray(lam)
    return lam[int(np.argmin(np.abs(lam - target)))]


def test_the_reduced_qep_has_the_oracles_eigenvalues(case):
    model, rough, res, red = case
    a, b = np.sort_complex(res.eigenvalues), np.sort_complex(red.eigenvalues)
    assert a.size == b.size > 10
    np.testing.assert_allclose(b, a, rtol=1e-9)
    # written in the basis of the span closest to itself: the same matrices
    again = static_reduced_qep(model, PARAMS, rough, align_to=red.Z)
    np.testing.assert_allclose(again.K, red.K, rtol=0, atol=1e-9 * np.abs(red.K).max())
    with pytest.raises(ValueError, match=r"align_to must have shape \(\d+, \d+\)"):
        static_reduced_qep(model, PARAMS, rough, align_to=red.Z[:, :-1])


def test_growth_rate_derivatives_equal_differences_of_the_oracle(case):
    model, rough, res, red = case
    lam = red.eigenvalues
    k = int(np.argmax(lam.real))
    assert lam[k].real > 0  # an unstable mode to explain

    def assemble(p):
        r = static_reduced_qep(model, p, rough, align_to=red.Z)
        return r.M, r.C, r.K

    names = ["mu_c", "E_z", "G_xz"]
    sens = growth_rate_sensitivities(assemble, PARAMS, lam[[k]], names, rel_step=1e-5)
    for name in names:
        h = 1e-4 * abs(PARAMS[name])
        up = evaluate(model, {**PARAMS, name: PARAMS[name] + h}, rough, basis="static")[0].eigenvalues
        dn = evaluate(model, {**PARAMS, name: PARAMS[name] - h}, rough, basis="static")[0].eigenvalues
        fd = (_nearest(up, lam[k]) - _nearest(dn, lam[k])) / (2 * h)
        assert sens.dlam[name][0] == pytest.approx(fd, rel=1e-5), name
    # a friction change that stabilises the mode, checked by the oracle: the linear step holds
    (ch,) = [c for c in stabilising_changes(sens, PARAMS, ["mu_c"]) if c.mode == 0]
    assert ch.delta < 0  # less friction
    after = evaluate(model, {**PARAMS, "mu_c": PARAMS["mu_c"] + ch.delta}, rough, basis="static")[0].eigenvalues
    assert _nearest(after, lam[k]).real < 0.5 * lam[k].real


def test_the_fe_oracles_assembly_for_sensitivities(case, small_toml):
    """:func:`fe_reduced_assembly` of the study oracle: its eigenvalues are the oracle's, its
    friction derivative the oracle's central difference; another basis is refused in one line."""
    model = case[0]
    oracle = FEBrakeOracle(str(small_toml), level="coarse", basis="static", band=(500.0, 10000.0))
    res = oracle(PARAMS, seed=1)
    assemble, lam = fe_reduced_assembly(oracle, PARAMS, seed=1)
    np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(res.eigenvalues), rtol=1e-9)
    k = int(np.argmax(lam.real))
    sens = growth_rate_sensitivities(assemble, PARAMS, lam[[k]], ["mu_c"], rel_step=1e-5)
    h = 1e-4
    up = oracle({**PARAMS, "mu_c": PARAMS["mu_c"] + h}, seed=1).eigenvalues
    dn = oracle({**PARAMS, "mu_c": PARAMS["mu_c"] - h}, seed=1).eigenvalues
    fd = (_nearest(up, lam[k]) - _nearest(dn, lam[k])) / (2 * h)
    assert sens.dlam["mu_c"][0] == pytest.approx(fd, rel=1e-5)
    assert fe_model(str(small_toml), "coarse") is model  # one model, one static basis for the file
    with pytest.raises(ValueError, match="FE sensitivities need the oracle's basis = 'static'"):
        fe_reduced_assembly(FEBrakeOracle(str(small_toml), level="coarse", basis="nominal"), PARAMS)
