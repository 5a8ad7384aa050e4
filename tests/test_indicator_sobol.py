"""Sobol indices of the instability indicator from the GP kinds (``sobol.indicator`` of
:func:`uqbrake.analysis.family_fit.fit_family_entry`), against the closed-form onset of Hoffmann's model
(``experiments/hoffmann_mc.toml`` inputs, 100 LHS runs), by quadrature on a 4000 x 4000 grid."""

from pathlib import Path

import numpy as np
import pytest

from oracle.lumped import hoffmann_onset
from uqbrake.cli import main

SPEC = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"
DAMPING = 0.08  # c1 = c2 [N s/m]: the stable side sigma = -c/2, so the sign of a GP mean is meaningful


def exact_indicator_indices(c: float, n: int = 4000):
    """P, S1 and ST of 1[mu > mu*(k22; c)] for mu ~ U(0.1, 0.4), k22 ~ U(1.1, 1.3), midpoint grid.

    Two inputs: S1_mu = Var(E[I | mu]) / Var(I), ST_mu = 1 - S1_k22 (and alike); the grid error
    is O(1/n) at the onset curve, ~1e-4 here."""
    k = 1.1 + 0.2 * (np.arange(n) + 0.5) / n
    mu = 0.1 + 0.3 * (np.arange(n) + 0.5) / n
    onset = np.array([hoffmann_onset(k22=kk, c1=c, c2=c) for kk in k])
    ind = mu[:, None] > onset[None, :]
    p = ind.mean()
    v = p * (1 - p)
    s_mu, s_k = np.var(ind.mean(axis=1)) / v, np.var(ind.mean(axis=0)) / v
    return p, {"mu": s_mu, "k22": s_k}, {"mu": 1 - s_k, "k22": 1 - s_mu}


def _store(tmp_path_factory, c):
    from uqbrake.analysis.occurrence import read_study, track_studies

    tmp = tmp_path_factory.mktemp(f"hoffmann_c{c}")
    text = SPEC.read_text().replace('method = "mc"', 'method = "lhs"')
    (tmp / "s.toml").write_text(text.replace("c1 = 0.0", f"c1 = {c}").replace("c2 = 0.0", f"c2 = {c}"))
    assert main(["run", str(tmp / "s.toml"), "--out", str(tmp / "store"), "--n", "100", "--no-progress"]) == 0
    st = read_study(tmp / "store")
    return st, track_studies([st]).family_rows()


@pytest.fixture(scope="module")
def damped(tmp_path_factory):
    return _store(tmp_path_factory, DAMPING)


@pytest.fixture(scope="module")
def undamped(tmp_path_factory):
    return _store(tmp_path_factory, 0.0)


def _entry(store, kind):
    from uqbrake.analysis.family_fit import fit_family_entry
    from uqbrake.analysis.study import load_store_spec

    st, rows = store
    fam = int(rows.loc[rows["unstable"], "family"].iloc[0])
    return fit_family_entry(st, rows, load_store_spec(st.root), fam, kind, n_mc=2000, sobol_n_base=2**12)


def test_closed_form_quadrature_matches_the_undamped_onset():
    # undamped: mu* = 2.5 (k22 - 1)^2 + 0.1, P = (0.4 - E[mu*]) / 0.3 in closed form
    p, s1, st = exact_indicator_indices(0.0)
    assert p == pytest.approx((0.4 - (2.5 * (0.3**3 - 0.1**3) / 0.6 + 0.1)) / 0.3, abs=1e-4)
    assert s1["mu"] + s1["k22"] < 1 < st["mu"] + st["k22"]  # an interaction: the onset curve
    assert s1["mu"] > 0.5 > s1["k22"] > 0.1


def test_gp_indicator_indices_agree_with_the_closed_form(damped):
    e = _entry(damped, "gp")
    ind = e["sobol"]["indicator"]
    assert ind["of"].startswith("1[GP mean > 0]")
    _, s1, st = exact_indicator_indices(DAMPING)
    # measured |error| <= 0.008 (4096 base points: SALib half-widths ~0.03); 0.04 leaves room
    # for the estimator's spread, not for a wrong onset
    for name in ("mu", "k22"):
        assert ind["S1"][name] == pytest.approx(s1[name], abs=0.04), name
        assert ind["ST"][name] == pytest.approx(st[name], abs=0.04), name
        assert 0 < ind["S1_conf"][name] < 0.06 and 0 < ind["ST_conf"][name] < 0.06
    # next to the growth rate's own indices, which differ: sigma varies on both sides of the onset
    assert set(e["sobol"]["S1"]) == {"mu", "k22"}
    assert abs(e["sobol"]["S1"]["k22"] - ind["S1"]["k22"]) > 0.05


def test_classified_indicator_indices_are_those_of_its_probability(undamped):
    e = _entry(undamped, "classified")
    ind = e["sobol"]["indicator"]
    assert ind["of"].startswith("p(x) = P[unstable | x]")
    _, s1, st = exact_indicator_indices(0.0)
    # p(x) is the classifier's smoothed indicator: blurred across the onset over its length scale
    # it has less interaction (measured S1_mu 0.613 against 0.518, ST_k22 0.387 against 0.482;
    # the sharp 1[p > 1/2] gives 0.538 and 0.452); 0.12 bounds that blur
    for name in ("mu", "k22"):
        assert ind["S1"][name] == pytest.approx(s1[name], abs=0.12), name
        assert ind["ST"][name] == pytest.approx(st[name], abs=0.12), name
    assert ind["S1"]["mu"] > 0.5 > ind["S1"]["k22"] > 0.1  # friction dominates, stiffness matters


def test_pce_indicator_indices_on_the_damped_model_not_the_undamped(damped, undamped):
    _, s1, st = exact_indicator_indices(DAMPING)
    ind = _entry(damped, "pce")["sobol"]["indicator"]
    assert ind["of"].startswith("1[PCE > 0]")
    for name in ("mu", "k22"):  # measured |error| <= 0.008
        assert ind["S1"][name] == pytest.approx(s1[name], abs=0.04), name
        assert ind["ST"][name] == pytest.approx(st[name], abs=0.04), name
    # undamped, sigma = 0 on the stable side: the PCE's sign there is ringing and so are its
    # indicator indices (measured S1_mu 0.30 against 0.52): what the classified kind is for
    _, s1u, _ = exact_indicator_indices(0.0)
    assert abs(_entry(undamped, "pce")["sobol"]["indicator"]["S1"]["mu"] - s1u["mu"]) > 0.1
