"""Active learning of P[unstable]: the criteria, the loop on analytic limit states, the pair
invariant on Hoffmann's model, and ``uqbrake learn`` into a store."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from uqbrake.learn.criteria import (StopRule, learned_probability, learning_function, misclassification, next_batch,
                                    stop_reason)
from uqbrake.learn.loop import active_learning, maximin_subset
from uqbrake.learn.margins import realisation_margins

ROOT = Path(__file__).resolve().parents[1]


def test_learning_function_and_misclassification():
    u = learning_function([1.0, -2.0, 0.5], [0.5, 1.0, 0.0])
    np.testing.assert_allclose(u, [2.0, 2.0, np.inf])
    np.testing.assert_allclose(misclassification([0.0], [1.0]), [0.5])
    assert misclassification([3.0], [1.0])[0] == pytest.approx(1.3498980316301e-3, rel=1e-10)


def test_next_batch_takes_least_u_apart_and_skips_runs():
    P = np.array([[0.0, 0.0], [0.01, 0.0], [1.0, 1.0], [0.5, 0.5]])
    u = np.array([0.1, 0.2, 0.3, 5.0])
    np.testing.assert_array_equal(next_batch(u, P, 2, min_distance=0.1), [0, 2])   # 1 is too close to 0
    np.testing.assert_array_equal(next_batch(u, P, 2, exclude=[0], min_distance=0.1), [1, 2])
    np.testing.assert_array_equal(next_batch(u, P, 4, min_distance=0.1), [0, 2, 3, 1])  # filled up
    with pytest.raises(ValueError, match="one value per population point"):
        next_batch(u[:3], P, 1)


def test_learned_probability_brackets_and_wilson_interval():
    m = np.array([1.0, 0.5, -0.5, -1.0])
    s = np.array([0.1, 1.0, 1.0, 0.1])
    e = learned_probability(m, s)
    assert (e.p, e.surrogate_low, e.surrogate_high) == (0.5, 0.25, 0.75)
    # Wilson at n = 4, p = 1/2: centre 1/2, half-width z sqrt(1/16 + z^2/64) / (1 + z^2/4)
    z = 1.96
    h = z * np.sqrt(1 / 16 + z * z / 64) / (1 + z * z / 4)
    assert e.sampling_low == pytest.approx(0.5 - h) and e.sampling_high == pytest.approx(0.5 + h)
    assert e.low <= e.surrogate_low and e.high >= e.surrogate_high


def test_no_stop_on_accuracy_before_both_signs_are_seen():
    e = learned_probability(-np.ones(100), np.full(100, 1e-6))   # P = 0, perfectly sure
    rule = StopRule(budget=20, target=0.01)
    assert stop_reason(rule, 8, e, 10.0, seen_both=False, calm_rounds=5) is None
    assert stop_reason(rule, 8, e, 10.0, seen_both=True, calm_rounds=1).startswith("converged")
    assert stop_reason(rule, 20, e, 0.0, seen_both=False, calm_rounds=0).startswith("budget")


def _linear_case(n=4000, seed=3):
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, 2))
    g = X[:, 0] + 0.5 * X[:, 1] - 0.8            # unstable where g > 0
    return X, g


def test_active_learning_finds_the_population_probability_with_few_runs():
    X, g = _linear_case()
    p_pop = np.mean(g > 0)
    calls = []

    def evaluate(idx):
        calls.append(len(idx))
        return g[idx]

    res = active_learning(evaluate, X, n_initial=6, rule=StopRule(budget=40, target=0.002),
                          rng=np.random.default_rng(0), batch=2)
    assert res.stop.startswith("converged"), res.stop
    assert res.n_runs < 40 and sum(calls) == res.n_runs and len(set(res.runs.tolist())) == res.n_runs
    assert abs(res.estimate.p - p_pop) <= 0.003
    assert res.estimate.surrogate_low <= p_pop <= res.estimate.surrogate_high
    assert all(len(r.chosen) == 2 for r in res.rounds[1:])
    # seeded: the same runs again
    res2 = active_learning(lambda i: g[i], X, n_initial=6, rule=StopRule(budget=40, target=0.002),
                           rng=np.random.default_rng(0), batch=2)
    np.testing.assert_array_equal(res2.runs, res.runs)


def test_a_start_with_no_unstable_point_does_not_stop_at_zero():
    X, g = _linear_case()
    g = g - 1.6                                   # a small unstable corner (P about 2 %)
    p_pop = np.mean(g > 0)
    start = np.argsort(g)[:8]                     # the most stable points only
    res = active_learning(lambda i: g[i], X, n_initial=8, rule=StopRule(budget=60, target=0.002),
                          rng=np.random.default_rng(1), initial=start)
    assert np.any(res.g > 0)
    assert res.estimate.p > 0 and abs(res.estimate.p - p_pop) <= 0.004
    assert maximin_subset(X, 5, np.random.default_rng(0)).size == 5


def test_pair_invariant_changes_sign_at_hoffmanns_flutter_onset():
    """Undamped Hoffmann model along mu: the invariant is negative below the closed-form onset,
    positive above, and linear interpolation of its zero crossing lands on mu_c."""
    from oracle.lumped.hoffmann import hoffmann_onset_undamped, hoffmann_qep
    from oracle.cea.solve import solve_cea

    fixed = dict(m=1.0, k11=1.0, k12=0.1, k21=0.1, k22=1.2, k3=1.0)
    mu_c = hoffmann_onset_undamped(**{k: v for k, v in fixed.items() if k != "m"})
    mus = np.linspace(mu_c - 0.05, mu_c + 0.05, 11) + 1e-4
    rows = []
    for i, mu in enumerate(mus):
        res = solve_cea(*hoffmann_qep(mu, **fixed), method="dense")
        for lam in res.eigenvalues:
            rows.append({"index": i, "eig_real": lam.real, "eig_imag": lam.imag})
    g = realisation_margins(pd.DataFrame(rows), "invariant").to_numpy()
    assert np.all((g > 0) == (mus > mu_c))
    j = int(np.flatnonzero(g > 0)[0])
    mu0 = mus[j - 1] - g[j - 1] * (mus[j] - mus[j - 1]) / (g[j] - g[j - 1])
    assert mu0 == pytest.approx(mu_c, abs=2e-3)
    grow = realisation_margins(pd.DataFrame(rows), "growth").to_numpy()
    assert np.all(grow[mus < mu_c] <= 0) and np.all(grow[mus > mu_c] > 0)
    with pytest.raises(ValueError, match="margin must be one of"):
        realisation_margins(pd.DataFrame(rows), "nope")


def test_margins_in_a_band_look_only_at_its_modes():
    """Two realisations: a stable pair near 100 Hz and, in the second, an unstable mode at 1 kHz."""
    w = 2 * np.pi
    rows = [{"index": 0, "eig_real": 0.0, "eig_imag": w * 100.0}, {"index": 0, "eig_real": 0.0, "eig_imag": w * 120.0},
            {"index": 1, "eig_real": 0.0, "eig_imag": w * 100.0}, {"index": 1, "eig_real": 0.0, "eig_imag": w * 120.0},
            {"index": 1, "eig_real": 5.0, "eig_imag": w * 1000.0},
            {"index": 1, "eig_real": -5.0, "eig_imag": w * 1000.0}]
    df = pd.DataFrame(rows)
    g_all = realisation_margins(df, "growth")
    g_low = realisation_margins(df, "growth", band=(50.0, 200.0))
    assert g_all[1] > 0 and g_low[1] <= 0 and g_low[0] <= 0
    inv_low = realisation_margins(df, "invariant", band=(50.0, 200.0))
    w1, w2 = (w * 100.0) ** 2, (w * 120.0) ** 2
    assert inv_low[0] == pytest.approx(-((w1 - w2) ** 2) / (0.5 * (w1 + w2)) ** 2)
    assert realisation_margins(df, "invariant")[1] > 0
    assert np.isnan(realisation_margins(df, "growth", band=(300.0, 400.0))[0])
    with pytest.raises(ValueError, match="band must be"):
        realisation_margins(df, "growth", band=(200.0, 100.0))


def test_uqbrake_learn_on_hoffmann_within_001_of_the_closed_form_and_resumes(tmp_path, capsys):
    """The issue's goal: within 0.01 of P = 23/36 in at most 30 oracle runs; the store records
    every round, holds only the rows run, and resumes."""
    from uqbrake.cli import main

    out = tmp_path / "learn"
    rc = main(["learn", str(ROOT / "experiments" / "hoffmann_mc.toml"), "--out", str(out), "--budget", "30",
               "--population", "20000", "--json", str(tmp_path / "s.json")])
    assert rc == 0
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["n_runs"] <= 30 and abs(s["p"] - 23 / 36) <= 0.01
    assert s["interval"][0] <= 23 / 36 <= s["interval"][1]
    lines = [json.loads(x) for x in (out / "learn.jsonl").read_text().splitlines()]
    assert lines[0]["reason"] == "initial" and "stop" in lines[-1]
    assert sum(len(x.get("chosen", [])) for x in lines) == s["n_runs"]
    res = pd.read_parquet(out / "results.parquet")
    assert res["index"].nunique() == s["n_runs"]
    rc = main(["learn", str(ROOT / "experiments" / "hoffmann_mc.toml"), "--out", str(out), "--budget", "30",
               "--population", "20000", "--target", "0.001", "--json", str(tmp_path / "s2.json")])
    s2 = json.loads((tmp_path / "s2.json").read_text())
    assert rc == 0 and s2["n_runs"] >= s["n_runs"]
    assert pd.read_parquet(out / "results.parquet")["index"].nunique() == s2["n_runs"]
    capsys.readouterr()
    assert main(["learn", str(ROOT / "experiments" / "hoffmann_mc.toml"), "--out", str(out), "--budget", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--budget must be at least 2" in err[0]


def test_classifier_surrogate_learns_from_signs_only():
    """The GP classifier sees only the signs of g (here of a linear limit state): it explores by
    regression until both signs are seen, then lands near the population's P."""
    X, g = _linear_case(n=1500, seed=5)
    res = active_learning(lambda i: np.sign(g[i]), X, n_initial=6, rule=StopRule(budget=24, target=0.002),
                          rng=np.random.default_rng(2), fit="classifier")
    assert np.any(res.g > 0) and np.any(res.g < 0)
    assert abs(res.estimate.p - np.mean(g > 0)) <= 0.03
    assert res.estimate.surrogate_low <= np.mean(g > 0) <= res.estimate.surrogate_high


