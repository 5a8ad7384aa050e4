"""Accuracy and cost of the FE oracle's nominal (or static) basis against the per-realisation basis.

For seeded random realisations (friction coefficient, lining moduli, i.i.d. Beta roughness, as in
``oracle_speed.py``) the projection CEA runs twice: on the real modes recomputed for the
realisation's stiffness (``basis="realisation"``, the reference) and on the nominal modes with
static corrections (``basis="nominal"``, :mod:`oracle.fe.ritz`), or with ``--basis static`` on the
model's fixed static basis (:mod:`oracle.fe.static_basis`). Eigenvalues are paired by
:func:`oracle.cea.match_eigenvalues`; the script reports the mode counts, the largest relative
frequency difference, the largest growth-rate difference [1/s] (all modes, and the unstable ones
relative to their growth rate), whether the unstable sets agree, and the seconds of each stage.

Usage: ``python benchmarks/nominal_basis_accuracy.py [--level default] [--n 2] [--basis static]
[--cache FILE]``; writes ``benchmarks/results/nominal_basis_accuracy_<level>.json`` (``static_basis_
accuracy_<level>.json`` for ``--basis static``). ``--cache`` keeps the nominal
modes (the one-off cost, minutes on the default mesh) in a pickle between runs of this script;
the timings of the realisations do not include that cost either way.
"""

from __future__ import annotations

import argparse
import os
import pickle
import time

import numpy as np

from benchmarks._common import write_json
from oracle.cea import match_eigenvalues
from oracle.fe.model import build_model
from oracle.fe.realisation import evaluate
from oracle.fe.spec import load_spec
from uqbrake.run.threads import pin_blas_threads


def _sample(rng, n_pairs):
    params = {"mu_c": float(rng.uniform(0.3, 0.55)), "E_x": float(10.66e9 * rng.lognormal(0, 0.2)),
              "E_z": float(2.99e9 * rng.lognormal(0, 0.2)), "G_xz": float(2.48e9 * rng.lognormal(0, 0.47))}
    return params, 360e-6 * rng.beta(35.79, 15.39, n_pairs)


def compare(a, b) -> dict:
    """Differences of projection results ``b`` against the reference ``a`` (matched eigenvalues)."""
    i, j = match_eigenvalues(a.eigenvalues, b.eigenvalues)
    la, lb = a.eigenvalues[i], b.eigenvalues[j]
    ua = a.unstable[i]
    out = {"n_modes_reference": int(a.n_modes), "n_modes_nominal": int(b.n_modes), "n_matched": int(i.size),
           "max_rel_freq_diff": float(np.max(np.abs(lb.imag / la.imag - 1), initial=0.0)),
           "max_growth_diff_per_s": float(np.max(np.abs(lb.real - la.real), initial=0.0)),
           "unstable_reference": [complex(x).__repr__() for x in la[ua]],
           "unstable_nominal": [complex(x).__repr__() for x in b.eigenvalues[b.unstable]],
           "unstable_sets_agree": bool(np.array_equal(ua, b.unstable[j]) and b.unstable.sum() == a.unstable.sum())}
    if ua.any():
        out["max_rel_growth_diff_unstable"] = float(np.max(np.abs(lb.real[ua] - la.real[ua]) / np.abs(la.real[ua])))
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="default")
    ap.add_argument("--model", default=None, help="brake spec TOML (default: the shipped default_brake.toml)")
    ap.add_argument("--n", type=int, default=2, help="realisations (default 2)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--cache", default=None, help="pickle of the nominal modes, reused between runs")
    ap.add_argument("--basis", default="nominal", choices=("nominal", "static", "static2"), help="the basis compared")
    args = ap.parse_args(argv)
    pin_blas_threads(1)
    model = build_model(load_spec(args.model, level=args.level))
    t0 = time.perf_counter()
    if args.cache and os.path.exists(args.cache):
        with open(args.cache, "rb") as fh:
            model.cache.restore(pickle.load(fh))
    evaluate(model, {}, None, basis="nominal")  # one-off: nominal modes and factor
    if args.basis != "nominal":
        evaluate(model, {}, None, basis=args.basis)  # one-off: the static basis
    t_once = time.perf_counter() - t0
    if args.cache and not os.path.exists(args.cache):
        with open(args.cache, "wb") as fh:
            # a CHOLMOD factor does not pickle: the restored model refactorises once
            pickle.dump(model.cache.portable(), fh)
    rng = np.random.default_rng(args.seed)
    rows = []
    for k in range(args.n):
        p, r = _sample(rng, model.pairs.n)
        load = os.getloadavg()[0]
        b, eb = evaluate(model, p, r, basis=args.basis)
        a, ea = evaluate(model, p, r, basis="realisation")
        row = {"realisation": k, "params": p, "load_average_1min": load, **compare(a, b),
               "nominal_timings_s": eb["timings"], "reference_timings_s": ea["timings"],
               "ritz_space": b.diagnostics["basis"].get("ritz_space", b.diagnostics["basis"].get("static_basis")),
               "basis_size": b.diagnostics["basis_size"]}
        rows.append(row)
        print(f"realisation {k}: {row['n_modes_nominal']}/{row['n_modes_reference']} modes, "
              f"freq {row['max_rel_freq_diff']:.2e}, growth {row['max_growth_diff_per_s']:.3g} 1/s, "
              f"unstable agree {row['unstable_sets_agree']}; {args.basis} {eb['timings']['total_s']:.1f} s "
              f"(eigen {eb['timings']['eigen_s']:.1f} s) vs reference {ea['timings']['total_s']:.1f} s", flush=True)
    out = {"level": args.level, "basis": args.basis, "n_dof": int(model.n_dof), "one_off_s": t_once, "blas_threads": 1,
           "cpus": os.cpu_count(), "realisations": rows,
           "median_nominal_total_s": float(np.median([r["nominal_timings_s"]["total_s"] for r in rows])),
           "median_reference_total_s": float(np.median([r["reference_timings_s"]["total_s"] for r in rows]))}
    path = write_json(f"{args.basis}_basis_accuracy_{args.level}", out)
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()
