"""Recompute chosen realisations of an FE study store on the per-realisation basis and compare.

A study run on a cheaper projection basis (``basis = "static"`` or ``"nominal"``) decides which
modes are unstable with that basis's error. This script takes the realisations of a store where
that decision matters most, recomputes them on the per-realisation basis (the reference of
:func:`oracle.fe.realisation.evaluate`, real modes recomputed for every realisation's stiffness)
with the same parameters and the same seed (so the same roughness), and compares the stored
eigenvalues with the recomputed ones (:func:`benchmarks.nominal_basis_accuracy.compare`: mode
counts, largest frequency and growth-rate differences, whether the unstable sets agree).

Chosen rows: the ``--n-unstable`` records with the largest growth rate of a mode in the band
``--fmin``..``--fmax`` among those where such a mode is unstable, and the ``--n-near`` records whose
largest growth rate in the band is the closest to zero from below (stable, but nearly not).

Usage::

    python -m benchmarks.basis_on_store runs/paper_study_default_static/stores/velocity \\
        --fmin 4300 --fmax 4600 [--n-unstable 3] [--n-near 3]

writes ``benchmarks/results/basis_on_store_<run>_<store>_<basis>.json``. ``--basis`` sets the basis of
the recomputation; the store's own basis must reproduce the stored eigenvalues (a check of the
seeds and parameters).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmarks._common import write_json
from benchmarks.nominal_basis_accuracy import compare
from uqbrake.oracles import build_oracle
from uqbrake.study.spec import load_spec
from uqbrake.run.store import RunStore
from uqbrake.run.threads import pin_blas_threads


def band_growth(rec, fmin: float, fmax: float) -> float:
    """Largest growth rate [1/s] of a record's modes with frequency in [fmin, fmax] Hz (-inf if none)."""
    lam = np.asarray(rec.eigenvalues)
    f = lam.imag / (2 * np.pi)
    sel = (f >= fmin) & (f <= fmax)
    return float(lam.real[sel].max()) if sel.any() else -np.inf


def choose(records, fmin: float, fmax: float, n_unstable: int, n_near: int) -> list:
    """The records to recompute: most unstable in the band first, then the nearest to instability."""
    g = [(band_growth(r, fmin, fmax), r) for r in records if r.status == "done"]
    unst = sorted([x for x in g if x[0] > 0], key=lambda x: -x[0])[:n_unstable]
    near = sorted([x for x in g if np.isfinite(x[0]) and x[0] <= 0], key=lambda x: -x[0])[:n_near]
    return [r for _, r in unst + near]


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store", help="a run store of an fe_brake study")
    ap.add_argument("--fmin", type=float, required=True, help="band of the mode that matters [Hz]")
    ap.add_argument("--fmax", type=float, required=True)
    ap.add_argument("--n-unstable", type=int, default=3)
    ap.add_argument("--n-near", type=int, default=3)
    ap.add_argument("--basis", default="realisation", choices=("realisation", "nominal", "static", "static2"),
                    help="basis of the recomputation (default realisation; the store's own basis reproduces it)")
    args = ap.parse_args(argv)
    if not args.fmin < args.fmax:
        ap.error(f"--fmin must lie below --fmax, got {args.fmin} and {args.fmax}")
    pin_blas_threads(1)
    store = RunStore.read(args.store)
    manifest = json.loads((Path(args.store) / "manifest.json").read_text())
    spec = load_spec(manifest["spec_source"])
    stored = build_oracle(spec)
    if getattr(stored, "basis", None) is None:
        raise SystemExit(f"{args.store}: oracle {spec.oracle.name!r} has no projection basis to compare")
    reference = replace(stored, basis=args.basis)
    chosen = choose(list(store.iter_records()), args.fmin, args.fmax, args.n_unstable, args.n_near)
    rows = []
    for rec in chosen:
        sk = tuple(rec.spawn_key) if rec.attempts == 1 else (*rec.spawn_key, rec.attempts - 1)
        t0 = time.perf_counter()
        ref = reference(rec.params, seed=np.random.SeedSequence(rec.seed_entropy, spawn_key=sk))
        wall = time.perf_counter() - t0
        # a stored record has what compare reads of a result: eigenvalues, unstable, n_modes
        row = {"key": rec.key, "index": int(rec.index), "params": rec.params,
               "band_growth_stored_per_s": band_growth(rec, args.fmin, args.fmax),
               "band_growth_reference_per_s": band_growth(ref, args.fmin, args.fmax),
               **compare(ref, rec), "reference_wall_s": wall, "load_average_1min": os.getloadavg()[0]}
        rows.append(row)
        print(f"row {row['index']}: band growth {row['band_growth_stored_per_s']:.1f} ({stored.basis}) vs "
              f"{row['band_growth_reference_per_s']:.1f} 1/s ({args.basis} basis); {row['n_matched']} modes matched, "
              f"freq {row['max_rel_freq_diff']:.2e}, growth {row['max_growth_diff_per_s']:.3g} 1/s, unstable sets "
              f"agree {row['unstable_sets_agree']} ({wall:.0f} s)", flush=True)
    same_side = [np.sign(r["band_growth_stored_per_s"]) == np.sign(r["band_growth_reference_per_s"]) for r in rows]
    out = {"store": str(args.store), "spec": os.path.relpath(manifest["spec_source"]), "stored_basis": stored.basis,
           "reference_basis": args.basis,
           "band_hz": [args.fmin, args.fmax], "blas_threads": 1, "realisations": rows,
           "band_mode_same_side": int(sum(same_side)), "n": len(rows),
           "unstable_sets_agree": int(sum(r["unstable_sets_agree"] for r in rows)),
           "max_band_growth_diff_per_s": float(max((abs(r["band_growth_stored_per_s"]
                                                        - r["band_growth_reference_per_s"])
                                                    for r in rows), default=0.0))}
    print(f"band mode on the same side of zero in {out['band_mode_same_side']} of {len(rows)}; unstable sets agree "
          f"in {out['unstable_sets_agree']}; largest band growth difference "
          f"{out['max_band_growth_diff_per_s']:.1f} 1/s")
    path = write_json(f"basis_on_store_{Path(args.store).parent.parent.name}_{Path(args.store).name}_{args.basis}", out)
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()
