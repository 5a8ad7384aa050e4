"""``uqbrake fit --surrogate gp|classified`` and ``analyze --surrogate gp`` on Hoffmann stores
(``experiments/hoffmann_mc.toml`` inputs: mu ~ U(0.1, 0.4), k22 ~ U(1.1, 1.3)), against the
probability of instability from the closed-form onset."""

import json
from pathlib import Path

import numpy as np
import pytest

from oracle.lumped import hoffmann_onset, hoffmann_onset_undamped
from uqbrake.cli import main

SPEC = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"
MU_LOW, MU_HIGH, K22_LOW, K22_HIGH = 0.1, 0.4, 1.1, 1.3
DAMPING = 0.08  # c1 = c2 [N s/m]: stable side sigma = -c/2, zero crossing away from the coupling kink


def exact_probability(c: float = 0.0) -> float:
    """P[mu > mu*(k22)] for the spec's uniform inputs, by Gauss-Legendre over k22 (the onset is a
    quadratic in k22, so 16 nodes are exact to round-off)."""
    x, w = np.polynomial.legendre.leggauss(16)
    k = 0.5 * (K22_HIGH - K22_LOW) * x + 0.5 * (K22_HIGH + K22_LOW)
    onset = np.array([hoffmann_onset(k22=kk, c1=c, c2=c) if c > 0 else hoffmann_onset_undamped(k22=kk) for kk in k])
    frac = (MU_HIGH - np.clip(onset, MU_LOW, MU_HIGH)) / (MU_HIGH - MU_LOW)
    return float(np.sum(w * frac) / 2.0)


def _spec(tmp, *, c: float, name: str) -> Path:
    text = SPEC.read_text().replace('method = "mc"', 'method = "lhs"')
    text = text.replace("c1 = 0.0", f"c1 = {c}").replace("c2 = 0.0", f"c2 = {c}")
    path = tmp / f"{name}.toml"
    path.write_text(text)
    return path


def _store(tmp_path_factory, c, name, n=100):
    tmp = tmp_path_factory.mktemp(name)
    out = tmp / "store"
    assert main(["run", str(_spec(tmp, c=c, name=name)), "--out", str(out), "--n", str(n), "--no-progress"]) == 0
    return out


@pytest.fixture(scope="module")
def damped(tmp_path_factory):
    return _store(tmp_path_factory, DAMPING, "damped")


@pytest.fixture(scope="module")
def gp_fit(damped, tmp_path_factory):
    out = tmp_path_factory.mktemp("gp") / "fit.json"
    assert main(["fit", str(damped), "--surrogate", "gp", "--json", str(out)]) == 0
    return json.loads(out.read_text())


def test_exact_probability_matches_the_closed_form_by_hand():
    # undamped: E[mu_c] = 2.5 E[(k22 - 1)^2] + 0.1 with (k22 - 1) ~ U(0.1, 0.3)
    e_mu = 2.5 * (0.3**3 - 0.1**3) / (3 * 0.2) + 0.1
    assert exact_probability() == pytest.approx((0.4 - e_mu) / 0.3, rel=1e-12)
    # equal damping shifts the onset by c^2 (k11 + k22) / (2 m k21 k3) = 5 c^2 (1 + k22)
    assert exact_probability(DAMPING) == pytest.approx((0.4 - e_mu - 5 * DAMPING**2 * 2.2) / 0.3, rel=1e-12)


def test_gp_probability_agrees_with_the_closed_form(gp_fit):
    unstable = [e for e in gp_fit["families"] if e["p_unstable"] > 0]
    assert len(unstable) == 1
    e = unstable[0]
    assert e["kind"] == "gp" and e["q2_method"] == "loo" and e["n_train"] == 100
    assert e["q2_loo"] > 0.95
    lo, hi = e["p_ci_surrogate"]
    slo, shi = e["p_ci_sampling"]
    assert lo <= slo <= e["p_unstable_surrogate"] <= shi <= hi  # posterior draws widen the sampling interval
    assert hi - lo > shi - slo
    assert lo <= exact_probability(DAMPING) <= hi


def test_gp_sobol_by_salib(gp_fit):
    e = next(e for e in gp_fit["families"] if e["p_unstable"] > 0)
    sob = e["sobol"]
    assert sob["method"] == "salib"
    assert set(sob["S1"]) == set(sob["ST"]) == set(sob["S1_conf"]) == {"mu", "k22"}
    for name in ("mu", "k22"):
        assert sob["S1"][name] <= sob["ST"][name] + sob["ST_conf"][name] + sob["S1_conf"][name]
        assert 0 < sob["S1_conf"][name] < 0.2
    assert sob["ST"]["mu"] > sob["ST"]["k22"]  # mu spans more of the growth rate than k22 does
    assert sob["groups"] == {}  # no roughness latents in this study


def test_analyze_surrogate_gp_merges_the_fit(damped, gp_fit, tmp_path):
    out = tmp_path / "analysis.json"
    assert main(["analyze", str(damped), "--json", str(out), "--squeal-lines", "none", "--no-mn",
                 "--surrogate", "gp"]) == 0
    summary = json.loads(out.read_text())
    assert summary["surrogate"] == "gp"
    law = summary["laws"][0]
    by_family = {e["family"]: e for e in gp_fit["families"]}
    merged = [f for f in summary["families"] if f["family"] in by_family]
    assert merged
    for fam in merged:  # same seed, same numbers
        e = by_family[fam["family"]]
        assert fam["p_unstable_surrogate"][law] == e["p_unstable_surrogate"]
        assert fam["p_ci_surrogate"][law] == e["p_ci_surrogate"]
        assert fam["sobol"][law] == e["sobol"]
    # the instability indicator's indices next to the growth rate's, with bootstrap half-widths
    dominant = next(f for f in merged if f["p_unstable"][law] > 0)
    ind = dominant["sobol"][law]["indicator"]
    assert ind["of"].startswith("1[GP mean > 0]")
    assert set(ind["S1"]) == set(ind["ST"]) == set(ind["S1_conf"]) == {"mu", "k22"}
    assert ind["S1"]["mu"] > ind["S1"]["k22"] > 0  # friction dominates the onset


def test_classified_probability_agrees_with_the_undamped_closed_form(tmp_path_factory):
    # undamped: the stable side is sigma = 0 up to round-off, where a plain regression's sign is
    # noise; the classifier of the CEA flag is the remedy
    store = _store(tmp_path_factory, 0.0, "undamped")
    out = store.parent / "classified.json"
    assert main(["fit", str(store), "--surrogate", "classified", "--json", str(out)]) == 0
    e = next(e for e in json.loads(out.read_text())["families"] if e["p_unstable"] > 0)
    assert e["kind"] == "classified"
    lo, hi = e["p_ci_surrogate"]
    assert lo <= exact_probability() <= hi
    # a plain GP of sigma is ~0.2 too high on this study (experiments/results/validation_hoffmann:
    # its sign on the sigma = 0 side is round-off)
    assert e["p_unstable_surrogate"] == pytest.approx(exact_probability(), abs=0.03)
