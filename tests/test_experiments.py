"""The example studies pin one number each (where they are cheap enough to run here)."""

import math
from pathlib import Path

import numpy as np
import pandas as pd

from uqbrake.run.runner import run_study
from uqbrake.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]


def test_hoffmann_mc_instability_probability_matches_closed_form(tmp_path):
    spec = load_spec(ROOT / "experiments" / "hoffmann_mc.toml")
    summary = run_study(spec, tmp_path / "hoffmann_mc", progress=False)
    assert (summary.n_done, summary.n_failed) == (2000, 0)
    res = pd.read_parquet(tmp_path / "hoffmann_mc" / "results.parquet")
    p_hat = res.groupby("index")["unstable"].any().mean()
    # exact: P[mu > mu_c(k22)], mu_c = ((k11 - k22)^2 + 4 k12 k21) / (4 k21 k3), mu ~ U(a, b),
    # k22 ~ U(c, d), and mu_c(k22) inside [a, b] for every k22 (checked below)
    f = spec.fixed
    a, b = spec.parameters["mu"].low, spec.parameters["mu"].high
    c, d = spec.parameters["k22"].low, spec.parameters["k22"].high
    mu_c = lambda k: ((f["k11"] - k) ** 2 + 4 * f["k12"] * f["k21"]) / (4 * f["k21"] * f["k3"])  # noqa: E731
    assert a < mu_c(c) < b and a < mu_c(d) < b
    mean_sq = ((d - f["k11"]) ** 3 - (c - f["k11"]) ** 3) / (3 * (d - c))  # E[(k22 - k11)^2]
    mean_mu_c = (mean_sq + 4 * f["k12"] * f["k21"]) / (4 * f["k21"] * f["k3"])
    p = (b - mean_mu_c) / (b - a)
    se = math.sqrt(p * (1 - p) / spec.n)
    assert abs(p_hat - p) < 4 * se, (p_hat, p, se)
    assert np.isclose(p, 23 / 36, rtol=1e-12)  # the closed form for this spec, by hand


def test_families_of_two_studies_are_matched_one_to_one_by_frequency():
    import importlib.util

    spec = importlib.util.spec_from_file_location("compare_paper_studies",
                                                  ROOT / "experiments" / "compare_paper_studies.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    row = lambda f: {"freq_hz": f}  # noqa: E731
    before = [row(1000.0), row(2000.0), row(2010.0), row(5000.0)]
    after = [row(2005.0), row(1012.0), row(7000.0)]
    pairs = mod.match_families(before, after, rtol=0.015)
    # 2005 is nearer 2010 than 2000 (one to one, nearest first); 1012 is within 1.5 % of 1000
    assert pairs == [(0, 1), (1, None), (2, 0), (3, None), (None, 2)]
