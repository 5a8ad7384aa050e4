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

import numpy as np
import pytest
from fe_helpers import small_spec

from oracle.fe import build_model, evaluate
from oracle.fe.realisation import static_reduced_qep
from uqbrake.analysis.growth_sensitivity import growth_rate_sensitivities, stabilising_changes

PARAMS = {"mu_c": 0.7, "E_x": 10e9, "E_z": 3.5e9, "G_xz": 3.0e9}


@pytest.fixture(scope="module")
def case():
    model = build_model(small_spec())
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
