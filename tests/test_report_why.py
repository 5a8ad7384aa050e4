"""The report's why-section: the surrogate that validates is chosen per family and law, the
instability indicator's Sobol indices come from it, and what moving each input does is stated.

Three python-oracle stores (60 LHS realisations each) with known answers:

* ``declared``: a damped Hoffmann model, growth rate smooth in (mu, k22): the PCE passes (Q2 > 0.9);
* ``sign``: one DOF whose growth rate has its sign from mu (onset mu = 0.25) and its size from the
  realisation's seed: PCE and GP fail (Q2 < 0.5), the classifier passes, and the declared inputs
  explain nearly all of whether it is unstable, mu alone; P[unstable] is 0 with mu in its lower
  third ([0.1, 0.2]) and 1 in its upper ([0.3, 0.4]);
* ``noise``: Hoffmann with friction and stiffness from the seed: the classifier's probability still
  validates (held-out P in the direct-MC interval) but the inputs explain almost nothing.
"""

import json

import numpy as np
import pytest

from report_doubles import SPEC

from uqbrake.cli import main


LAWS = ("declared", "sign", "noise")


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    root = tmp_path_factory.mktemp("why")
    out = {}
    for name, fn in zip(LAWS, ("declared", "sign_declared", "seed_driven"), strict=True):
        spec = root / f"{name}.toml"
        spec.write_text(SPEC.format(name=name, fn=fn))
        assert main(["run", str(spec), "--out", str(root / name), "--n", "60", "--no-progress"]) == 0
        out[name] = str(root / name)
    return root, out


def _report(root, stores, law, *args, name="rep"):
    out = root / f"{name}_{law}"
    assert main(["report", stores[law], "--laws", law, "--out", str(out), "--squeal-lines", "none",
                 "--max-surrogates", "1", *args]) == 0
    return out, json.loads((out / "report.json").read_text())


@pytest.fixture(scope="module")
def auto(stores):
    """One report per store (different models do not share families); ``{law: (folder, report)}``."""
    return {law: _report(*stores, law) for law in LAWS}


def _why(auto, law):
    (why,) = auto[law][1]["why"]
    return why


def test_auto_keeps_the_first_surrogate_whose_check_passes(auto):
    declared = _why(auto, "declared")["surrogates"]["declared"]
    assert declared["kind"] == "pce"
    assert [c["kind"] for c in declared["checks"]] == ["pce"]
    assert declared["checks"][0]["q2"] > 0.9
    sign = _why(auto, "sign")["surrogates"]["sign"]
    assert [c["kind"] for c in sign["checks"]] == ["pce", "gp", "classified"]
    assert [c["passes"] for c in sign["checks"]] == [False, False, True]
    assert all(c["q2"] < 0.5 for c in sign["checks"][:2])
    assert sign["kind"] == "classified"
    hold = sign["checks"][2]
    lo, hi = hold["p_direct_ci"]
    assert lo <= hold["p_heldout"] <= hi
    assert hold["brier_skill"] > 0.5  # the inputs tell which realisations go unstable


def test_classifier_indicator_indices_name_mu_and_the_explained_share(auto):
    why = _why(auto, "sign")
    e = why["surrogates"]["sign"]["entry"]
    # a step in mu, all of it explained; the GP classifier's smooth p(x) rounds the step over its
    # length scale, so with 60 points it finds about three quarters
    assert e["explained_share"] > 0.6
    ind = why["indicator"]["sign"]
    st = dict(zip(ind["names"], ind["ST"], strict=True))
    assert st["mu"] > 0.55 and st["k22"] < 0.1
    assert ind["unexplained"] == pytest.approx(1 - e["explained_share"], abs=1e-12)
    eff = e["input_effects"]["mu"]
    assert eff["low"] < 0.1 and eff["high"] > 0.9
    assert eff["low_range"][1] == pytest.approx(0.2, abs=1e-9) and eff["high_range"][0] == pytest.approx(0.3)
    k22 = e["input_effects"]["k22"]
    assert abs(k22["low"] - k22["high"]) < 0.1  # k22 does not move the onset of this model
    # the seed-driven law: the classifier's probability validates, but the inputs explain little
    why_noise = _why(auto, "noise")
    noise = why_noise["surrogates"]["noise"]
    assert noise["kind"] == "classified"
    assert noise["entry"]["explained_share"] < 0.1
    assert "noise: no declared input has a total index of 0.02 or more on the indicator." in why_noise["sentences"]


def test_sentences_and_figures(auto):
    out, rep = auto["sign"]
    (why,) = rep["why"]
    text = " ".join(why["sentences"])
    assert "sign: surrogate classified (pce: Q² (LOO) = " in text
    assert "sign: what to change: mu (total index" in text
    assert "the declared inputs explain" in text
    figs = rep["figures"]
    for key in ("growth_rates", "surrogate_check", f"indicator:{why['family']}:sign"):
        assert key in figs
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    for t in (md, html):
        assert "Why each family squeals and what to change" in t
        assert "Component codes" in t


def test_a_requested_kind_that_fails_is_shown_failing(stores):
    _, rep = _report(*stores, "sign", "--surrogate", "pce", "--no-vtu", name="rep_pce")
    (why,) = rep["why"]
    sign = why["surrogates"]["sign"]
    assert sign["requested"] == "pce" and sign["kind"] is None
    assert [c["kind"] for c in sign["checks"]] == ["pce"] and not sign["checks"][0]["passes"]
    assert "sign" not in why["indicator"]  # no indicator bars from a surrogate that failed its check
    assert any("sign: no surrogate passes its check" in t for t in why["sentences"])


