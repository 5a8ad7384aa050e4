"""PCE bases compared on the same training sets: Legendre/Hermite polynomials of the
iso-probabilistic germ against polynomials orthonormal to each input's own distribution
(three-term recurrence, :mod:`surrogates.recurrence`).

Cases:

* ``analytic``: a quadratic of the paper's marginals (truncated Cauchy friction, two lognormal
  moduli), 80 Monte Carlo training points; the test error on 20,000 fresh points and P[y > 0.9]
  against its Monte Carlo value on 10^6 points.
* ``store DIR``: every tracked family of a run store (``uqbrake fit`` with ``--pce-basis`` each way,
  ``--unstable-only``): leave-one-out Q2 and P[unstable] of each basis beside the store's direct
  Monte Carlo occurrence. Given a second store (``--mc DIR``, same inputs, another seed), the
  families are tracked jointly and P is compared with that store's occurrence instead.

The winner per case is the larger Q2 (``uqbrake fit --pce-basis best`` keeps it per family).

Usage: ``python benchmarks/pce_bases.py [--store DIR] [--name NAME]``; writes
``benchmarks/results/pce_bases.json``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from _common import commit, write_json


def case_analytic(seed: int = 1) -> dict:
    from surrogates.germ import as_input_map
    from surrogates.pce import PCERegressor
    from uqbrake.inputs.distributions import LogNormal, TruncatedCauchy

    marg = [TruncatedCauchy(loc=0.39, scale=0.034, low=0.30, high=0.55), LogNormal(mean=2.99e9, cv=0.2),
            LogNormal(mean=2.48e9, cv=0.47)]
    im = as_input_map(marg)

    def f(X):
        return X[:, 0] * X[:, 1] / 1e9 + (X[:, 2] / 1e9) ** 2 - 0.5 * X[:, 0]

    X, Xt, Xp = im.sample(80, seed=seed), im.sample(20000, seed=seed + 1), im.sample(10**6, seed=seed + 2)
    t = 7.0
    p_mc = float(np.mean(f(Xp) > t))
    out = {"n_train": 80, "threshold": t, "p_mc_1e6": p_mc, "bases": {}}
    for basis in ("isoprobabilistic", "native"):
        t0 = time.perf_counter()
        pce = PCERegressor(marg, max_degree=5, n_bootstrap=0, basis=basis, random_state=0).fit(X, f(X))
        out["bases"][basis] = {
            "q2_loo": float(1 - pce.loo_error_[0]), "degree": int(pce.degree_[0]),
            "test_rel_rmse": float(np.sqrt(np.mean((pce.predict(Xt) - f(Xt)) ** 2)) / np.std(f(Xt))),
            "p": float(np.mean(pce.predict(Xp) > t)), "fit_s": time.perf_counter() - t0}
    out["winner"] = max(out["bases"], key=lambda b: out["bases"][b]["q2_loo"])
    return out


def case_store(store: str) -> dict:
    from uqbrake.analysis.store_fit import fit_store_surrogates

    res = {}
    for basis in ("isoprobabilistic", "native"):
        t0 = time.perf_counter()
        r = fit_store_surrogates([store], surrogate="pce", unstable_only=True, pce_basis=basis, seed=0)
        res[basis] = ({(e["family"], e["law"]): e for e in r["families"]}, time.perf_counter() - t0)
    rows = []
    for key, e_iso in res["isoprobabilistic"][0].items():
        e_nat = res["native"][0].get(key)
        if e_nat is None:
            continue
        rows.append({"family": key[0], "law": key[1], "n_train": e_iso["n_train"], "p_direct": e_iso["p_unstable"],
                     "q2_iso": e_iso["q2_loo"], "q2_native": e_nat["q2_loo"],
                     "p_iso": e_iso["p_unstable_surrogate"], "p_native": e_nat["p_unstable_surrogate"],
                     "ci_iso": e_iso["p_ci_surrogate"], "ci_native": e_nat["p_ci_surrogate"],
                     "degree_iso": e_iso["degree"], "degree_native": e_nat["degree"]})
    rows.sort(key=lambda r: -r["p_direct"])
    wins = sum(r["q2_native"] > r["q2_iso"] for r in rows)
    return {"store": store, "families": rows, "native_wins": wins, "iso_wins": len(rows) - wins,
            "fit_s": {b: res[b][1] for b in res}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", action="append", default=[], metavar="DIR", help="run store(s) to compare on")
    ap.add_argument("--name", action="append", default=[], help="a name per --store (default its folder)")
    args = ap.parse_args(argv)
    payload = {"commit": commit(), "load_average_1min": os.getloadavg()[0], "cases": {}}
    a = case_analytic()
    payload["cases"]["analytic"] = a
    for b, r in a["bases"].items():
        print(f"analytic {b:16s}: Q2 {r['q2_loo']:.6f}, degree {r['degree']}, test error {r['test_rel_rmse']:.2e}, "
              f"P {r['p']:.5f} (MC {a['p_mc_1e6']:.5f})", flush=True)
    names = args.name + [os.path.basename(os.path.normpath(s)) for s in args.store[len(args.name):]]
    for store, name in zip(args.store, names, strict=True):
        r = case_store(store)
        payload["cases"][name] = r
        for row in r["families"][:12]:
            print(f"{name} family {row['family']:4d}: P direct {row['p_direct']:.3f}; Q2 iso {row['q2_iso']:.3f} "
                  f"native {row['q2_native']:.3f}; P iso {row['p_iso']:.3f} native {row['p_native']:.3f}", flush=True)
        print(f"{name}: native basis has the larger Q2 in {r['native_wins']} of {len(r['families'])} families",
              flush=True)
    path = write_json("pce_bases", payload)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
