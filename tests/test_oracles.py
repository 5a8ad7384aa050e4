"""Oracles built from specs: the same numbers as calling the oracle package directly; the TU
Berlin matrix sums; path and expression errors; safe expressions."""

from pathlib import Path

import numpy as np
import pytest

from uqbrake.inputs.expressions import evaluate_expression, parse_expression
from uqbrake.oracles import build_oracle
from uqbrake.study.spec import SpecError, load_spec, parse_spec

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "uqbrake" / "data" / "studies"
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
    assert ("oracle.dir: expected an existing folder (tried [" in str(info.value)
            and "'no/such/folder'" in str(info.value))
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


MATRIX_STUDY = """
[study]
name = "two-dof"
seed = 0
n = 2
[design]
method = "mc"
[oracle]
name = "matrices"
dir = "."
method = "dense"
M = [{ file = "M.mtx" }]
K = [{ file = "K.mtx", scale = "SCALE" }]
[parameters.W]
dist = "uniform"
low = 1.0
high = 2.0
"""


def test_matrix_scales_take_pi_and_the_functions(tmp_path):
    from oracle.matrix_io import write_matrix

    write_matrix(tmp_path / "M.mtx", np.eye(2))
    write_matrix(tmp_path / "K.mtx", np.diag([1.0, 4.0]))
    # the README's (2*pi)**2, now with the spec's input W: K = (2 pi W)^2 diag(1, 4), omega = 2 pi W, 4 pi W
    spec = parse_spec(MATRIX_STUDY.replace("SCALE", "(2*pi*W)**2"), source="m.toml", base_dir=tmp_path)
    res = build_oracle(spec)({"W": 1.5})
    np.testing.assert_allclose(np.sort(res.eigenvalues.imag[res.eigenvalues.imag > 0]),
                               [2 * np.pi * 1.5, 4 * np.pi * 1.5], rtol=1e-12)
    M, _, K = build_oracle(spec).assemble({"W": 1.5})
    assert K[0, 0] == (2 * np.pi * 1.5) ** 2
    for scale in ("sqrt(W)*e", "exp(log(W))", "sin(W)**2 + cos(W)**2"):
        build_oracle(parse_spec(MATRIX_STUDY.replace("SCALE", scale), source="m.toml", base_dir=tmp_path))({"W": 1.2})
    for scale, words in (("tau*W", ["oracle.K[0].scale", "unknown ['tau']"]),
                         ("W.real", ["oracle.K[0].scale", "Attribute", "allowed"]),
                         ("tan(W)", ["oracle.K[0].scale", "Call", "sqrt, exp, log, sin, cos"]),
                         ("W[0]", ["Subscript"]), ("(lambda: W)()", ["Call"])):
        with pytest.raises(SpecError) as info:
            parse_spec(MATRIX_STUDY.replace("SCALE", scale), source="m.toml", base_dir=tmp_path)
        for w in words:
            assert w in str(info.value), (w, str(info.value))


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
        build_oracle(parse_spec(base.replace('[friction]\nlaw = "coulomb"\n', "").replace("k_q", "k_x"),
                                source="g.toml"))