def test_pairs_margin_is_the_instability_flag_on_the_oscillator_grid_with_doublets():
    """The 3x3 grid of friction oscillators (undamped) has degenerate stable doublets by symmetry:
    their discriminant is zero whatever the inputs, so they are left out, and the largest pair
    discriminant has the sign of the CEA's flag at every point; below onset it is not flat."""
    from oracle.cea.solve import solve_cea
    from oracle.friction import CoulombFriction
    from oracle.lumped import OscillatorGrid, oscillator_grid_qep

    rows, flags = [], []
    mus = np.linspace(0.05, 0.6, 23)
    for i, mu in enumerate(mus):
        res = solve_cea(*oscillator_grid_qep(CoulombFriction(float(mu)), OscillatorGrid()), method="dense")
        flags.append(bool(np.any(res.unstable)))
        rows += [{"index": i, "eig_real": lam.real, "eig_imag": lam.imag} for lam in res.eigenvalues]
    df = pd.DataFrame(rows)
    g = realisation_margins(df, "pairs").to_numpy()
    assert np.array_equal(g > 0, np.array(flags)) and 0 < sum(flags) < len(flags)
    stable = g[~np.array(flags)]
    assert np.ptp(stable) > 1e3 * 16e-16          # not a plateau at -16 tau^2


