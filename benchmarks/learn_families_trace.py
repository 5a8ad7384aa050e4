"""Why the per-family learner misses on the oscillator grid: its families, and where its false
positives come from.

Reruns one seed of ``benchmarks/active_learning.py``'s ``ak-mcs families`` on the 3x3 friction-
oscillator grid (the same population, start and seed), then refits one GP per tracked family on
its runs and compares each family's prediction with the CEA's flag on the whole population: how
many runs saw the family unstable, what share of the population its GP calls unstable, the false
positives and false negatives of the series system, which family governs each false positive, and
how sure the GP was there (the share with U = |m|/s < 2).

Usage: ``python benchmarks/learn_families_trace.py [--seed 0] [--budget 60]``; writes
``benchmarks/results/learn_families_trace.json``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from _common import commit, write_json
from active_learning import grid_components, grid_families_learner, grid_g, grid_population
from uqbrake.learn.loop import gp_limit_state, series_system


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="seed index of the benchmark (its rng is 500 + seed)")
    ap.add_argument("--budget", type=int, default=60)
    ap.add_argument("--n-pop", type=int, default=20000)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    theta, P = grid_population(args.n_pop)   # the benchmark's population
    g = {k: grid_g(theta, k) for k in ("pairs", "growth")}
    truth = g["growth"] > 0
    res = grid_families_learner(theta, P, g, args.seed, args.budget)
    G, labels = grid_components(theta)(res.runs)
    fit_rng = np.random.default_rng(0)
    means, stds, fams = [], [], []
    for c, lab in enumerate(labels):
        ok = np.isfinite(G[:, c])
        m, s = gp_limit_state(P[res.runs[ok]], G[ok, c], fit_rng)(P)
        means.append(m)
        stds.append(s)
        fp = (m > 0) & ~truth
        u = np.abs(m) / np.maximum(s, 1e-300)
        fams.append({"family": lab, "present_in_runs": int(ok.sum()), "unstable_runs": int(np.sum(G[ok, c] > 0)),
                     "predicted_unstable_share": float(np.mean(m > 0)), "false_positive_share": float(np.mean(fp)),
                     "share_of_its_false_positives_with_u_below_2": float(np.mean(u[fp] < 2)) if fp.any() else None})
    m, s, j = series_system(np.vstack(means), np.vstack(stds))
    pred = m > 0
    fp = pred & ~truth
    gov, counts = np.unique(np.asarray(labels)[j[fp]], return_counts=True)
    out = {"commit": commit(), "load_average_1min": os.getloadavg()[0], "seed": args.seed, "budget": args.budget,
           "population": args.n_pop, "exact": float(truth.mean()), "learner_p": res.estimate.p,
           "learner_interval": [res.estimate.low, res.estimate.high], "n_families": len(labels),
           "refitted_system_p": float(pred.mean()), "false_positive_share": float(fp.mean()),
           "false_negative_share": float(np.mean(~pred & truth)),
           "false_positives_by_governing_family": {str(k): int(v) for k, v in zip(gov, counts, strict=True)},
           "families": fams, "seconds": time.perf_counter() - t0}
    print(f"seed {args.seed}: learner P {res.estimate.p:.4f} (exact {out['exact']:.4f}); {len(labels)} families; "
          f"refitted system P {out['refitted_system_p']:.4f}, false positives {out['false_positive_share']:.4f}, "
          f"false negatives {out['false_negative_share']:.5f}")
    for f in fams:
        print(f"  family {f['family']:>3s}: unstable in {f['unstable_runs']} of {f['present_in_runs']} runs, GP calls "
              f"{f['predicted_unstable_share']:.3f} unstable, false positives {f['false_positive_share']:.3f}, "
              f"U < 2 at {f['share_of_its_false_positives_with_u_below_2']}")
    print(f"wrote {write_json('learn_families_trace', out)}")


if __name__ == "__main__":
    main()
