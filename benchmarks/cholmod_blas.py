"""CHOLMOD's factorisation and block solves on the default mesh, with whichever BLAS it loaded.

Debian's CHOLMOD links ``libblas.so.3``; the system's alternatives point it at the reference
(netlib) BLAS unless OpenBLAS is installed. This script factorises the default mesh's shifted
stiffness ``K - s M`` of one realisation (80,922 DOF) and times solves of 1, 8, 32 and 128
right-hand sides, recording the BLAS library (:func:`oracle.factorize.cholmod_blas`), so that runs
under each library can be set side by side.

Usage: ``python benchmarks/cholmod_blas.py [--threads 1] [--out cholmod_blas_openblas]``; writes
``benchmarks/results/<out>.json``. Switching the library (as root, Debian):
``update-alternatives --set libblas.so.3-x86_64-linux-gnu /usr/lib/x86_64-linux-gnu/blas/libblas.so.3``
(reference) or ``.../openblas-pthread/libblas.so.3`` (OpenBLAS).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from _common import commit, write_json
from oracle.factorize import cholmod_blas, spd_factor
from oracle.fe.model import build_model
from oracle.fe.realisation import realisation_matrices
from oracle.fe.spec import load_spec
from uqbrake.run.threads import pin_blas_threads


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--level", default="default")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="cholmod_blas")
    args = ap.parse_args(argv)
    pin_blas_threads(args.threads)
    load = os.getloadavg()[0]
    model = build_model(load_spec(None, level=args.level))
    rng = np.random.default_rng(0)
    params = {"mu_c": 0.4, "E_x": 10.66e9, "E_z": 2.99e9, "G_xz": 2.48e9}
    mats = realisation_matrices(model, params, 360e-6 * rng.beta(35.79, 15.39, model.pairs.n))
    s = -((2 * np.pi * model.spec["cea.shift"]) ** 2)
    A = (mats["K"] - s * model.M).tocsc()
    blas = cholmod_blas()
    t_fac = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        fac = spd_factor(A, backend="cholmod")
        t_fac.append(time.perf_counter() - t0)
    solves = {}
    for k in (1, 8, 32, 128):
        B = rng.standard_normal((A.shape[0], k))
        ts = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            fac.solve(B)
            ts.append(time.perf_counter() - t0)
        solves[str(k)] = {"s": min(ts), "ms_per_rhs": 1e3 * min(ts) / k}
    print(f"{args.level}: n = {A.shape[0]}, BLAS {blas['library'] if blas else None}: factorisation "
          f"{min(t_fac):.2f} s; solves "
          + ", ".join(f"{k} rhs {v['ms_per_rhs']:.1f} ms/rhs" for k, v in solves.items()))
    path = write_json(args.out, {"commit": commit(), "load_average_1min": load, "blas_threads": args.threads,
                                 "level": args.level, "n_dof": int(A.shape[0]), "cholmod_blas": blas,
                                 "factorisation_s": min(t_fac), "solves": solves})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