def test_warp_only_where_the_two_sides_differ_in_scale():
    from uqbrake.learn.loop import warp, warp_scale

    assert warp_scale(np.array([-1.0, -2.0, 1.5, 3.0])) is None
    assert warp_scale(np.array([-1e-4, -2e-4, 1e-2, 3e-2])) == pytest.approx(1.5e-4)
    assert warp_scale(np.array([-1.0, -2.0])) is None
    y = np.array([-5.0, -1e-3, 0.0, 2e-3, 40.0])
    w = warp(y, 1e-3)
    assert np.array_equal(np.sign(w), np.sign(y)) and np.all(np.diff(w) > 0)
    assert w[1] == pytest.approx(-np.arcsinh(1.0))


def test_uqbrake_learn_on_a_matrices_study(tmp_path):
    """The same learner on the matrices oracle: Hoffmann's model written as M, K and a friction
    stiffness K_f scaled by mu (onset mu_c = 0.2 for mu ~ U(0.1, 0.4): P = 2/3)."""
    import scipy.io
    import scipy.sparse as sp
    from matrix_study import matrices_study_toml

    from uqbrake.cli import main

    scipy.io.mmwrite(str(tmp_path / "M.mtx"), sp.identity(2, format="coo"))
    scipy.io.mmwrite(str(tmp_path / "K.mtx"), sp.coo_matrix(np.array([[1.0, 0.1], [0.1, 1.2]])))
    scipy.io.mmwrite(str(tmp_path / "Kf.mtx"), sp.coo_matrix(np.array([[0.0, -1.0], [0.0, 0.0]])))
    (tmp_path / "s.toml").write_text(matrices_study_toml("hoffmann_matrices", K="Kf.mtx", K_fixed="K.mtx", scale="mu",
                                                         n=5000, low=0.1, high=0.4, seed=3))

    out = tmp_path / "learn"
    assert main(["learn", str(tmp_path / "s.toml"), "--out", str(out), "--budget", "20", "--initial", "4",
                 "--json", str(tmp_path / "s.json")]) == 0
    s = json.loads((tmp_path / "s.json").read_text())
    design = pd.read_parquet(out / "design.parquet")
    p_pop = float(np.mean(design["mu"] > 0.2))
    assert s["n_runs"] <= 20 and abs(s["p"] - p_pop) <= 0.005 and abs(s["p"] - 2 / 3) <= 0.03