class _Pairs:
    def __init__(self, n):
        self.n = n
        self.radius = np.linspace(0.1, 0.15, n)
        self.theta = np.tile(np.linspace(-0.3, 0.3, n // 2), 2)
        self.pad = np.repeat([0, 1], n // 2)


def test_fe_brake_adapter_converts_units_and_draws_roughness(monkeypatch):
    pytest.importorskip("oracle.fe.realisation")
    import oracle.fe.realisation as real
    from oracle.cea import solve_dense
    from oracle.lumped import hoffmann_qep

    from uqbrake.oracles import fe as fe_oracle

    calls = []

    def fake_evaluate(model, params, roughness, *, method, fmin, fmax, seed, basis):
        # records what the adapter passes; returns a real (Hoffmann) CEA so the result type is genuine
        calls.append((dict(params), None if roughness is None else np.array(roughness), seed))
        assert basis == "realisation"  # the spec default
        return solve_dense(*hoffmann_qep(0.3)), {"dominant": ["R", "IP"], "timings": {"contact": 0.1}}

    monkeypatch.setattr(real, "evaluate", fake_evaluate)
    spec = load_spec(STUDIES / "paper_coulomb.toml")
    oracle = build_oracle(spec).with_warm_cache(None)  # a fake model has nothing to warm up
    fake_model = type("M", (), {"pairs": _Pairs(40)})()
    monkeypatch.setattr(fe_oracle, "fe_model", lambda path, level=None, warm_dir=None: fake_model)
    params = {"mu_c": 0.4, "E_x": 10.66, "E_z": 2.99, "G_xz": 2.48, "pressure": 1.0, "speed": 10.0}
    res = oracle(params, seed=np.random.SeedSequence(1, spawn_key=(3,)))
    si, heights, seed = calls[-1]
    assert si["E_x"] == pytest.approx(10.66e9) and si["G_xz"] == pytest.approx(2.48e9)
    assert si["pressure"] == pytest.approx(1e6) and si["speed"] == pytest.approx(10 / 3.6) and si["mu_c"] == 0.4
    assert heights.shape == (40,) and 0 <= heights.min() and heights.max() <= 360e-6  # um -> m
    assert res.diagnostics["dominant"] == ["R", "IP"] and res.diagnostics["t_fe_contact"] == 0.1
    oracle(params, seed=np.random.SeedSequence(1, spawn_key=(3,)))
    assert calls[-1][1].tobytes() == heights.tobytes() and calls[-1][2] == seed  # same seed, same bits
    oracle(params, seed=np.random.SeedSequence(1, spawn_key=(4,)))
    assert not np.allclose(calls[-1][1], heights)  # i.i.d. heights come from the realisation's seed

    # KL field: heights are a function of the rough_* latents alone
    text = (STUDIES / "paper_coulomb.toml").read_text().replace(
        'model = "iid"', 'model = "kl"\ncorr_length = 0.02\nn_terms = 4')
    kl = parse_spec(text, source="kl.toml", base_dir=STUDIES)
    assert kl.parameter_names[-4:] == ("rough_1", "rough_2", "rough_3", "rough_4")
    ko = build_oracle(kl).with_warm_cache(None)
    lat = {"rough_1": 0.5, "rough_2": -1.0, "rough_3": 0.2, "rough_4": 1.5}
    ko({**params, **lat}, seed=np.random.SeedSequence(1, spawn_key=(3,)))
    h1 = calls[-1][1]
    ko({**params, **lat}, seed=np.random.SeedSequence(9, spawn_key=(7,)))
    assert calls[-1][1].tobytes() == h1.tobytes() and "rough_1" not in calls[-1][0]
    ko({**params, **lat, "rough_1": -0.5}, seed=None)
    assert not np.allclose(calls[-1][1], h1)
    with pytest.raises(SpecError, match="roughness.n_terms: expected an even number"):
        build_oracle(parse_spec(text.replace("n_terms = 4", "n_terms = 3"), source="kl.toml",
                                base_dir=STUDIES))


@pytest.mark.slow
def test_fe_brake_one_coarse_realisation():
    # one real FE realisation through the adapter (about 80 s here on the coarse mesh)
    pytest.importorskip("oracle.fe.realisation")
    text = (STUDIES / "paper_coulomb.toml").read_text().replace(
        'model = "../../../oracle/fe/default_brake.toml"',
        'model = "../../../oracle/fe/default_brake.toml"\nlevel = "coarse"')
    spec = parse_spec(text, source="c.toml", base_dir=STUDIES)
    res = build_oracle(spec)(spec.medians(), seed=np.random.SeedSequence(140, spawn_key=(0,)))
    assert res.n_modes > 0 and res.frequency_hz.min() >= 500.0 and res.frequency_hz.max() <= 10000.0
    assert len(res.diagnostics["dominant"]) == res.n_modes


# --- the registry and the caches --------------------------------------------------------------
def test_one_registry_entry_per_kind_used_by_the_spec():
    from uqbrake.oracles import ORACLE_NAMES, ORACLES
    from uqbrake.study import spec as spec_module

    assert ORACLE_NAMES == ("hoffmann", "oscillator_grid", "matrices", "fe_brake", "python", "fe_brake_rom", "external")
    assert spec_module.ORACLE_NAMES is ORACLE_NAMES
    text = """
[study]
name = "k"
seed = 0
n = 2
[design]
method = "mc"
[oracle]
name = "NAME"
bogus = 1
[parameters.mu]
dist = "uniform"
low = 0.1
high = 0.2
"""
    for name, kind in ORACLES.items():
        with pytest.raises(SpecError) as info:  # the unknown key is refused before the kind's own checks
            parse_spec(text.replace("NAME", name), source="k.toml")
        assert f"oracle.bogus: unknown key (value 1); expected one of {sorted(['name', *kind.keys])}" in str(info.value)
    with pytest.raises(SpecError, match=r"oracle.name: expected one of \['hoffmann', 'oscillator_grid', 'matrices'"):
        parse_spec(text.replace("NAME", "nope"), source="k.toml")
    with pytest.raises(TypeError):
        ORACLES["mine"] = None  # the registry is read-only


def test_lru_cache_is_bounded():
    from uqbrake.oracles.base import LRUCache

    c = LRUCache(2)
    c["a"], c["b"] = 1, 2
    assert c.get("a") == 1  # "a" is now the most recently used
    c["c"] = 3
    assert "b" not in c and c.get("a") == 1 and c.get("c") == 3 and len(c) == 2
    assert c.values() == [1, 3]
    c.clear()
    assert len(c) == 0 and c.get("a", "none") == "none"
    with pytest.raises(ValueError, match="maxsize must be an int >= 1, got 0"):
        LRUCache(0)


def test_matrix_files_are_read_once_per_process(tmp_path, monkeypatch):
    import oracle.matrix_io as mio
    from oracle.matrix_io import write_matrix

    from uqbrake.oracles.matrices import MATRIX_CACHE_SIZE, load_matrix

    reads = []
    real = mio.read_matrix
    monkeypatch.setattr(mio, "read_matrix", lambda p: reads.append(p) or real(p))
    paths = [str(write_matrix(tmp_path / f"A{k}.npz", np.eye(2) * (k + 1))) for k in range(MATRIX_CACHE_SIZE + 1)]
    assert load_matrix(paths[0]) is load_matrix(paths[0]) and reads == [paths[0]]
    for p in paths[1:]:
        load_matrix(p)
    load_matrix(paths[0])  # pushed out by the others: read again
    assert reads.count(paths[0]) == 2 and len(reads) == MATRIX_CACHE_SIZE + 2


def test_one_fe_model_cache_keyed_by_path_content_and_level(monkeypatch):
    import oracle.fe.service as service
    from oracle.fe.spec import default_spec_path
    from oracle.fe.spec import load_spec as load_brake_spec

    from uqbrake.oracles import fe_model

    built = []
    monkeypatch.setattr(service, "build_model", lambda s: built.append(s.level) or object())
    service.clear_model_cache()
    try:
        path = str(default_spec_path())
        m = fe_model(path, "coarse")
        # the study oracles and the model service (uqbrake cea --model) share the cache
        assert service.load_model(load_brake_spec(path, level="coarse")) is m and built == ["coarse"]
        assert fe_model(path, "default") is not m and built == ["coarse", "default"]
        # the key covers the content: a changed value is another model
        changed = load_brake_spec(path, level="coarse").replace(values={"rotor.outer_radius": 0.16})
        assert service.model_key(changed) != service.model_key(load_brake_spec(path, level="coarse"))
        assert service.load_model(changed) is not m
        assert service.MODEL_CACHE_SIZE == 2
        fe_model(path, "coarse")  # dropped (least recently used) when the third model came in
        assert built == ["coarse", "default", "coarse", "coarse"]
    finally:
        service.clear_model_cache()


def test_kl_bases_are_cached_by_the_points():
    from uqbrake.oracles.fe import KL_CACHE_SIZE, pad_kl_basis

    rng = np.random.default_rng(0)
    pts = rng.random((30, 2)) * 0.05
    b = pad_kl_basis(pts, 0.02, 4, "squared_exponential")
    assert pad_kl_basis(pts.copy(), 0.02, 4, "squared_exponential") is b  # same points, same basis
    assert pad_kl_basis(pts[::-1].copy(), 0.02, 4, "squared_exponential") is not b
    assert pad_kl_basis(pts, 0.03, 4, "squared_exponential") is not b
    assert KL_CACHE_SIZE >= 2
