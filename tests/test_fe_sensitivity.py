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

from oracle.fe import evaluate
from oracle.fe.realisation import static_reduced_qep
from uqbrake.analysis.growth_sensitivity import fe_reduced_assembly, growth_rate_sensitivities, stabilising_changes
from uqbrake.oracles.fe import FEBrakeOracle, fe_model

PARAMS = {"mu_c": 0.7, "E_x": 10e9, "E_z": 3.5e9, "G_xz": 3.0e9}


@pytest.fixture(scope="module")
def small_toml(tmp_path_factory):
    """The default brake with the small mesh of tests/fe_helpers.py as its coarse level, as a file
    (the FE oracle reads its model from a path)."""
    from fe_helpers import write_small_brake

    return write_small_brake(tmp_path_factory.mktemp("small_brake"))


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


# --- design parameters: scales no study samples ------------------------------------------------
def test_design_parts_add_up_to_the_models_matrices(case):
    """The parts the design scales multiply are the whole of ``K_fixed`` and ``M``: every spring
    family, the rotor and the backplates; the rotor, the pads and the two lumped bodies."""
    from oracle.fe.design import DESIGN_PARAMETERS, design_matrices

    model = case[0]
    parts = design_matrices(model)
    assert set(parts) == set(DESIGN_PARAMETERS) - {"modal_damping"}
    K = sum((k for _, k in parts.values() if k is not None), model.springs["hub"])
    M = sum(m for m, _ in parts.values() if m is not None)
    assert abs(K - model.K_fixed).max() <= 1e-12 * abs(model.K_fixed).max()
    assert abs(M - model.M).max() <= 1e-12 * abs(model.M).max()
    with pytest.raises(ValueError, match=r"unknown design parameter\(s\) \['rotor_colour'\]"):
        design_matrices(model, ["rotor_colour"])


def _design_sensitivities(case, names):
    """``(eigenvalues, index of the most unstable, assemble of design scales, its sensitivities)``."""
    model, rough, res, red = case
    lam = red.eigenvalues
    k = int(np.argmax(lam.real))

    def assemble(p):
        r = static_reduced_qep(model, PARAMS, rough, align_to=red.Z, design=p)
        return r.M, r.C, r.K

    return lam, k, assemble, growth_rate_sensitivities(assemble, {n: 1.0 for n in names}, lam[[k]], names,
                                                       rel_step=1e-5)


def test_design_derivatives_equal_differences_of_the_reduced_qep(case):
    """Eigenvector derivatives of design scales (mass ones make the reduced mass non-identity)
    against central differences of the reduced QEP's own eigenvalues."""
    from oracle.cea.dense import dense_eigenpairs

    lam, k, assemble, sens = _design_sensitivities(case, ["pad_mass", "rotor_stiffness", "modal_damping"])
    for name in sens.dlam:
        h = 1e-4
        ev = [_nearest(dense_eigenpairs(*assemble({name: 1.0 + s * h}))[0], lam[k]) for s in (1, -1)]
        assert sens.dlam[name][0] == pytest.approx((ev[0] - ev[1]) / (2 * h), rel=1e-5), name


@pytest.mark.slow
def test_design_derivatives_equal_differences_of_rebuilt_models(case, small_toml):
    """d lambda / d s of a design scale on the reduced QEP (the static basis of the nominal brake,
    the realisation's preload held) against central differences of models rebuilt from the scaled
    spec (their own static bases, the preload re-solved): a spring family that only the dynamic
    model has, a stiffness that also carries the preload, a lumped mass. Measured agreement on
    this case: 0.8 % (shim), 0.1 % (backplate), 1e-5 (calliper)."""
    from oracle.fe import build_model
    from oracle.fe.design import design_spec
    from oracle.fe.spec import load_spec

    model, rough, res, red = case
    names = ["shim_stiffness", "backplate_stiffness", "calliper_mass"]
    lam, k, _, sens = _design_sensitivities(case, names)
    spec = load_spec(str(small_toml), level="coarse")
    h = 1e-3
    for name in names:
        ev = [_nearest(evaluate(build_model(design_spec(spec, {name: 1.0 + s * h})), PARAMS, rough,
                                basis="static")[0].eigenvalues, lam[k]) for s in (1, -1)]
        fd = (ev[0] - ev[1]) / (2 * h)
        assert sens.dlam[name][0] == pytest.approx(fd, rel=2e-2, abs=1e-3), name
    # all scales at 1: the oracle's QEP; a non-positive scale is refused
    same = static_reduced_qep(model, PARAMS, rough, design={n: 1.0 for n in names})
    np.testing.assert_allclose(same.eigenvalues, red.eigenvalues, rtol=1e-12)
    with pytest.raises(ValueError, match="design scales must be positive"):
        static_reduced_qep(model, PARAMS, rough, design={"calliper_mass": 0.0})