def test_pce_surrogate_of_the_pair_invariant_on_hoffmann(tmp_path):
    """The learner's surrogate as a sparse PCE on the inputs' own polynomials (bootstrap spread):
    Hoffmann's invariant is a polynomial in (mu, k22), so P lands on the population's."""
    from uqbrake.learn.study import learn_study
    from uqbrake.study.spec import load_spec

    spec = load_spec(ROOT / "experiments" / "hoffmann_mc.toml").with_n(5000)
    s = learn_study(spec, tmp_path / "s", budget=30, surrogate="pce", workers=1)
    design = pd.read_parquet(tmp_path / "s" / "design.parquet")
    mu_c = ((1.0 - design["k22"]) ** 2 + 0.04) / 0.4
    p_pop = float(np.mean(design["mu"] > mu_c))
    assert s.surrogate == "pce" and s.n_runs <= 30 and abs(s.p - p_pop) <= 0.005
    assert s.surrogate_interval[0] <= p_pop <= s.surrogate_interval[1] + 0.002
    with pytest.raises(ValueError, match="surrogate must be one of"):
        learn_study(spec, tmp_path / "t", budget=10, surrogate="nope")


def test_pair_margin_sign_is_the_instability_of_an_equally_damped_pair():
    """Hoffmann's model with equal viscous damping c on both DOFs: the eigenvalues are the undamped
    ones shifted by -c/2, so the trace-shifted discriminant changes sign exactly at the damped onset
    (the growth rate passing zero), and is not flat below it; undamped it is the plain discriminant."""
    from oracle.cea.solve import solve_cea
    from oracle.lumped.hoffmann import hoffmann_qep
    from uqbrake.learn.margins import pair_margin

    fixed = dict(m=1.0, k11=1.0, k12=0.1, k21=0.1, k22=1.2, k3=1.0)
    mus = np.linspace(0.05, 0.6, 56)
    g, flag = [], []
    for mu in mus:
        lam = solve_cea(*hoffmann_qep(float(mu), c1=0.02, c2=0.02, **fixed), method="dense").eigenvalues
        lam = lam[lam.imag > 0]
        g.append(float(pair_margin(lam[0], lam[1], 1e-8)))
        flag.append(bool(np.any(lam.real > 1e-8 * np.abs(lam))))
    g, flag = np.array(g), np.array(flag)
    assert np.array_equal(g > 0, flag) and 0 < flag.sum() < flag.size
    assert np.ptp(g[~flag]) > 1e-3                       # the stable side is not a plateau
    a, b = 0.0 + 1.0j, 0.0 + 1.1j
    w2 = 0.5 * (1.0 + 1.21)
    assert pair_margin(a, b, 1e-3) == pytest.approx(-((1.0 - 1.21) ** 2) / w2**2 - 16e-6)


