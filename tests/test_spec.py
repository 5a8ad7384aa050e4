"""Study specs: the shipped examples load; every kind of bad spec is refused before anything runs,
with a message naming the key, the value found and what was expected."""

from pathlib import Path

import pytest

from uqbrake.study.spec import SpecError, load_spec, parse_spec

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "uqbrake" / "data" / "studies"

BASE = """
[study]
name = "t"
seed = 1
n = 10
[design]
method = "mc"
[oracle]
name = "hoffmann"
[fixed]
k11 = 1.0
[parameters.mu]
dist = "uniform"
low = 0.1
high = 0.4
"""


def spec(text=BASE, **kw):
    return parse_spec(text, source="s.toml", base_dir=ROOT / "experiments", **kw)


def test_base_and_examples_load():
    s = spec()
    assert s.parameter_names == ("mu",) and s.fixed == {"k11": 1.0} and s.n == 10
    h = load_spec(ROOT / "experiments" / "hoffmann_mc.toml")
    assert h.n == 2000 and h.seed == 1 and set(h.parameters) == {"mu", "k22"}
    assert h.fixed == {"m": 1.0, "k11": 1.0, "k12": 0.1, "k21": 0.1, "k3": 1.0, "c1": 0.0, "c2": 0.0}


def test_hash_ignores_comments_and_order_but_not_values():
    a = spec()
    b = spec("# comment\n" + BASE.replace("low = 0.1\nhigh = 0.4", "high = 0.4\nlow = 0.1"))
    c = spec(BASE.replace("high = 0.4", "high = 0.41"))
    assert a.hash == b.hash != c.hash


BAD = [
    # (replace this, with that, words the message must contain)
    ("seed = 1", "seed = 1\ncolour = 3", ["study.colour", "3", "unknown key", "'seed'"]),
    ("[fixed]", "[fixd]", ["fixd", "unknown key", "'fixed'"]),
    ('name = "t"\n', "", ["study.name", "missing", "non-empty string"]),
    ("seed = 1", 'seed = "one"', ["study.seed", "'one'", "integer >= 0"]),
    ("n = 10", "n = 0", ["study.n", "0", "integer >= 1"]),
    ("n = 10", "n = 2.5", ["study.n", "2.5", "integer"]),
    ('method = "mc"', 'method = "halton"', ["design.method", "'halton'", "one of"]),
    ('method = "mc"', 'method = "mc"\noptimization = "random-cd"', ["design.optimization", "only lhs"]),
    ('name = "hoffmann"', 'name = "fem"', ["oracle.name", "'fem'", "one of", "fe_brake"]),
    ("k11 = 1.0", 'k11 = "stiff"', ["fixed.k11", "'stiff'", "finite number"]),
    ("k11 = 1.0", "k11 = 1.0\nmu = 0.2", ["fixed.mu", "not also declared uncertain"]),
    ("high = 0.4", "high = 0.05", ["parameters.mu", "inverted", "0.1", "0.05"]),
    ("low = 0.1", 'low = "0.1"', ["parameters.mu.low", "'0.1'", "finite number"]),
    ("high = 0.4", "", ["parameters.mu.high", "missing", "needs ['low', 'high']"]),
    ('dist = "uniform"', 'dist = "uniformly"', ["parameters.mu.dist", "'uniformly'", "one of"]),
    ('dist = "uniform"\nlow = 0.1\nhigh = 0.4', 'dist = "normal"\nmean = 0.2\nstd = 0.0',
     ["parameters.mu", "std must be > 0", "0.0"]),
    ('dist = "uniform"\nlow = 0.1\nhigh = 0.4',
     'dist = "truncated_normal"\nmean = 0.2\nstd = 0.01\nlow = 5.0\nhigh = 6.0',
     ["parameters.mu", "holds probability", "5.0", "6.0"]),
    ('dist = "uniform"\nlow = 0.1\nhigh = 0.4',
     'dist = "truncated_cauchy"\nloc = 0.39\nscale = -0.03\nlow = 0.3\nhigh = 0.5',
     ["parameters.mu", "scale must be > 0", "-0.03"]),
    ('dist = "uniform"', 'dist = "uniform"\nsigma = 2', ["parameters.mu.sigma", "unknown key", "'high'"]),
    ("[parameters.mu]", "[parameters.k99]", ["parameters.k99", "Hoffmann model parameter"]),
    ("k11 = 1.0", "k1 = 1.0", ["fixed.k1", "'k1'", "Hoffmann model parameter name"]),
]


@pytest.mark.parametrize("old, new, words", BAD, ids=[b[1].split("\n")[-1][:30] for b in BAD])
def test_bad_spec_message(old, new, words):
    assert old in BASE
    with pytest.raises(SpecError) as info:
        spec(BASE.replace(old, new, 1))
    msg = str(info.value)
    assert msg.startswith("s.toml: ")
    for w in words:
        assert w in msg, (w, msg)


