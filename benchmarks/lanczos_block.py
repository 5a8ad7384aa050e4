"""Block size of the nominal modes' block Lanczos: solves, restarts and seconds per block size.

A sparse solve with ``b`` right-hand sides reads the whole CHOLMOD factor once, so small blocks
pay that read many times (on the fine mesh, 640 solves in blocks of 16 took 450 s of the warm-up
while 2,795 in blocks of 128 took 367 s, ``oracle_speed_static_fine_1148d82.json``); larger
blocks need more vectors for the same modes. For one mesh level this script factorises the
nominal shifted stiffness once and runs :func:`oracle.cea.block_modes.modes_below` for each block
size on it, in one process one after the other, and records each run's solves, restarts,
residuals and seconds, and how far its frequencies are from the first run's.

Usage: ``python benchmarks/lanczos_block.py --level fine --blocks 16 32 64 [--threads 2]``;
writes ``benchmarks/results/lanczos_block_<level>.json``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from _common import AnonMemoryPeak, commit, write_json
from oracle.cea.block_modes import modes_below
from oracle.cea.realmodes import shifted_factor
from oracle.fe import build_model, load_spec
from oracle.fe.realisation import realisation_matrices
from uqbrake.run.threads import pin_blas_threads


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="default")
    ap.add_argument("--blocks", type=int, nargs="+", default=[16, 32, 64])
    ap.add_argument("--threads", type=int, default=2, help="BLAS threads (the warm-up's)")
    ap.add_argument("--out", default=None, help="JSON name (default lanczos_block_<level>)")
    args = ap.parse_args(argv)
    pin_blas_threads(args.threads)
    head, load = commit(), os.getloadavg()[0]
    with AnonMemoryPeak() as mem:
        t0 = time.perf_counter()
        model = build_model(load_spec(level=args.level))
        t_build = time.perf_counter() - t0
        spec = model.spec
        fcut, shift = spec["cea.cutoff_factor"] * spec["cea.fmax"], spec["cea.shift"]
        K = realisation_matrices(model, {}, None)["K"]
        t0 = time.perf_counter()
        factor = shifted_factor(K, model.M, shift)
        t_factor = time.perf_counter() - t0
        print(f"{args.level}: {model.n_dof} DOF, build {t_build:.1f} s, factorisation {t_factor:.1f} s")
        runs, ref = [], None
        for b in args.blocks:
            t0 = time.perf_counter()
            basis = modes_below(K, model.M, fcut, shift_hz=shift, factor=factor, block=b)
            dt = time.perf_counter() - t0
            f = basis.frequency_hz[basis.frequency_hz <= fcut]
            ref = f if ref is None else ref
            dev = float(np.max(np.abs(f - ref) / ref)) if f.size == ref.size else None
            d = basis.diagnostics
            runs.append({"block": b, "seconds": dt, "n_solves": int(d["n_solves"]), "n_restarts": int(d["n_restarts"]),
                         "n_modes_below_cut": int(f.size), "max_residual": float(d["max_residual"]),
                         "max_true_residual": float(d["max_true_residual"]),
                         "max_rel_freq_diff_to_first": dev, "space": int(d["space"])})
            print(f"block {b:3d}: {dt:7.1f} s, {d['n_solves']} solves, {d['n_restarts']} restarts, "
                  f"{f.size} modes below {fcut:.0f} Hz, frequencies vs first block {dev}")
    path = write_json(args.out or f"lanczos_block_{args.level}", {
        "commit": head, "load_average_1min": load, "level": args.level, "n_dof": int(model.n_dof),
        "blas_threads": args.threads, "fcut_hz": float(fcut), "shift_hz": float(shift), "build_s": t_build,
        "factorisation_s": t_factor, "runs": runs, "peak_anon_gib": mem.peak_gib})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
