"""Surrogate speed: PCE fit time per family, evaluations per second, Sobol-from-PCE time.

A smooth multi-output test function stands in for tracked-mode real parts (``m`` families, ``d``
uniform inputs, ``n`` LHS training points); prints and writes
``benchmarks/results/surrogate_speed.json``. Goals: >= 1e6 evaluations/s per family,
Sobol from PCE coefficients <= 10 ms for d <= 10.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from scipy import stats
from scipy.stats import qmc

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_json  # noqa: E402

from surrogates import PCERegressor, sobol_from_coefficients  # noqa: E402
from uqbrake.run.threads import pin_blas_threads  # noqa: E402


def test_function(X: np.ndarray, m: int, seed: int = 0) -> np.ndarray:
    """m smooth outputs of d inputs on [0, 1]^d: random low-order trigonometric mixtures."""
    rng = np.random.default_rng(seed)
    W = rng.normal(size=(X.shape[1], m))
    b = rng.uniform(0, np.pi, m)
    return np.sin(X @ W + b) + 0.1 * (X @ W) ** 2


def main():
    pin_blas_threads(1)
    rows = []
    for d, n, m, deg in [(5, 200, 50, 5), (8, 300, 50, 4), (10, 400, 20, 3)]:
        X = qmc.LatinHypercube(d=d, seed=1).random(n)
        Y = test_function(X, m)
        marg = [stats.uniform(0, 1)] * d
        t0 = time.perf_counter()
        pce = PCERegressor(marg, max_degree=deg, n_bootstrap=0, random_state=0).fit(X, Y)
        t_fit = time.perf_counter() - t0
        Xe = np.random.default_rng(2).uniform(size=(200_000, d))
        t0 = time.perf_counter()
        pce.predict(Xe)
        t_eval = time.perf_counter() - t0
        evals_per_s_family = Xe.shape[0] / t_eval * m  # one design matrix serves all m families
        reps = 200
        t0 = time.perf_counter()
        for _ in range(reps):
            sobol_from_coefficients(pce.coef_, pce.multi_indices_)
        t_sobol = (time.perf_counter() - t0) / reps
        Xt = np.random.default_rng(3).uniform(size=(2000, d))
        Yt = test_function(Xt, m)
        q2 = 1 - ((pce.predict(Xt) - Yt) ** 2).mean(0) / Yt.var(0)
        row = {"d": d, "n_train": n, "n_families": m, "max_degree": deg, "n_terms": int(pce.coef_.shape[0]),
               "fit_s_per_family": t_fit / m, "evals_per_s_per_family": evals_per_s_family,
               "evals_per_s_all_families": Xe.shape[0] / t_eval, "sobol_from_pce_s": t_sobol,
               "holdout_q2_min": float(q2.min()), "holdout_q2_median": float(np.median(q2))}
        rows.append(row)
        print(f"d={d:2d} n={n} m={m}: {row['n_terms']} terms, fit {1e3 * row['fit_s_per_family']:.0f} ms/family, "
              f"{row['evals_per_s_per_family']:.2e} evals/s per family "
              f"({row['evals_per_s_all_families']:.2e} points/s for all {m}), Sobol {1e3 * t_sobol:.2f} ms, "
              f"hold-out Q2 min {row['holdout_q2_min']:.3f}")
    print(f"wrote {write_json('surrogate_speed', {'cases': rows})}")


if __name__ == "__main__":
    main()
