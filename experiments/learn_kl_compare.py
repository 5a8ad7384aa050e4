"""``uqbrake learn`` on the FE brake with KL roughness against the study's 300-run direct MC
(and on any FE study against its direct MC store: ``experiments/results/learn_fe_default/``).

Runs nothing itself: it reads the direct Monte Carlo store of
``experiments/results/kl_roughness_coarse/spec_kl_coulomb_mc.toml`` (300 realisations) and the
stores ``uqbrake learn`` wrote on the same spec (a population of 20,000 rows whose first 300 are
the direct MC's), computes the direct MC probability of the learner's event (an unstable mode in
the band, by the CEA's flag) with its Clopper-Pearson interval, and writes ``summary.json`` beside
each learner's ``learn.json`` and ``learn.jsonl``.

Made with (coarse mesh, nominal basis, one worker each)::

    uqbrake run experiments/results/kl_roughness_coarse/spec_kl_coulomb_mc.toml --out runs/kl_mc
    uqbrake learn experiments/results/kl_roughness_coarse/spec_kl_coulomb_mc.toml --out runs/kl_learn2_pairs \\
        --budget 60 --population 20000 --band 9300:9500 --margin pairs --target 0.01
    uqbrake learn ... --out runs/kl_learn2_growth ... --margin growth
    uqbrake run experiments/results/learn_kl_coarse/spec_kl_coulomb_lhs60.toml --out runs/kl_lhs60
    python experiments/learn_kl_compare.py --mc runs/kl_mc --learn runs/kl_learn2_pairs runs/kl_learn2_growth \\
        --lhs runs/kl_lhs60 --band 9300 9500 --out experiments/results/learn_kl_coarse

``--lhs``: a Latin hypercube of the learner's budget (60) on the same inputs; the learner's GP
(:func:`uqbrake.learn.loop.gp_limit_state`) of each margin fitted on its runs and evaluated on the
learner's population (the design of the first ``--learn`` store), and the LHS runs' own unstable
share.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd


def _lhs_gp(lhs: Path, population_store: Path, band: tuple, ci: tuple, p_direct: float) -> dict:
    """P from a GP of each margin on the LHS runs, evaluated on the learner's population."""
    from uqbrake.learn.criteria import learned_probability
    from uqbrake.learn.loop import gp_limit_state
    from uqbrake.learn.margins import realisation_margins

    pop = pd.read_parquet(population_store / "design.parquet")
    names = [c for c in pop.columns if c not in ("index", "key", "seed_entropy", "spawn_key")]
    Xp = pop[names].to_numpy(float)
    mu, sd = Xp.mean(axis=0), np.where(Xp.std(axis=0) > 0, Xp.std(axis=0), 1.0)
    res = pd.read_parquet(lhs / "results.parquet")
    design = pd.read_parquet(lhs / "design.parquet").set_index("index")
    flag = realisation_margins(res, "growth", band=band) > 0
    out = {"store": lhs.name, "n_runs": int(flag.size), "sample_share": float(flag.mean()),
           "sample_share_inside_direct_ci": bool(ci[0] <= flag.mean() <= ci[1]), "gp": []}
    for margin in ("pairs", "growth"):
        g = realisation_margins(res, margin, band=band)
        g = g[np.isfinite(g)]
        X = (design.loc[g.index, names].to_numpy(float) - mu) / sd
        m, s = gp_limit_state(X, g.to_numpy(float), np.random.default_rng(0))((Xp - mu) / sd)
        e = learned_probability(m, s)
        out["gp"].append({"margin": margin, "p": e.p, "interval": [e.low, e.high],
                          "surrogate_interval": [e.surrogate_low, e.surrogate_high], "error_vs_direct": e.p - p_direct,
                          "inside_direct_ci": bool(ci[0] <= e.p <= ci[1])})
        print(f"LHS {flag.size} + GP of {margin}: P = {e.p:.3f} [{e.low:.3f}, {e.high:.3f}]")
    print(f"LHS {flag.size} runs' own unstable share: {flag.mean():.3f}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mc", required=True, help="the direct MC store")
    ap.add_argument("--learn", nargs="+", required=True, help="stores written by uqbrake learn")
    ap.add_argument("--band", nargs=2, type=float, required=True, metavar=("FMIN", "FMAX"))
    ap.add_argument("--lhs", default=None, help="a store of a Latin hypercube of the same budget")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    from uqbrake.learn.margins import realisation_margins
    from uqbrake.stats.probability import clopper_pearson_interval

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res = pd.read_parquet(Path(args.mc) / "results.parquet")
    g = realisation_margins(res, "growth", band=tuple(args.band))
    n, k = int(g.size), int(np.sum(g > 0))
    lo, hi = (float(v) for v in clopper_pearson_interval(k, n, 0.95))
    summary = {"band_hz": list(args.band), "direct_mc": {"n": n, "k_unstable": k, "p": k / n, "ci95": [lo, hi]},
               "learners": []}
    for d in args.learn:
        s = json.loads((Path(d) / "learn.json").read_text())
        name = Path(d).name
        shutil.copy(Path(d) / "learn.json", out / f"{name}.learn.json")
        shutil.copy(Path(d) / "learn.jsonl", out / f"{name}.learn.jsonl")
        summary["learners"].append({"store": name, "margin": s["margin"], "surrogate": s["surrogate"],
                                    "n_runs": s["n_runs"], "p": s["p"], "interval": s["interval"],
                                    "surrogate_interval": s["surrogate_interval"], "stop": s["stop"],
                                    "error_vs_direct": s["p"] - k / n,
                                    "inside_direct_ci": bool(lo <= s["p"] <= hi)})
        a = s.get("audit")
        if a is not None:  # uqbrake learn --audit: the learned P checked on random rows held out of the fit
            summary["learners"][-1]["audit"] = {
                "n_audit": a["n_audit"], "misclassified": a["misclassified"], "p": a["p"],
                "interval": [a["low"], a["high"]], "consistent": a["consistent"],
                "error_vs_direct": a["p"] - k / n, "inside_direct_ci": bool(lo <= a["p"] <= hi),
                "interval_holds_direct_p": bool(a["low"] <= k / n <= a["high"])}
    if args.lhs is not None:
        summary["lhs"] = _lhs_gp(Path(args.lhs), Path(args.learn[0]), tuple(args.band), (lo, hi), k / n)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"direct MC: P = {k / n:.3f} [{lo:.3f}, {hi:.3f}] ({k} of {n})")
    for e in summary["learners"]:
        print(f"{e['store']}: P = {e['p']:.3f} [{e['interval'][0]:.3f}, {e['interval'][1]:.3f}] "
              f"from {e['n_runs']} runs ({e['margin']}); inside the direct interval: {e['inside_direct_ci']}")
        if "audit" in e:
            a = e["audit"]
            print(f"  audited on {a['n_audit']} random rows ({a['misclassified']} misclassified): P = {a['p']:.3f} "
                  f"[{a['interval'][0]:.3f}, {a['interval'][1]:.3f}]; inside the direct interval: "
                  f"{a['inside_direct_ci']}; its interval holds the direct P: {a['interval_holds_direct_p']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
