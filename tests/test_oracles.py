"""Oracles built from specs: the same numbers as calling the oracle package directly; the TU
Berlin matrix sums; path and expression errors; safe expressions."""

from pathlib import Path

import numpy as np
import pytest

from uqbrake.expressions import evaluate_expression, parse_expression
from uqbrake.oracles import build_oracle
from uqbrake.spec import SpecError, load_spec, parse_spec

ROOT = Path(__file__).resolve().parents[1]
TUB = ROOT / "experiments" / "tub_speed.toml"
TUB_DIR = ROOT / "data" / "tub-brake-4669dof"
needs_tub = pytest.mark.skipif(not TUB_DIR.is_dir(), reason=f"{TUB_DIR} not present")


def test_hoffmann_oracle_equals_direct_dense_cea():
    from oracle.cea import solve_dense
    from oracle.lumped import hoffmann_qep

    spec = load_spec(ROOT / "experiments" / "hoffmann_mc.toml")
    params = {**spec.fixed, "mu": 0.3, "k22": 1.15}
    got = build_oracle(spec)(params)
    ref = solve_dense(*hoffmann_qep(0.3, **{k: v for k, v in params.items() if k != "mu"}))
    assert got.eigenvalues.tobytes() == ref.eigenvalues.tobytes()
    # undamped, mu = 0.3 > mu_c = ((1 - 1.15)^2 + 0.04) / 0.4 = 0.15625: one growing mode
    assert got.unstable.sum() == 1


def test_oscillator_grid_oracle_equals_direct_call():
    from oracle.cea import solve_dense
    from oracle.friction import CoulombFriction
    from oracle.lumped import OscillatorGrid, oscillator_grid_qep

    text = """
[study]
name = "grid"
seed = 0
n = 4
[design]
method = "mc"
[oracle]
name = "oscillator_grid"
[friction]
law = "coulomb"
[fixed]
n_rows = 2
n_cols = 2
[parameters.mu_c]
dist = "uniform"
low = 0.2
high = 0.6
"""
    spec = parse_spec(text)
    got = build_oracle(spec)({"n_rows": 2.0, "n_cols": 2.0, "mu_c": 0.45})
    ref = solve_dense(*oscillator_grid_qep(CoulombFriction(0.45), OscillatorGrid(n_rows=2, n_cols=2)))
    assert got.eigenvalues.tobytes() == ref.eigenvalues.tobytes() and got.n_modes == 8


@needs_tub
def test_tub_matrices_are_the_readme_sums():
    from oracle.matrix_io import read_matrix

    spec = load_spec(TUB)
    assert spec.oracle.options["method"] == "full" and spec.band == (0.0, 3000.0)
    oracle = build_oracle(spec)
    W, f = 3 * np.pi, 0.9
    M, C, K = oracle.assemble({"Wref": 1.0, "W": W, "f": f})
    r = lambda name: read_matrix(TUB_DIR / f"{name}.mat")  # noqa: E731
    C_ref = r("BDLL00") + r("BDIWLL00") * (1.0 / W) + r("BYLL00") * W
    K_ref = r("BKLL00") + r("BKQLL00") * f + r("BWLL00") * W**2
    assert M.shape == (4669, 4669)
    assert abs(M - r("BMLL00")).max() == 0
    assert abs(C - C_ref).max() <= 1e-12 * abs(C_ref).max()
    assert abs(K - K_ref).max() <= 1e-12 * abs(K_ref).max()


@needs_tub
def test_matrix_spec_errors(tmp_path):
    text = TUB.read_text()
    bad = tmp_path / "t.toml"
    bad.write_text(text.replace('dir = "../data/tub-brake-4669dof"', 'dir = "no/such/folder"'))
    with pytest.raises(SpecError) as info:
        load_spec(bad)
    assert "oracle.dir: expected an existing folder (tried [" in str(info.value) and "'no/such/folder'" in str(info.value)
    for old, new, words in [
        ('scale = "f"', 'scale = "g"', ["oracle.K[1].scale", "'g'", "unknown ['g']"]),
        ('scale = "f"', 'scale = "__import__(1)"', ["oracle.K[1].scale", "Call"]),
        ('scale = "f"', 'scale = "1"', ["parameters", "['f']", "every declared parameter"]),
        ('file = "BKQLL00.mat"', 'file = "BKQ.mat"', ["oracle.K[1].file", "'BKQ.mat'", "existing matrix file"]),
        ('method = "full"', 'method = "qz"', ["oracle.method", "'qz'"]),
    ]:
        bad.write_text(text.replace('dir = "../data/tub-brake-4669dof"', f'dir = "{TUB_DIR}"').replace(old, new))
        with pytest.raises(SpecError) as info:
            load_spec(bad)
        for w in words:
            assert w in str(info.value), (w, str(info.value))


def test_expressions():
    tree = parse_expression("(W / Wref)**2 - sqrt(4) + -1")
    assert evaluate_expression(tree, {"W": 3.0, "Wref": 1.5}) == 4.0 - 2.0 - 1.0
    for text in ("W.real", "open('x')", "[1, 2]", "W if W else 1", "'a'"):
        with pytest.raises(ValueError, match="allowed|not valid"):
            parse_expression(text)


@pytest.mark.slow
@needs_tub
def test_tub_one_realisation_full_space(tmp_path):
    # one realisation of the tub_speed study at the nominal point (about 15 s here)
    spec = load_spec(TUB)
    res = build_oracle(spec)({"Wref": 1.0, "W": 2 * np.pi, "f": 1.0}, seed=np.random.SeedSequence(0))
    assert res.n_modes > 0 and res.residuals.max() < 1e-10
    assert res.mode_shapes.shape == (len(range(0, 4669, 20)), res.n_modes)


def test_oscillator_grid_refuses_unknown_parameters_and_missing_law():
    base = """
[study]
name = "grid"
seed = 0
n = 4
[design]
method = "mc"
[oracle]
name = "oscillator_grid"
[friction]
law = "coulomb"
[parameters.mu_c]
dist = "uniform"
low = 0.2
high = 0.6
[fixed]
k_q = 1.0
"""
    with pytest.raises(SpecError, match=r"got unknown \['k_q'\]"):
        build_oracle(parse_spec(base, source="g.toml"))
    with pytest.raises(SpecError, match="g.toml: friction.law: expected 'coulomb' or 'velocity'"):
        build_oracle(parse_spec(base.replace('[friction]\nlaw = "coulomb"\n', "").replace("k_q", "k_x"), source="g.toml"))
