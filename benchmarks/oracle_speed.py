"""Seconds per realisation of the FE brake oracle, per mesh level, and the factorisation floor.

For each level: build the model once (mesh + assembly), run one warm-up realisation (it pays the
one-off costs: the rotor's condensed contact stiffness and the nominal basis-size estimate), then
``--repeats`` realisations with seeded random lining moduli, friction coefficient and i.i.d. Beta
roughness, and report the median of each stage (assembly = lining combination + coupling
matrices, contact, eigen = real modes + projected solve, total). The floor is one sparse
factorisation (CHOLMOD when installed) of the same shifted stiffness ``K - s M``.

With ``--basis static`` the warm-up also builds the model's fixed static basis
(:mod:`oracle.fe.static_basis`); its build time is recorded separately (``static_basis``), as are
the nominal modes' solver figures (``nominal_modes``: block Lanczos solves, restarts, seconds).
``--blas-threads`` sets the BLAS pool of the timed realisations (default 1, as a study worker runs;
2 uses both cores for one realisation); ``--warmup-blas-threads`` that of the build and the one-off
warm-up (default the same), which on the fine mesh is mostly large dense products.

Usage: ``python benchmarks/oracle_speed.py [--levels coarse default] [--repeats 3] [--basis static]
[--blas-threads 2] [--calliper fe] [--out FILE] [--trace-every SECONDS]``; writes
``benchmarks/results/oracle_speed.json`` by default.
Timings depend on machine load: the JSON records the load average at the start of each level and
the process's peak resident memory (``peak_rss_gib``, cumulative over the levels of one run, counting
the pages of memory-mapped files it touched) and the peak of the memory it holds itself
(``peak_anon_gib``, per level, sampled every second).
"""

from __future__ import annotations

import argparse
import faulthandler
import json
import os
import platform
import resource
import sys
import time
from pathlib import Path

import numpy as np

from _common import AnonMemoryPeak, commit
from oracle.factorize import spd_factor
from oracle.fe.model import build_model
from oracle.fe.rotor_material import ring_material_D
from oracle.fe.realisation import evaluate, realisation_matrices
from oracle.fe.spec import load_spec
from uqbrake.run.threads import pin_blas_threads


def _sample(rng, n_pairs):
    params = {"mu_c": float(rng.uniform(0.3, 0.55)), "E_x": float(10.66e9 * rng.lognormal(0, 0.2)),
              "E_z": float(2.99e9 * rng.lognormal(0, 0.2)), "G_xz": float(2.48e9 * rng.lognormal(0, 0.47))}
    return params, 360e-6 * rng.beta(35.79, 15.39, n_pairs)