def test_classifier_holdout_is_seeded_and_splits_every_realisation(stores):
    from uqbrake.analysis.study import analyze_stores
    from uqbrake.analysis.surrogate_choice import classifier_holdout

    _, paths = stores
    a = analyze_stores([paths["sign"]], ["sign"], rotor_mn=False)
    st = a.studies[0]
    rows = a.tracking.family_rows()
    fam = int(rows["family"].mode()[0])
    h1 = classifier_holdout(st, rows, a.specs["sign"], fam, folds=4, seed=3)
    h2 = classifier_holdout(st, rows, a.specs["sign"], fam, folds=4, seed=3)
    assert h1 == h2
    assert h1["p_direct"] == pytest.approx(np.mean(st.params[:, 0] > 0.25), abs=1e-12)
    with pytest.raises(ValueError, match=r"folds must lie in \[2, 60\]"):
        classifier_holdout(st, rows, a.specs["sign"], fam, folds=1)


def test_report_sensitivities_on_hoffmann(tmp_path):
    """``--sensitivities`` on a Hoffmann store: d sigma / d mu of the family's median unstable
    realisation equals the CEA's central difference, and the friction change that stabilises it,
    checked by the oracle, holds."""
    from pathlib import Path

    from oracle.cea import solve_dense
    from oracle.lumped import hoffmann_qep

    spec = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"
    store = tmp_path / "h"
    assert main(["run", str(spec), "--out", str(store), "--n", "40", "--no-progress"]) == 0
    out = tmp_path / "rep"
    assert main(["report", str(store), "--out", str(out), "--squeal-lines", "none", "--max-surrogates", "1",
                 "--sensitivities", "--no-vtu"]) == 0
    rep = json.loads((out / "report.json").read_text())
    (why,) = rep["why"]
    ((law, sv),) = why["sensitivities"].items()
    p = _params_of(store, sv["realisation"])
    h = 1e-8  # sigma ~ sqrt(mu - mu_crit) near the onset: a small step keeps the curvature out

    def sigma(mu):
        lam = solve_dense(*hoffmann_qep(mu, **{k: v for k, v in p.items() if k != "mu"})).eigenvalues
        return lam[np.argmin(np.abs(lam - complex(sv["sigma"], 2 * np.pi * sv["freq_hz"])))].real

    fd = (sigma(p["mu"] + h) - sigma(p["mu"] - h)) / (2 * h)
    assert sv["dsigma"]["mu"] == pytest.approx(fd, rel=1e-4)
    assert sv["ranked"][0] in sv["dsigma"]
    assert "mu" in sv["ranked"] and len(sv["changes"]) == 3  # the three smallest relative changes
    rel = [abs(c["relative"]) for c in sv["changes"]]
    assert rel == sorted(rel) and rel[-1] <= 0.5
    for c in sv["changes"]:  # each first-order change, checked by the oracle, stabilises the mode
        assert c["name"] in sv["ranked"]
        assert c["delta"] == pytest.approx(-sv["sigma"] / sv["dsigma"][c["name"]], rel=1e-9)
        assert c["checked_sigma"] <= 0.5 * sv["sigma"]
    assert any("growth-rate sensitivities at realisation" in t for t in why["sentences"])


def _params_of(store, rid):
    from uqbrake.analysis.occurrence import read_study

    st = read_study(store, rid.split(":")[0])
    rec = dict(zip(st.ids, st.records, strict=True))[rid]
    return {k: float(v) for k, v in rec.params.items()}


def test_report_onsets_on_hoffmann_equal_the_closed_form(tmp_path):
    """``--onsets 3``: the critical friction of the Hoffmann family in three of its unstable
    realisations, against the undamped closed form ((k11 - k22)^2 + 4 k12 k21) / (4 k21 k3)."""
    from pathlib import Path

    spec = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"
    store = tmp_path / "h"
    assert main(["run", str(spec), "--out", str(store), "--n", "30", "--no-progress"]) == 0
    out = tmp_path / "rep"
    assert main(["report", str(store), "--out", str(out), "--squeal-lines", "none", "--max-surrogates", "1",
                 "--onsets", "3", "--onset-param", "mu", "--no-vtu"]) == 0
    rep = json.loads((out / "report.json").read_text())
    (why,) = rep["why"]
    ((law, ons),) = why["onsets"].items()
    assert ons["param"] == "mu" and len(ons["realisations"]) == 3
    for r in ons["realisations"]:
        p = _params_of(store, r["realisation"])
        closed = ((p["k11"] - p["k22"]) ** 2 + 4 * p["k12"] * p["k21"]) / (4 * p["k21"] * p["k3"])
        assert r["critical"] == pytest.approx(closed, abs=2e-3)
        assert r["value"] > r["critical"]
    assert any(t.startswith(f"{law}: family ") and "unstable from mu = " in t for t in why["sentences"])


def test_bad_why_options_are_one_line_errors(stores, capsys):
    _, paths = stores
    for args, expect in ((["--onsets", "-1"], "--onsets -1: expected an integer >= 0"),
                         (["--onsets", "1", "--onset-param", "nope"], "onset parameter 'nope' is not an uncertain "
                                                                       "parameter of sign; its parameters: mu, k22"),
                         (["--surrogate", "spline"], "invalid choice: 'spline'")):
        capsys.readouterr()
        try:
            rc = main(["report", paths["sign"], "--out", str(paths["sign"]) + "_bad", *args])
        except SystemExit as exc:  # argument errors leave through the parser
            rc = exc.code
        assert rc == 2
        err = capsys.readouterr().err.strip()
        assert expect in err and len(err.splitlines()) == 1, err
