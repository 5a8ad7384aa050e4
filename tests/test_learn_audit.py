"""The audit of a learned P: random runs held out of the fit correct the surrogate's estimate, with
an interval that holds whatever the surrogate's error (coverage checked by repetition)."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from uqbrake.learn.audit import audit_sample, audited_probability
from uqbrake.learn.criteria import StopRule
from uqbrake.learn.loop import active_learning
from uqbrake.stats.probability import wilson_interval

ROOT = Path(__file__).resolve().parents[1]


def test_a_right_surrogate_keeps_its_estimate_and_a_blind_one_gets_the_audit_share():
    truth = np.zeros(1000, bool)
    truth[:300] = True
    run = np.arange(0, 1000, 50)                       # 20 fitted runs, labels exact
    audit = np.arange(5, 1000, 25)                     # 40 held out
    right = audited_probability(truth, run, truth[run], audit, truth[audit])
    assert right.p == pytest.approx(0.3) and right.misclassified == 0 and right.low <= 0.3 <= right.high
    N1, n1, k1 = right.predicted_unstable
    assert (n1, k1) == (int(truth[audit].sum()),) * 2 and N1 == 300 - int(truth[run].sum())
    blind = audited_probability(np.ones(1000, bool), run, truth[run], audit, truth[audit])
    # every unrun point in one stratum: the estimate is the runs' labels plus the audit's share there
    share = truth[audit].mean()
    expected = (truth[run].sum() + truth[audit].sum() + (1000 - run.size - audit.size) * share) / 1000
    assert blind.p == pytest.approx(expected) and blind.predicted_stable == (0, 0, 0)
    assert blind.misclassified == int((~truth[audit]).sum())
    k = int(truth[audit].sum())
    assert blind.majority_misclassified == min(k, audit.size - k) and blind.no_better_than_majority
    assert not right.no_better_than_majority and right.to_dict()["no_better_than_majority"] is False
    lo, hi = wilson_interval(blind.misclassified, audit.size, 0.95)
    assert (blind.misclassification_low, blind.misclassification_high) == pytest.approx((float(lo), float(hi)))


@pytest.mark.parametrize("kind", ["right", "biased", "blind", "coin"])
def test_the_interval_covers_the_truth_whatever_the_surrogate(kind):
    """Over 300 seeded draws of 30 fitted and 20 audit runs the interval holds the population's
    P = 0.3 at least 92 % of the time (95 % nominal; 300 draws give it +-1.3 points) for a right
    surrogate, one wrong on a region it is sure of (a 0.12 bias, as a family GP extrapolating
    instability), one that says "unstable" everywhere and a coin; the audited estimate's mean error
    is under 0.015 (the biased surrogate's own: 0.12)."""
    rng = np.random.default_rng(0)
    N = 5000
    x = rng.random(N)
    truth = x < 0.3
    predicted = {"right": truth, "biased": x < 0.42, "blind": np.ones(N, bool), "coin": rng.random(N) < 0.5}[kind]
    p_true = truth.mean()
    hits, errs, widths = 0, [], []
    for _ in range(300):
        run = rng.choice(N, 30, replace=False)
        audit = audit_sample(N, run, 20, rng)
        assert np.intersect1d(run, audit).size == 0 and audit.size == 20
        a = audited_probability(predicted, run, truth[run], audit, truth[audit])
        hits += a.low <= p_true <= a.high
        errs.append(a.p - p_true)
        widths.append(a.high - a.low)
    assert hits / 300 >= 0.92
    assert abs(np.mean(errs)) < 0.015
    assert np.mean(widths) < 0.4                        # not covering by being [0, 1]
    if kind == "right":
        assert np.max(np.abs(errs)) < 1e-12             # a right surrogate's estimate is kept


def test_a_contradicted_surrogate_is_reported():
    from uqbrake.learn.criteria import learned_probability

    N = 4000
    x = np.linspace(0, 1, N)
    truth = x < 0.2
    predicted = x < 0.6                                # P 0.6 claimed, 0.2 true
    sure = learned_probability(np.where(predicted, 1.0, -1.0), np.full(N, 1e-3))
    audit = np.arange(3, N, 40)                        # 100 held out
    a = audited_probability(predicted, np.array([0, N - 1]), truth[[0, N - 1]], audit, truth[audit], surrogate=sure)
    assert not a.consistent and a.high < sure.low
    assert a.low <= truth.mean() <= a.high
    with pytest.raises(ValueError, match="held out of the fit"):
        audited_probability(predicted, np.array([3, 5]), truth[[3, 5]], audit, truth[audit])


def test_active_learning_keeps_the_audit_out_of_its_fit_and_its_budget():
    rng = np.random.default_rng(3)
    X = rng.standard_normal((3000, 2))
    g = X[:, 0] + 0.5 * X[:, 1] - 0.8
    res = active_learning(lambda i: g[i], X, n_initial=6, rule=StopRule(budget=30, target=0.002),
                          rng=np.random.default_rng(0), audit=10)
    assert res.n_runs <= 30 and res.audit_runs.size == 10 and res.audit.n_audit == 10
    assert np.array_equal(res.runs[-10:], res.audit_runs) and len(set(res.runs.tolist())) == res.n_runs
    assert res.rounds[-1].reason == "audit"
    learned = res.runs[:-10]
    assert res.history[-1][0] == learned.size         # the estimate audited used the learning runs only
    assert res.audit.low <= np.mean(g > 0) <= res.audit.high and res.audit.consistent
    with pytest.raises(ValueError, match="audit must be between 0"):
        active_learning(lambda i: g[i], X, n_initial=6, rule=StopRule(budget=30), rng=rng, audit=29)


def test_uqbrake_learn_with_an_audit_records_it(tmp_path, capsys):
    from uqbrake.cli import main

    out = tmp_path / "learn"
    rc = main(["learn", str(ROOT / "experiments" / "hoffmann_mc.toml"), "--out", str(out), "--budget", "30",
               "--audit", "8", "--population", "4000", "--json", str(tmp_path / "s.json")])
    assert rc == 0
    s = json.loads((tmp_path / "s.json").read_text())
    a = s["audit"]
    assert a["n_audit"] == 8 and len(a["runs"]) == 8 and s["n_runs"] <= 30
    assert a["low"] <= 23 / 36 <= a["high"]
    lines = [json.loads(x) for x in (out / "learn.jsonl").read_text().splitlines()]
    assert [x["reason"] for x in lines if x.get("reason") == "audit"] == ["audit"]
    assert lines[-1]["audit"]["n_audit"] == 8
    res = pd.read_parquet(out / "results.parquet")
    assert set(a["runs"]) <= set(res["index"]) and res["index"].nunique() == s["n_runs"]
    # resumed: the earlier audit's rows count as learning runs, a new audit is drawn among the rest
    assert main(["learn", str(ROOT / "experiments" / "hoffmann_mc.toml"), "--out", str(out), "--budget",
                 str(s["n_runs"] + 6), "--audit", "4", "--population", "4000",
                 "--json", str(tmp_path / "s2.json")]) == 0
    s2 = json.loads((tmp_path / "s2.json").read_text())
    assert s2["audit"]["n_audit"] == 4 and not set(s2["audit"]["runs"]) & set(res["index"])
    assert s2["n_runs"] <= s["n_runs"] + 6
    capsys.readouterr()
    assert main(["learn", str(ROOT / "experiments" / "hoffmann_mc.toml"), "--out", str(tmp_path / "x"),
                 "--budget", "10", "--audit", "9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--audit must be between 0 and --budget less 2 (8), got 9" in err[0]


def test_uqbrake_learn_says_when_the_audit_finds_the_surrogate_uninformed(tmp_path, capsys, monkeypatch):
    import uqbrake.learn.study as study
    from uqbrake.cli import main
    from uqbrake.learn.study import LearnSummary

    truth = np.zeros(400, bool)
    truth[:100] = True
    audit = np.arange(1, 400, 20)
    a = audited_probability(np.ones(400, bool), np.array([0, 399]), truth[[0, 399]], audit, truth[audit])
    assert a.no_better_than_majority
    fake = LearnSummary(store=str(tmp_path / "s"), n_population=400, n_runs=22, p=1.0, interval=(0.9, 1.0),
                        surrogate_interval=(0.9, 1.0), sampling_interval=(0.99, 1.0), stop="budget", margin="pairs",
                        surrogate="gp", band=None, rounds=3, history=(), p_runs=0.5,
                        audit={**a.to_dict(), "runs": audit.tolist()})
    monkeypatch.setattr(study, "learn_study", lambda *args, **kw: fake)
    assert main(["learn", str(ROOT / "experiments" / "hoffmann_mc.toml"), "--out", str(tmp_path / "s"),
                 "--budget", "30", "--audit", "20", "--population", "400"]) == 0
    out = capsys.readouterr().out
    assert f"({a.misclassified} against {a.majority_misclassified} wrong)" in out and "plain Monte Carlo" in out
    assert "CONTRADICTS" in out                   # its bracket [0.9, 1.0] lies above the audit's
