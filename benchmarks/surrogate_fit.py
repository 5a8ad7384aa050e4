"""Surrogate fit times: one family's GP classifier on 2,000 points, and ``uqbrake fit`` on a whole study.

1. **One classifier, 2,000 points**: a logistic model's labels, P[y | x] = sigmoid(4 (x0 + x1/2 - 0.8))
   on U(0, 1)^d (d = 5, the paper study's inputs without roughness latents): scikit-learn's binary
   ``GaussianProcessClassifier`` (the classified surrogate's classifier up to 500 points) against
   :class:`surrogates.gpc_torch.LaplaceGPClassifier` (above), fit times and the mean probability over
   20,000 fresh inputs against the model's exact one.
2. **A whole study** (``--stores``, one run store per law, e.g. the calibrated paper study): the
   joint tracking and statistics, and the surrogates of every family (``pce``) and of the unstable
   families (``classified``), timed apart.

Run: ``python benchmarks/surrogate_fit.py [--stores runs/.../coulomb runs/.../velocity] [--skip-sklearn]``
(writes ``benchmarks/results/surrogate_fit.json``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import commit, write_json  # noqa: E402


def one_classifier(n: int, d: int, skip_sklearn: bool) -> dict:
    from sklearn.exceptions import ConvergenceWarning

    from surrogates.classified import ClassifiedGrowthSurrogate
    from surrogates.gpc_torch import LaplaceGPClassifier

    rng = np.random.default_rng(0)
    X = rng.random((n, d))
    lat = 4.0 * (X[:, 0] + 0.5 * X[:, 1] - 0.8)
    y = rng.random(n) < 1.0 / (1.0 + np.exp(-lat))
    Xt = rng.random((20000, d))
    exact = float(np.mean(1.0 / (1.0 + np.exp(-4.0 * (Xt[:, 0] + 0.5 * Xt[:, 1] - 0.8)))))
    out = {"n": n, "d": d, "p_exact": exact, "load_average_1min": os.getloadavg()[0]}
    t = time.perf_counter()
    me = LaplaceGPClassifier().fit(X, y)
    out["torch_fit_s"] = time.perf_counter() - t
    t = time.perf_counter()
    out["torch_p"] = float(me.probability(Xt).mean())
    out["torch_predict_2e4_s"] = time.perf_counter() - t
    out["torch_lbfgs_iterations"] = int(me.n_iter_)
    if not skip_sklearn:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            t = time.perf_counter()
            sk = ClassifiedGrowthSurrogate(None)._default_classifier(d).fit(X, y)
            out["sklearn_fit_s"] = time.perf_counter() - t
        t = time.perf_counter()
        out["sklearn_p"] = float(sk.predict_proba(Xt)[:, 1].mean())
        out["sklearn_predict_2e4_s"] = time.perf_counter() - t
        theta = np.exp(sk[-1].kernel_.theta)
        out["lml_sklearn"] = float(sk[-1].log_marginal_likelihood_value_)
        out["lml_torch_at_its_own_optimum"] = float(me.log_marginal_likelihood_[0])
        out["lml_torch_at_sklearn_theta"] = float(me.log_marginal_likelihood(theta[1:][None, :], theta[:1])[0])
    return out


def whole_study(stores: list[str]) -> dict:
    from uqbrake.analysis.store_fit import family_surrogate_entries
    from uqbrake.analysis.study import analyze_stores

    out = {"stores": stores, "load_average_1min": os.getloadavg()[0]}
    t = time.perf_counter()
    a = analyze_stores(stores, None, rotor_mn=False)
    out["analysis_s"] = time.perf_counter() - t
    fams = [f["family"] for f in a.summary["families"]]
    unstable = [f["family"] for f in a.summary["families"] if any(p > 0 for p in f["p_unstable"].values())]
    rows = a.tracking.family_rows()
    out["families"], out["unstable_families"], out["laws"] = len(fams), len(unstable), list(a.laws)
    out["realisations"] = {st.law: st.n for st in a.studies}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for kind, which in (("pce", fams), ("classified", unstable)):
            t = time.perf_counter()
            entries, skipped = family_surrogate_entries(a.studies, a.specs, rows, which, surrogate=kind)
            out[kind] = {"seconds": time.perf_counter() - t, "fitted": len(entries), "skipped": len(skipped),
                         "families_asked": len(which)}
    out["uqbrake_fit_pce_s"] = out["analysis_s"] + out["pce"]["seconds"]
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--d", type=int, default=5)
    ap.add_argument("--stores", nargs="*", default=[])
    ap.add_argument("--skip-sklearn", action="store_true")
    args = ap.parse_args(argv)
    from uqbrake.run.threads import pin_blas_threads

    pin_blas_threads(1)
    out = {"commit": commit(), "cpus": os.cpu_count(), "blas_threads": 1}
    out["one_classifier"] = one_classifier(args.n, args.d, args.skip_sklearn)
    print("one classifier", out["one_classifier"], flush=True)
    if args.stores:
        out["whole_study"] = whole_study(args.stores)
        print("whole study", out["whole_study"], flush=True)
    out["goals"] = {"one_classifier_2000_points_s": 20.0, "uqbrake_fit_whole_study_s": 60.0}
    path = write_json("surrogate_fit", out)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
