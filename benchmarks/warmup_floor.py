"""The dense floor of the out-of-core static-basis warm-up: its products' flops at this machine's BLAS rate.

The out-of-core build (:mod:`oracle.fe.static_ooc`) spends its time outside the sparse solves in
dense products: the projection of the nominal modes out of the solves, the Gram of the atoms
``[Phi, M Phi, K0 Phi, S, MS]`` per row block, the reduced forms' ``N^2``-sized algebra with the
rows at ``P`` (the basis ``T = [Phi, S] W_hat`` is kept as its factors, not formed:
:mod:`oracle.fe.combined_basis`). Their flop counts follow from the sizes a
benchmark recorded (``n`` DOFs, ``m`` nominal modes, ``c`` corrections, ``r`` kept, ``N = m + r``,
``p`` lining and pair DOFs); this script measures the machine's rate for each kind of product at
those shapes (row blocks of ``--row-block`` rows, BLAS threads as the warm-up ran) and prints, per
stage, the time the products alone would take next to the time the benchmark measured.

Usage: ``python benchmarks/warmup_floor.py --from benchmarks/results/oracle_speed_static_fine.json
[--threads 2] [--out warmup_floor_fine]``; writes ``benchmarks/results/<out>.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from _common import commit, write_json
from oracle.fe.model import ENERGY_GROUPS
from uqbrake.run.threads import pin_blas_threads


def _rate(fn, flops: float, repeats: int = 3) -> float:
    """Best-of-``repeats`` flop rate [flop/s] of ``fn``."""
    fn()  # warm
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return flops / best


def rates(b: int, N: int, c: int, m: int, rng) -> dict:
    """Measured rates [flop/s] of the build's products at its shapes (row blocks of ``b`` rows)."""
    w = 3 * m + 2 * c
    Ut = rng.standard_normal((w, b))
    Phi = rng.standard_normal((b, m))
    S = np.asfortranarray(rng.standard_normal((b, c)))
    G = rng.standard_normal((m + c, m + c))
    C = rng.standard_normal((m + c, N))
    return {
        "syrk_atoms": _rate(lambda: Ut @ Ut.T, 1.0 * b * w * w),
        "gemm_project": _rate(lambda: Phi @ (Phi.T @ S), 4.0 * b * m * c),
        "gemm_small": _rate(lambda: C.T @ (G @ C), 2.0 * (m + c) ** 2 * N + 2.0 * (m + c) * N * N),
    }


def stage_flops(n: int, m: int, c: int, r: int, p: int, n_groups: int) -> dict:
    """Dense flops per stage of the out-of-core build and the rate kind each runs at."""
    N = m + r
    w = 3 * m + 2 * c
    a, k = m + c, 2 * m + 2 * c  # atoms of T' and MT' (each), of K_0T'

    def quad(x, y):  # C_x^T G C_y over the atoms each uses
        return 2.0 * x * y * N + 2.0 * x * N * N

    forms = (quad(a, a) * (3 + n_groups - 1) + quad(a, k) * 2 + quad(k, k)  # Gt, H_MM, H_TT, groups; K0, H_MK; H_KK
             + 6.0 * p * c * r)  # the rows at P (F's products there are sparse: left out)
    return {
        "solves (projection of the nominal modes, twice)": (8.0 * n * m * c, "gemm_project"),
        "Gram of the atoms [Phi, M Phi, K0 Phi, S, MS] (syrk per group)": (1.0 * n * w * w, "syrk_atoms"),
        "reduced forms (N^2 algebra, rows at P)": (forms, "gemm_small"),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from", dest="src", required=True, help="an oracle_speed.py JSON with a static basis")
    ap.add_argument("--threads", type=int, default=2, help="BLAS threads (the warm-up's)")
    ap.add_argument("--row-block", type=int, default=8192)
    ap.add_argument("--out", default="warmup_floor_fine")
    args = ap.parse_args(argv)
    pin_blas_threads(args.threads)
    level = json.load(open(args.src))["levels"][0]
    sb = level["static_basis"]
    n, c, r, p = int(level["n_dof"]), int(sb["n_corrections"]), int(sb["n_attachment"]), int(sb["p"])
    N = int(sb["basis_size"])
    m = N - r
    rng = np.random.default_rng(0)
    rate = rates(args.row_block, N, c, m, rng)
    stages = {}
    for name, (fl, kind) in stage_flops(n, m, c, r, p, len(ENERGY_GROUPS)).items():
        stages[name] = {"gflop": fl / 1e9, "rate_gflop_s": rate[kind] / 1e9, "floor_s": fl / rate[kind]}
        print(f"{name:50s} {fl / 1e12:7.2f} Tflop at {rate[kind] / 1e9:5.1f} Gflop/s: {fl / rate[kind]:7.1f} s")
    total = sum(s["floor_s"] for s in stages.values())
    measured = {k: sb.get(k) for k in ("t_solves_s", "t_gram_s", "t_forms_s")}
    print(f"dense products alone: {total:.0f} s; measured stages [s]: "
          + ", ".join(f"{k} {v:.0f}" for k, v in measured.items() if v is not None))
    path = write_json(args.out, {
        "commit": commit(), "source": os.path.relpath(args.src), "load_average_1min": os.getloadavg()[0],
        "blas_threads": args.threads, "row_block": args.row_block,
        "sizes": {"n": n, "m": m, "n_corrections": c, "n_attachment": r, "N": N, "p": p},
        "rates_gflop_s": {k: v / 1e9 for k, v in rate.items()}, "stages": stages,
        "dense_floor_s": total, "measured_stage_s": measured,
    })
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
