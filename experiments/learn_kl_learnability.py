"""How learnable is the FE brake's KL-roughness event from its inputs? Held-out accuracy of the
learner's own surrogates on the 300-run direct Monte Carlo store.

The active learner (``uqbrake learn``) can only beat plain Monte Carlo where a surrogate of the
limit state, fitted on few runs, predicts the event's sign at the rest. This experiment measures
that directly, with no new oracle run: for training sets of n random realisations of the direct MC
store (``runs/kl_mc``, made by the commands in ``experiments/learn_kl_compare.py``), fit the
learner's GP (:func:`uqbrake.learn.loop.gp_limit_state`, asinh-warped where the two sides differ in
scale) of each margin, predict the sign at the held-out realisations, and report

* the accuracy against the majority-class rate (a surrogate that has learnt nothing scores that);
* the error of P on the held-out set (share predicted unstable minus share unstable), beside the
  expected error of plain MC with the same n runs (the runs' own unstable share).

Margins: ``growth``, ``pairs``, ``invariant`` (one per realisation, :mod:`uqbrake.learn.margins`)
and ``families`` (one GP per tracked family, series system, :mod:`uqbrake.learn.families`; the
families are tracked on all 300 runs at once, which favours this margin).

Usage::

    python experiments/learn_kl_learnability.py --store runs/kl_mc --band 9300:9500 \
        --out experiments/results/learn_kl_coarse/learnability.json
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.special import ndtr


def _fit_predict(Xtr, ytr, Xte, rng):
    from uqbrake.learn.loop import gp_limit_state

    m, _s = gp_limit_state(Xtr, ytr, rng)(Xte)
    return m


def main(argv=None) -> int:
    from _results import write_result

    from uqbrake.learn.families import closest_families, fill_absent, family_margins
    from uqbrake.learn.loop import series_system
    from uqbrake.learn.margins import realisation_margins
    from uqbrake.analysis.occurrence import read_study, track_studies

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", default="runs/kl_mc")
    ap.add_argument("--band", default="9300:9500", help="FMIN:FMAX [Hz]")
    ap.add_argument("--sizes", type=int, nargs="+", default=[30, 60, 120, 240])
    ap.add_argument("--splits", type=int, default=3)
    ap.add_argument("--max-families", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="experiments/results/learn_kl_coarse/learnability.json")
    args = ap.parse_args(argv)
    band = tuple(float(x) for x in args.band.split(":"))
    warnings.filterwarnings("ignore", category=UserWarning)
    t0 = time.perf_counter()

    res = pd.read_parquet(Path(args.store) / "results.parquet")
    design = pd.read_parquet(Path(args.store) / "design.parquet").set_index("index")
    names = [c for c in design.columns if c not in ("key", "seed_entropy", "spawn_key")]
    idx = np.sort(res["index"].unique())
    X = design.loc[idx, names].to_numpy(float)
    X = (X - X.mean(axis=0)) / np.where(X.std(axis=0) > 0, X.std(axis=0), 1.0)
    flag = (realisation_margins(res, "growth", band=band) > 0).reindex(idx).to_numpy()
    margins = {k: realisation_margins(res, k, band=band).reindex(idx).to_numpy() for k in ("growth", "pairs",
                                                                                              "invariant")}
    tracking = track_studies([read_study(args.store)])
    fm = family_margins(tracking.modes, band=band)
    fm.index = [int(str(r).rsplit(":", 1)[1]) for r in fm.index]
    fm = fill_absent(fm).reindex(idx)
    comps = closest_families(fm, args.max_families)
    G = fm[comps].to_numpy(float)

    rng = np.random.default_rng(args.seed)
    rows = []
    for n in args.sizes:
        for split in range(args.splits):
            perm = rng.permutation(idx.size)
            tr, te = perm[:n], perm[n:]
            base = max(flag[tr].mean(), 1 - flag[tr].mean())   # majority class of the training runs
            majority = flag[tr].mean() > 0.5
            entry = {"n_train": int(n), "split": split, "p_test": float(flag[te].mean()),
                     "majority_accuracy": float(np.mean(flag[te] == majority)), "train_base_rate": float(base)}
            for kind, g in margins.items():
                ok = np.isfinite(g[tr])
                m = _fit_predict(X[tr][ok], g[tr][ok], X[te], rng)
                entry[kind] = {"accuracy": float(np.mean((m > 0) == flag[te])),
                               "p_error": float(np.mean(m > 0) - flag[te].mean())}
            means = []
            for c in range(G.shape[1]):
                ok = np.isfinite(G[tr, c])
                if ok.sum() >= 2:
                    means.append(_fit_predict(X[tr][ok], G[tr, c][ok], X[te], rng))
            m, _s, _j = series_system(np.vstack(means), np.ones((len(means), te.size)))
            entry["families"] = {"accuracy": float(np.mean((m > 0) == flag[te])),
                                 "p_error": float(np.mean(m > 0) - flag[te].mean())}
            rows.append(entry)
            print(f"n {n:3d} split {split}: majority {entry['majority_accuracy']:.3f}  " + "  ".join(
                f"{k} {entry[k]['accuracy']:.3f} ({entry[k]['p_error']:+.3f})" for k in (*margins, "families")),
                flush=True)
    summary = {}
    for n in args.sizes:
        sel = [r for r in rows if r["n_train"] == n]
        p0 = float(flag.mean())
        # plain MC of the same n runs, for comparison: the sample share's expected absolute error
        # sqrt(2/pi) sqrt(p(1-p)/n) and its chance to fall within the direct MC's own 95 % half-width
        se = float(np.sqrt(p0 * (1 - p0) / n))
        half = 1.96 * float(np.sqrt(p0 * (1 - p0) / idx.size))
        summary[str(n)] = {"majority_accuracy": float(np.mean([r["majority_accuracy"] for r in sel])),
                           "always_unstable_accuracy": float(np.mean([r["p_test"] for r in sel])),
                           "mc_expected_abs_p_error": float(np.sqrt(2 / np.pi) * se),
                           "mc_chance_within_direct_half_width": float(2 * ndtr(half / se) - 1)}
        for k in (*margins, "families"):
            summary[str(n)][k] = {"accuracy": float(np.mean([r[k]["accuracy"] for r in sel])),
                                  "abs_p_error": float(np.mean([abs(r[k]["p_error"]) for r in sel]))}
    write_result(args.out, {"store": args.store, "band_hz": list(band), "n_realisations": int(idx.size),
                            "p_direct": float(flag.mean()), "inputs": names, "families": [int(c) for c in comps],
                            "sizes": args.sizes, "splits": args.splits, "seed": args.seed, "rows": rows,
                            "mean": summary, "seconds": time.perf_counter() - t0})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