def _tracked(rows):
    cols = ["realisation", "mode", "family", "frequency_hz", "real_part", "partner_mode"]
    return pd.DataFrame(rows, columns=cols)


def test_family_margins_pick_the_partner_and_skip_degenerate_twins():
    """Hand-made tracking table: family 0 (one member) next to its symmetric twin (family 1, same
    frequency and growth) and family 2 at 120 Hz; in realisation "b" family 0 coalesces with family
    2 (the tracker's partner) and flutters; family 3 is absent from "a"."""
    from uqbrake.learn.families import closest_families, family_margins, fill_absent
    from uqbrake.learn.margins import pair_margin

    rows = [("a", 0, 0, 100.0, -1.0, -1), ("a", 1, 1, 100.0, -1.0, -1), ("a", 2, 2, 120.0, -1.0, -1),
            ("b", 0, 0, 110.0, 5.0, 2), ("b", 1, 1, 100.0, -1.0, -1), ("b", 2, 2, 110.0, -7.0, 0),
            ("b", 3, 3, 300.0, -2.0, -1)]
    fm = family_margins(_tracked(rows), tol=1e-8)
    lam = {(r[0], r[1]): r[4] + 2j * np.pi * r[3] for r in rows}
    # "a": the twin at equal frequency and growth is skipped, the 120 Hz mode is the partner
    assert fm.loc["a", 0] == pytest.approx(float(pair_margin(lam["a", 0], lam["a", 2], 1e-8)))
    assert fm.loc["a", 0] < 0 and np.isnan(fm.loc["a", 3])
    # "b": the tracker's partner (mode 2), though mode 1 is at 100 Hz as well
    assert fm.loc["b", 0] == pytest.approx(float(pair_margin(lam["b", 0], lam["b", 2], 1e-8))) and fm.loc["b", 0] > 0
    assert list(family_margins(_tracked(rows), band=(90.0, 130.0)).columns) == [0, 1, 2]
    filled = fill_absent(fm)
    assert filled.loc["a", 3] == pytest.approx(-abs(fm.loc["b", 3])) and filled.notna().all().all()
    assert closest_families(fm, 1) == [0, 2]              # both unstable in "b": more than k where more flutter
    assert closest_families(fm, 3)[:2] == [0, 2] and len(closest_families(fm, 3)) == 3
    with pytest.raises(ValueError, match="lack columns"):
        family_margins(pd.DataFrame({"realisation": ["a"]}))


def test_series_system_takes_the_largest_component_mean():
    from uqbrake.learn.loop import series_system

    m, s, j = series_system(np.array([[-1.0, 2.0, -3.0], [0.5, -1.0, -4.0]]), np.array([[1.0, 2.0, 3.0],
                                                                                         [4.0, 5.0, 6.0]]))
    np.testing.assert_array_equal(m, [0.5, 2.0, -3.0])
    np.testing.assert_array_equal(s, [4.0, 2.0, 3.0])
    np.testing.assert_array_equal(j, [1, 0, 0])
    with pytest.raises(ValueError, match="shape"):
        series_system(np.ones((2, 3)), np.ones((3, 2)))