def bench_level(level: str, repeats: int, seed: int, basis: str = "realisation", blas_threads: int = 1,
                warmup_blas_threads: int | None = None, model_path: str | None = None,
                calliper: str | None = None, mem: AnonMemoryPeak | None = None) -> dict:
    load = os.getloadavg()[0]
    head = commit()  # the code measured: HEAD when the level starts
    pin_blas_threads(warmup_blas_threads or blas_threads)
    t0 = time.perf_counter()
    spec = load_spec(model_path, level=level)
    if calliper is not None:
        spec = spec.replace(choices={"calliper.model": calliper})
    model = build_model(spec)
    t_build = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    p, r = _sample(rng, model.pairs.n)
    t0 = time.perf_counter()
    _res, ex = evaluate(model, p, r, basis=basis)
    t_warm = time.perf_counter() - t0
    warm_timings = dict(ex["timings"])
    extra = {}
    if basis in ("static", "static2"):
        from oracle.fe.realisation import ENRICH, ENRICH_SECOND, static_basis

        extra["static_basis"] = dict(static_basis(model,
                                                  enrich=ENRICH_SECOND if basis == "static2" else ENRICH).diagnostics)
    # the nominal modes of the warm-up (block Lanczos: solves, restarts, residuals, seconds)
    nominal = [ns.modes for ns in model.cache.nominal_solve.values()]
    if nominal:
        extra["nominal_modes"] = {"n_modes": int(nominal[0].n_modes),
                                  **{k: v for k, v in nominal[0].diagnostics.items()
                                     if isinstance(v, (int, float, str, bool))}}
    pin_blas_threads(blas_threads)  # the timed realisations run as a study worker does
    rows = []
    for _ in range(repeats):
        p, r = _sample(rng, model.pairs.n)
        res, ex = evaluate(model, p, r, basis=basis)
        rows.append({**ex["timings"], "n_modes_band": res.n_modes, "basis_size": res.diagnostics["basis_size"],
                     "contact_fraction": ex["contact"].contact_fraction,
                     "contact_iterations": ex["contact"].iterations})
    # what a study worker holds at most: the warm-up and the realisations, before the floor's own factor
    peak_study = None if mem is None else mem.peak_gib
    mats = realisation_matrices(model, p, r)
    s = -((2 * np.pi * model.spec["cea.shift"]) ** 2)
    A = (mats["K"] - s * model.M).tocsc()
    t0 = time.perf_counter()
    fac = spd_factor(A)
    t_fac = time.perf_counter() - t0
    med = {k: float(np.median([row[k] for row in rows])) for k in ("assembly_s", "contact_s", "eigen_s", "total_s")}
    return {
        "level": level, "spec": Path(spec.source).name, "ring_cheek_thickness_m": spec["rotor.cheek_thickness"],
        "ring_material_cylindrically_orthotropic": ring_material_D(spec)[1],
        "calliper_model": spec.choice("calliper.model"), "commit": head,
        "basis": basis, "n_dof": model.n_dof, "contact_pairs": model.pairs.n, "load_average_1min": load,
        "build_s": t_build, "warmup_realisation_s": t_warm, "warmup_timings": warm_timings, "repeats": repeats,
        "blas_threads": blas_threads, "warmup_blas_threads": warmup_blas_threads or blas_threads, "median": med,
        "realisations": rows, "peak_anon_gib_warmup_and_realisations": peak_study,
        "factorisation_floor_s": t_fac, "factorisation_backend": fac.backend, **extra,
        # the process's peak resident memory so far (includes earlier levels of the same run)
        "peak_rss_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", nargs="+", default=["coarse", "default"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--basis", choices=("realisation", "nominal", "static", "static2"), default="realisation",
                    help="projection basis of evaluate (nominal: computed once, corrected per realisation)")
    ap.add_argument("--blas-threads", type=int, default=1, help="BLAS threads of the timed realisations")
    ap.add_argument("--warmup-blas-threads", type=int, default=None,
                    help="BLAS threads of the model build and the one-off warm-up (default: --blas-threads)")
    ap.add_argument("--model", default=None, help="brake spec TOML (default: the shipped default_brake.toml)")
    ap.add_argument("--calliper", choices=("rigid", "fe"), default=None,
                    help="calliper.model of the spec: rigid bodies or the FE calliper and bracket "
                         "(default: the spec's)")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "oracle_speed.json"))
    ap.add_argument("--trace-every", type=float, default=0.0,
                    help="dump the Python stack to stderr every this many seconds (0: never), to follow long runs")
    args = ap.parse_args(argv)
    if args.trace_every > 0:
        faulthandler.dump_traceback_later(args.trace_every, repeat=True, file=sys.stderr)
    pin_blas_threads(args.blas_threads)
    out = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "blas_threads": args.blas_threads},
           "levels": []}
    for lv in args.levels:
        with AnonMemoryPeak() as mem:
            r = bench_level(lv, args.repeats, args.seed, args.basis, args.blas_threads, args.warmup_blas_threads,
                            args.model, args.calliper, mem)
        # the memory the process itself held (ru_maxrss also counts pages of mapped files)
        r["peak_anon_gib"] = mem.peak_gib
        out["levels"].append(r)
        m = r["median"]
        print(f"{lv:8s} {r['n_dof']:7d} DOF  build {r['build_s']:.1f} s  warm-up {r['warmup_realisation_s']:.1f} s  "
              f"per realisation: assembly {m['assembly_s']:.2f} s, contact {m['contact_s']:.2f} s, "
              f"eigen {m['eigen_s']:.1f} s, total {m['total_s']:.1f} s  "
              f"(one factorisation {r['factorisation_floor_s']:.2f} s)",
              flush=True)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
