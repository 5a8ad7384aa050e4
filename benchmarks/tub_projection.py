"""Projection CEA converging towards the full-space reference on the TU Berlin brake (4669 DOF).

Prints, and writes ``benchmarks/results/tub_projection.json``: for growing real-mode bases (plain
and with static enrichment), the largest and median relative errors of frequency and real part
over the full-space eigenvalues in 0-``FMAX`` Hz, and how many of the reference's unstable modes
the projection finds. Run: ``python benchmarks/tub_projection.py [--fmax HZ] [--modes 50 100 ...]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import tub_matrices, write_json  # noqa: E402

from oracle.cea import projection_convergence, solve_full  # noqa: E402
from uqbrake.run.threads import pin_blas_threads  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmax", type=float, default=10000.0, help="top of the band [Hz]")
    ap.add_argument("--modes", type=int, nargs="+", default=[50, 100, 200, 400, 800, 1600])
    ap.add_argument("--enrich-max", type=int, default=400,
                    help="largest real-mode basis also run with static enrichment (basis 3x larger)")
    args = ap.parse_args(argv)
    pin_blas_threads(1)
    M, C, K = tub_matrices()
    t0 = time.perf_counter()
    ref = solve_full(M, C, K, fmin=0.0, fmax=args.fmax)
    t_full = time.perf_counter() - t0
    u = ref.unstable
    print(f"full space: {ref.n_modes} eigenvalues in 0-{args.fmax:g} Hz, {int(u.sum())} unstable, "
          f"{t_full:.1f} s, max residual {ref.residuals.max():.1e}")
    for f, s in zip(ref.frequency_hz[u], ref.growth_rate[u], strict=True):
        print(f"   unstable {f:9.2f} Hz  Re = {s:+9.3f} 1/s")
    out = {"model": "TU Berlin brake 4669 DOF at W = 2*pi rad/s", "fmax_hz": args.fmax,
           "full": {"n_eigenvalues": ref.n_modes, "t_solve_s": t_full,
                    "max_residual": float(ref.residuals.max()),
                    "unstable": [{"freq_hz": float(f), "real": float(s)}
                                 for f, s in zip(ref.frequency_hz[u], ref.growth_rate[u], strict=True)]},
           "projection": {}}
    for enrich in (None, "static"):
        label = "plain" if enrich is None else "static_enrichment"
        modes = args.modes if enrich is None else [m for m in args.modes if m <= args.enrich_max]
        t0 = time.perf_counter()
        rows = projection_convergence(M, C, K, modes, reference=ref, fmax=args.fmax, enrich=enrich)
        print(f"\nprojection, {label} ({time.perf_counter() - t0:.0f} s)")
        print(" modes  basis matched  max|df|/f  med|df|/f  max e_re  med e_re  unstable found/ref")
        for r in rows:
            print(f" {r.n_modes:5d} {r.basis_size:6d} {r.n_matched:4d}/{r.n_ref:<4d} {r.max_freq_rel_err:9.2e}"
                  f" {r.median_freq_rel_err:10.2e} {r.max_real_rel_err:9.3f} {r.median_real_rel_err:9.3f}"
                  f"   {r.unstable_found}/{r.unstable_ref}")
        out["projection"][label] = [asdict(r) for r in rows]
    path = write_json("tub_projection", out)
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