def test_uqbrake_learn_per_family_on_hoffmann(tmp_path):
    """``--margin families``: the runs tracked every round, one GP per family (Hoffmann's two modes,
    each the other's partner): P within 0.01 of the population's in at most 30 runs, and the ledger
    names the family that governed each chosen point."""
    from uqbrake.cli import main

    out = tmp_path / "learn"
    assert main(["learn", str(ROOT / "experiments" / "hoffmann_mc.toml"), "--out", str(out), "--budget", "30",
                 "--population", "5000", "--margin", "families", "--json", str(tmp_path / "s.json")]) == 0
    s = json.loads((tmp_path / "s.json").read_text())
    design = pd.read_parquet(out / "design.parquet")
    mu_c = ((1.0 - design["k22"]) ** 2 + 0.04) / 0.4
    p_pop = float(np.mean(design["mu"] > mu_c))
    assert s["margin"] == "families" and s["n_runs"] <= 30 and abs(s["p"] - p_pop) <= 0.01
    lines = [json.loads(x) for x in (out / "learn.jsonl").read_text().splitlines()]
    chosen = [x for x in lines if x.get("reason") == "least U"]
    assert chosen and all(len(x["governing"]) == len(x["chosen"]) for x in chosen)
    assert all(str(f).startswith("family ") and "Hz" in str(f) for x in chosen for f in x["governing"])
    assert main(["learn", str(ROOT / "experiments" / "hoffmann_mc.toml"), "--out", str(tmp_path / "x"),
                 "--budget", "10", "--margin", "families", "--max-families", "0"]) == 2


def test_per_family_surrogates_on_the_oscillator_grid_from_60_runs():
    """The 3x3 friction-oscillator grid (nine pairs, doublets) over mu_c and k_c: the 60 runs tracked
    against the reference that gives the fewest families (whole mode branches), one GP per family,
    their series system: the held-out share of unstable points within 0.02 of the CEA's flags on
    400 other points (one GP of the single `pairs` margin on the same runs is 0.17 off)."""
    from oracle.cea.solve import solve_cea
    from oracle.friction import CoulombFriction
    from oracle.lumped import OscillatorGrid, oscillator_grid_qep
    from uqbrake.learn.families import best_tracking, closest_families, family_margins, fill_absent, \
        reference_candidates
    from uqbrake.learn.loop import gp_limit_state, series_system
    from uqbrake.modes.tracking import track_modes

    rng = np.random.default_rng(11)
    lo, hi = np.array([0.05, 0.5e6]), np.array([0.6, 1.5e6])
    theta = lo + (hi - lo) * rng.random((460, 2))
    P = (theta - lo) / (hi - lo)
    res = {i: solve_cea(*oscillator_grid_qep(CoulombFriction(float(mu)), OscillatorGrid(k_c=float(kc))),
                        method="dense") for i, (mu, kc) in enumerate(theta)}
    flag = np.array([bool(np.any(res[i].unstable)) for i in range(460)])
    runs, test = np.arange(60), np.arange(60, 460)
    reals = {int(i): res[int(i)] for i in runs}
    tracking = best_tracking(lambda ref: track_modes(reals, reference=ref), reference_candidates(list(reals)))
    first = track_modes(reals, reference=0)
    assert tracking.modes["family"].nunique() <= first.modes["family"].nunique()
    fm = fill_absent(family_margins(tracking.modes)).reindex(runs)
    cols = closest_families(fm, 8)
    means = np.vstack([gp_limit_state(P[runs], fm[c].to_numpy(float), np.random.default_rng(0))(P[test])[0]
                       for c in cols])
    m, _s, _j = series_system(means, np.ones_like(means))
    assert abs(np.mean(m > 0) - flag[test].mean()) <= 0.02
    rows = [{"index": i, "eig_real": lam.real, "eig_imag": lam.imag} for i in range(460) for lam in res[i].eigenvalues]
    g = realisation_margins(pd.DataFrame(rows), "pairs").to_numpy()
    m1, _ = gp_limit_state(P[runs], g[runs], np.random.default_rng(0))(P[test])
    assert abs(np.mean(m1 > 0) - flag[test].mean()) > 0.1
    assert reference_candidates(list(range(5)), 3) == [2, 0, 4]
    with pytest.raises(ValueError, match="at least one reference"):
        reference_candidates([1, 2], 0)