def test_not_toml():
    with pytest.raises(SpecError, match="not valid TOML"):
        spec("[study\nname=")


def test_grid_levels_must_match_parameters_and_n():
    g = BASE.replace('method = "mc"', 'method = "grid"\nlevels = [3]').replace("n = 10\n", "")
    assert spec(g).n == 3
    with pytest.raises(SpecError, match=r"study.n: expected prod\(design.levels\) = 3"):
        spec(g.replace("seed = 1", "seed = 1\nn = 4"))
    with pytest.raises(SpecError, match="design.levels: expected one level count per uncertain parameter"):
        spec(g.replace("levels = [3]", "levels = [3, 2]"))


def test_velocity_friction_law_needs_its_parameters():
    text = BASE.replace('name = "hoffmann"', 'name = "python"\nfunction = "study_doubles:slow"')
    text += '[friction]\nlaw = "velocity"\n'
    with pytest.raises(SpecError, match="parameters.mu_s: expected a fixed or uncertain 'mu_s'"):
        spec(text)


def test_inputs_file_and_literal_switch():
    text = BASE.replace('name = "hoffmann"', 'name = "python"\nfunction = "study_doubles:slow"')
    text += '[inputs]\nfile = "uqbrake/data/paper_inputs.toml"\nuse = ["mu_c", "E_x"]\n'
    s = spec(text)
    assert list(s.parameters) == ["mu_c", "E_x", "mu"] and s.parameters["mu_c"].loc == 0.39
    s2 = spec(text.replace('use = ', 'reading = "literal"\nuse = '))
    assert s2.parameters["mu_c"].loc == 3.9 and s2.hash != s.hash
    with pytest.raises(SpecError, match="inputs.use: expected a parameter of uqbrake/data/paper_inputs.toml"):
        spec(text.replace('"E_x"', '"E_y"'))
    with pytest.raises(SpecError, match="inputs.file: expected an existing file"):
        spec(text.replace("paper_inputs", "nope"))


def test_fe_brake_is_known_but_needs_a_model():
    text = BASE.replace('name = "hoffmann"', 'name = "fe_brake"')
    with pytest.raises(SpecError, match="oracle.model: expected the FE model spec"):
        spec(text)
    with pytest.raises(SpecError, match="oracle.model: expected an existing file"):
        spec(text.replace('name = "fe_brake"', 'name = "fe_brake"\nmodel = "brake.toml"'))
    s = spec(text.replace('name = "fe_brake"', 'name = "fe_brake"\nmodel = "../oracle/fe/default_brake.toml"'))
    assert s.oracle.options["model"] == "default_brake.toml" and len(s.oracle.options["model_sha256"]) == 64
    from uqbrake.oracles import FEBrakeOracle, OracleUnavailable, build_oracle

    try:
        import oracle.fe.realisation  # noqa: F401
    except ImportError:
        with pytest.raises(OracleUnavailable, match="not available"):
            build_oracle(s)
    else:
        o = build_oracle(s)
        assert isinstance(o, FEBrakeOracle) and o.model_path.endswith("oracle/fe/default_brake.toml")


def test_medians_for_deterministic_baselines():
    s = spec(BASE.replace('[parameters.mu]',
                          '[parameters.k22]\ndist = "uniform"\nlow = 1.1\nhigh = 1.3\n[parameters.mu]'))
    assert s.medians() == {"k11": 1.0, "k22": pytest.approx(1.2), "mu": pytest.approx(0.25)}


@pytest.mark.parametrize("path", [ROOT / "experiments" / "hoffmann_mc.toml", ROOT / "experiments" / "tub_speed.toml",
                                  STUDIES / "paper_coulomb.toml", STUDIES / "paper_velocity.toml"])
def test_every_example_study_loads(path):
    s = load_spec(path)
    assert s.name == path.stem


def test_paper_studies_follow_the_paper():
    from uqbrake.run.runner import design_table

    c = load_spec(STUDIES / "paper_coulomb.toml")
    v = load_spec(STUDIES / "paper_velocity.toml")
    assert (c.n, v.n, c.design.method, v.design.method) == (140, 180, "lhs", "lhs")
    assert c.friction_law == "coulomb" and set(c.parameters) == {"mu_c", "E_x", "E_z", "G_xz"}
    assert v.friction_law == "velocity" and set(v.parameters) == {"mu_s", "mu_k", "v_s", "E_x", "E_z", "G_xz"}
    assert c.units["pressure"] == "MPa" and c.fixed["pressure"] == 1.0 and c.units["E_x"] == "GPa"
    assert c.roughness.model == "iid" and c.roughness.marginal.scale == 360.0
    t = design_table(v, oracle=object())  # the design needs no oracle
    assert len(t) == 180 and (t["mu_s"] > t["mu_k"]).all()
