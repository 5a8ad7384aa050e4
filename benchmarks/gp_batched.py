"""Batched torch GP against a loop of scikit-learn GP fits, all outputs of one design.

m outputs (default 20) of a smooth d = 5 toy model (sines of random projections plus 1 % noise)
on n LHS points (100 and 200): fit time of :class:`surrogates.GPRegressor` (one scikit-learn
fit per output) and of :class:`surrogates.BatchedGPRegressor` (one torch batch, L-BFGS), both
with the same number of optimiser starts; log-likelihood gap at the optima; prediction error
and predict time on 10^4 held-out points. BLAS and torch are pinned to one thread. Prints and
writes ``benchmarks/results/gp_batched.json``.

Run: ``python benchmarks/gp_batched.py [--m 20] [--n 100 200] [--starts 2]``
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.stats import qmc

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_json  # noqa: E402


def toy(X, W):
    return np.sin(X @ W) + 0.5 * np.cos(2 * X @ W[::-1])


def run_case(n, m, d, starts, seed):
    from surrogates import BatchedGPRegressor, GPRegressor

    rng = np.random.default_rng(seed)
    W = rng.standard_normal((d, m))
    X = qmc.LatinHypercube(d=d, seed=seed).random(n)
    Y = toy(X, W) + 0.01 * rng.standard_normal((n, m))
    Xt = rng.random((10_000, d))
    Yt = toy(Xt, W)
    out = {"n": n, "m": m, "d": d, "starts": starts}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scikit-learn bound warnings
        t0 = time.perf_counter()
        sk = GPRegressor(n_restarts_optimizer=starts - 1, random_state=seed).fit(X, Y)
        out["sklearn_fit_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    bt = BatchedGPRegressor(n_restarts=starts - 1, random_state=seed).fit(X, Y)
    out["torch_fit_s"] = time.perf_counter() - t0
    out["torch_lbfgs_iterations"] = bt.n_iter_
    gap = bt.log_marginal_likelihood_ - sk.log_marginal_likelihood_
    out["lml_torch_minus_sklearn"] = {"min": float(gap.min()), "median": float(np.median(gap)),
                                      "max": float(gap.max())}
    for name, model in (("sklearn", sk), ("torch", bt)):
        t0 = time.perf_counter()
        mean, _ = model.predict(Xt, return_std=True)
        out[f"{name}_predict_1e4_s"] = time.perf_counter() - t0
        rel = np.sqrt(np.mean((mean - Yt) ** 2, axis=0)) / Yt.std(axis=0)
        out[f"{name}_rel_rmse_median"] = float(np.median(rel))
    out["speedup_fit"] = out["sklearn_fit_s"] / out["torch_fit_s"]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--m", type=int, default=20)
    ap.add_argument("--d", type=int, default=5)
    ap.add_argument("--n", type=int, nargs="+", default=[100, 200])
    ap.add_argument("--starts", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    import torch

    from uqbrake.run.threads import pin_blas_threads

    pin_blas_threads(1)
    torch.set_num_threads(1)
    cases = []
    for n in args.n:
        c = run_case(n, args.m, args.d, args.starts, args.seed)
        cases.append(c)
        print(f"n={n:4d} m={c['m']} d={c['d']} starts={c['starts']}: sklearn loop {c['sklearn_fit_s']:.2f} s, "
              f"torch batch {c['torch_fit_s']:.2f} s (x{c['speedup_fit']:.2f}, {c['torch_lbfgs_iterations']} "
              f"L-BFGS it.), LML gap torch-sklearn min/median/max "
              f"{c['lml_torch_minus_sklearn']['min']:+.3f}/{c['lml_torch_minus_sklearn']['median']:+.3f}/"
              f"{c['lml_torch_minus_sklearn']['max']:+.3f}, rel. RMSE {c['sklearn_rel_rmse_median']:.2e} / "
              f"{c['torch_rel_rmse_median']:.2e}, predict 1e4 pts {c['sklearn_predict_1e4_s']:.2f} / "
              f"{c['torch_predict_1e4_s']:.2f} s")
    import os

    load = os.getloadavg()[0]
    print(f"1-min load average at the end: {load:.2f} (on {os.cpu_count()} cores)")
    path = write_json("gp_batched", {"threads": 1, "torch": torch.__version__, "device": "cpu", "cases": cases,
                                     "load_average_1min": load, "cpu_count": os.cpu_count(),
                                     "note": "shared 2-core machine with other jobs running: timings are noisy"})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
