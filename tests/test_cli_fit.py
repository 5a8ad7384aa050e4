"""``uqbrake fit`` and ``uqbrake analyze --surrogate`` on a small Hoffmann Monte Carlo store."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from uqbrake.cli import main

SPEC = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    out = tmp_path_factory.mktemp("hoffmann_fit") / "store"
    assert main(["run", str(SPEC), "--out", str(out), "--n", "120", "--no-progress"]) == 0
    return out


@pytest.fixture(scope="module")
def fitted(store, tmp_path_factory):
    out = tmp_path_factory.mktemp("fit") / "fit.json"
    assert main(["fit", str(store), "--json", str(out)]) == 0
    return json.loads(out.read_text())


def test_fit_direct_occurrence_and_sobol(store, fitted):
    design = pd.read_parquet(store / "design.parquet")
    k_exact = int(np.sum(design["mu"] > ((1 - design["k22"]) ** 2 + 0.04) / 0.4))  # closed-form onset
    unstable = [e for e in fitted["families"] if e["p_unstable"] > 0]
    assert len(unstable) == 1
    e = unstable[0]
    assert e["p_unstable"] == pytest.approx(k_exact / 120, abs=1e-15)
    lo, hi = e["p_ci_surrogate"]
    assert 0 <= lo <= e["p_unstable_surrogate"] <= hi <= 1
    s1, st = e["sobol"]["S1"], e["sobol"]["ST"]
    assert set(s1) == set(st) == {"mu", "k22"}
    for name in s1:
        assert -1e-12 <= s1[name] <= st[name] + 1e-12 <= 1 + 1e-12
    # above onset the growth rate rises with mu - mu_c(k22); mu spans more of it than k22 does
    assert st["mu"] > st["k22"]


def test_fit_is_seed_reproducible(store, fitted, tmp_path):
    out = tmp_path / "again.json"
    assert main(["fit", str(store), "--json", str(out)]) == 0
    assert json.loads(out.read_text())["families"] == fitted["families"]


def test_analyze_surrogate_adds_the_fitted_numbers(store, fitted, tmp_path):
    out = tmp_path / "analysis.json"
    assert main(["analyze", str(store), "--json", str(out), "--squeal-lines", "none", "--no-mn",
                 "--surrogate", "pce", "--seed", "0"]) == 0
    summary = json.loads(out.read_text())
    law = summary["laws"][0]
    by_family = {e["family"]: e for e in fitted["families"]}
    n_with = 0
    for fam in summary["families"]:
        if fam["family"] in by_family:
            n_with += 1
            assert fam["p_unstable_surrogate"][law] == by_family[fam["family"]]["p_unstable_surrogate"]
            assert fam["sobol"][law] == by_family[fam["family"]]["sobol"]
    assert n_with == len(fitted["families"]) > 0


def test_fit_bad_input(tmp_path, capsys):
    assert main(["fit", str(tmp_path), "--json", str(tmp_path / "x.json")]) == 2
    assert "uqbrake: error:" in capsys.readouterr().err


def test_fit_pce_basis_best_tries_both_and_says_which(store, fitted, tmp_path):
    """Uniform inputs: the polynomials orthonormal to each input's own distribution are Legendre's,
    so both bases give the same Q2, the tie keeps the iso-probabilistic one, and the numbers match
    the default fit."""
    out = tmp_path / "best.json"
    assert main(["fit", str(store), "--json", str(out), "--pce-basis", "best"]) == 0
    best = json.loads(out.read_text())
    assert len(best["families"]) == len(fitted["families"])
    for e, e0 in zip(best["families"], fitted["families"], strict=True):
        q = e["q2_by_basis"]
        assert set(q) == {"isoprobabilistic", "native"}
        assert abs(q["native"] - q["isoprobabilistic"]) <= 1e-8
        assert e["basis"] == "isoprobabilistic" and e["q2_loo"] == pytest.approx(e0["q2_loo"], abs=1e-12)