def test_design_spec_scales_the_spec_quantities(small_toml):
    from oracle.fe.design import SPEC_KEYS, design_spec
    from oracle.fe.spec import load_spec

    spec = load_spec(str(small_toml), level="coarse")
    out = design_spec(spec, {"shim_stiffness": 0.5, "modal_damping": 2.0})
    for key in SPEC_KEYS["shim_stiffness"]:
        assert out[key] == pytest.approx(0.5 * spec[key])
    np.testing.assert_allclose(out.table("damping.table_ratio"), 2.0 * spec.table("damping.table_ratio"))
    assert out["calliper.mass"] == spec["calliper.mass"]
    with pytest.raises(ValueError, match="design scales must be positive"):
        design_spec(spec, {"pad_mass": -1.0})


def test_family_sensitivities_rank_the_design_of_an_fe_study(small_toml, tmp_path):
    """On a four-realisation FE study (small mesh): the study's inputs and the design scales are
    ranked apart; every design derivative is the reduced QEP's, and each stabilising design change
    is checked on the reduced model, saying so."""
    from uqbrake.analysis.family_sensitivity import family_sensitivities
    from uqbrake.analysis.study import analyze_stores
    from uqbrake.cli import main

    spec = tmp_path / "fe.toml"
    spec.write_text(f"""
[study]
name = "fe_small"
seed = 3
n = 4
[design]
method = "lhs"
[oracle]
name = "fe_brake"
model = "{small_toml.as_posix()}"
level = "coarse"
basis = "static"
[parameters.mu_c]
dist = "uniform"
low = 0.65
high = 0.75
[fixed]
E_x = {{ value = 10.0, unit = "GPa" }}
E_z = {{ value = 3.5, unit = "GPa" }}
G_xz = {{ value = 3.0, unit = "GPa" }}
[roughness]
model = "iid"
[roughness.marginal]
dist = "beta"
alpha = 35.79
beta = 15.39
loc = 0.0
scale = 360.0
unit = "um"
[band]
fmin_hz = 500.0
fmax_hz = 10000.0
""")
    store = tmp_path / "store"
    assert main(["run", str(spec), "--out", str(store), "--workers", "1", "--no-progress"]) == 0
    a = analyze_stores([store], ["coulomb"])
    fams = [int(f["family"]) for f in a.summary["families"] if f["p_unstable"]["coulomb"] > 0]
    assert fams
    design = ["rotor_stiffness", "shim_stiffness", "calliper_mass", "modal_damping"]
    out, notes = family_sensitivities(a, fams[:1], design=design, max_changes=2)
    ((law, sv),) = out[fams[0]].items()
    assert set(sv["ranked"]) == {"mu_c", "E_x", "E_z", "G_xz"}  # the sampled input and the fixed ones
    assert set(sv["design_ranked"]) == set(design)
    pp = [abs(sv["per_percent"][n]) for n in sv["design_ranked"]]
    assert pp == sorted(pp, reverse=True) and pp[0] > 0
    changes = [c for c in sv["changes"] if c["design"]]
    assert len(changes) <= 2 and all(c["name"] in design for c in changes)
    for c in changes:
        assert c["value"] == 1.0 and abs(c["relative"]) <= 0.5
        assert "the reduced model (static basis, preload held) there gives sigma" in c["text"]
        assert c["checked_sigma"] < sv["sigma"]  # the step goes the right way
