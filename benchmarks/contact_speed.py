"""Seconds of the static contact stage per realisation, per mesh level: the current path against
the one it replaced, both exact.

Per level: build the model, pay the one-off parts (the rotor's condensed stiffness, the pad
block's elimination order), then ``--repeats`` realisations with seeded random lining moduli and
i.i.d. Beta roughness (the oracle-speed sampling). For each realisation:

* **pad condensation**: the pad block factorised once with the pair and bracket DOFs last, the
  condensed stiffness read off the trailing block (``condensed_stiffness(model, lining=...)``),
  against the elimination pad by pad with one solve per pair DOF (``condensed_stiffness(model,
  K_static)``); the relative difference (Frobenius) of the two pad blocks is recorded;
* **active-set iterations**: the pad side solved with the rotor eliminated through its compliance
  (``solve_contact``), against the coupled pad-and-rotor system of twice the size solved by LU
  at every iteration (re-implemented here from the replaced code); the relative difference of
  the normal forces is recorded.

The rotor's condensation (one factorisation of the rotor and one solve per pair DOF) is a one-off
per model; on levels named in ``--stand-in-rotor`` it is replaced by a stiff diagonal rotor of the
same size (the fine mesh's rotor factorisation does not fit this machine's time without CHOLMOD):
the iteration *timings* are then those of dense matrices of the real size, but the forces are not
the brake's and the two paths are compared with each other only.

Usage: ``python benchmarks/contact_speed.py [--levels coarse default] [--repeats 3]
[--stand-in-rotor fine] [--out FILE]``; writes ``benchmarks/results/contact_speed.json``.
Timings depend on machine load: the JSON records the load average at the start of each level, one
BLAS thread, the peak resident memory and the commit.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time
from pathlib import Path

import numpy as np

from _common import commit
from oracle.fe.contact import condensed_stiffness, initial_gaps, pad_elimination, solve_contact, static_blocks
from oracle.fe.model import build_model
from oracle.fe.spec import load_spec
from uqbrake.run.threads import pin_blas_threads


def _sample(rng, n_pairs):
    params = {"E_x": float(10.66e9 * rng.lognormal(0, 0.2)), "E_z": float(2.99e9 * rng.lognormal(0, 0.2)),
              "G_xz": float(2.48e9 * rng.lognormal(0, 0.47))}
    return params, 360e-6 * rng.beta(35.79, 15.39, n_pairs)


def coupled_active_set(model, S, f1, pressure, roughness):
    """The replaced iteration: the coupled (pad, rotor) system of size 2 n_pairs solved by LU each time."""
    pairs = model.pairs
    nc, s = pairs.n, pairs.sign
    g = initial_gaps(roughness, pairs.pad)
    k = model.spec["contact.stiffness_per_area"] * pairs.area
    f = pressure * f1
    active = np.ones(nc, dtype=bool)
    u = np.zeros(2 * nc)
    idx = np.arange(nc)
    for it in range(1, int(model.spec["contact.max_iterations"]) + 1):
        act = active.copy()
        for p in np.unique(pairs.pad):
            sel = np.nonzero(pairs.pad == p)[0]
            if act[sel].sum() < 3:
                approach = s[sel] * (u[sel] - u[nc + sel]) - g[sel]
                act[sel[np.argsort(-approach)[:3]]] = True
        kA = np.where(act, k, 0.0)
        H = S.copy()
        H[idx, idx] += kA
        H[nc + idx, nc + idx] += kA
        H[idx, nc + idx] -= kA
        H[nc + idx, idx] -= kA
        rhs = f.copy()
        rhs[:nc] += kA * g * s
        rhs[nc:] -= kA * g * s
        u = np.linalg.solve(H, rhs)
        pen = s * (u[:nc] - u[nc:]) - g
        new = pen > 0
        if np.array_equal(new, act):
            return np.where(new, k * pen, 0.0), it
        active = new
    raise RuntimeError("the coupled reference did not settle")


def bench_level(level: str, repeats: int, seed: int, stand_in: bool) -> dict:
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    model = build_model(load_spec(None, level=level))
    t_build = time.perf_counter() - t0
    nc = model.pairs.n
    t0 = time.perf_counter()
    if stand_in:
        kmax = float(model.spec["contact.stiffness_per_area"] * model.pairs.area.max())
        model.cache.rotor_schur = np.eye(nc) * 1e3 * kmax
    else:
        condensed_stiffness(model, lining=model.lining_stiffness(10.66e9, 2.99e9, 2.48e9))
    t_rotor = time.perf_counter() - t0
    model.cache.pad_elimination = None
    t0 = time.perf_counter()
    pad_elimination(model)
    t_order = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    pressure = 1.2e6
    rows = []
    for _ in range(repeats):
        p, r = _sample(rng, nc)
        K_lin = model.lining_stiffness(p["E_x"], p["E_z"], p["G_xz"])
        t0 = time.perf_counter()
        S_new, f_new = condensed_stiffness(model, lining=K_lin)
        t_pad_new = time.perf_counter() - t0
        K_static = (model.K_static_fixed + K_lin).tocsr()
        t0 = time.perf_counter()
        S_old, f_old = condensed_stiffness(model, K_static)
        t_pad_old = time.perf_counter() - t0
        st = solve_contact(model, lining=K_lin, pressure=pressure, roughness=r)
        t0 = time.perf_counter()
        N_old, it_old = coupled_active_set(model, S_old, f_old, pressure, r)
        t_it_old = time.perf_counter() - t0
        t_it_new = st.timings["total_s"] - st.timings["condense_s"]
        rows.append({
            "pad_condensation_s": t_pad_new, "pad_condensation_replaced_s": t_pad_old,
            "pad_condensation_rel_diff": float(np.linalg.norm(S_new[:nc, :nc] - S_old[:nc, :nc])
                                               / np.linalg.norm(S_old[:nc, :nc])),
            "iterations_s": t_it_new, "iterations_replaced_s": t_it_old, "iterations": st.iterations,
            "iterations_replaced": it_old, "contact_s": st.timings["total_s"],
            "contact_replaced_s": t_pad_old + t_it_old,
            "normal_force_rel_diff": float(np.linalg.norm(st.normal_force - N_old) / np.linalg.norm(N_old)),
            "contact_fraction": st.contact_fraction,
        })
    keys = ("pad_condensation_s", "pad_condensation_replaced_s", "iterations_s", "iterations_replaced_s",
            "contact_s", "contact_replaced_s")
    b = static_blocks(model)
    return {"level": level, "n_dof": model.n_dof, "contact_pairs": nc, "pad_block_dofs": int(b.pad.size),
            "rotor_stand_in": stand_in, "load_average_1min": load, "build_s": t_build,
            "rotor_condensation_once_s": t_rotor, "pad_elimination_order_once_s": t_order, "repeats": repeats,
            "median": {k: float(np.median([row[k] for row in rows])) for k in keys}, "realisations": rows,
            "peak_rss_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", nargs="+", default=["coarse", "default"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--stand-in-rotor", nargs="*", default=[], metavar="LEVEL",
                    help="levels whose rotor block is a stiff diagonal stand-in (timings only)")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "contact_speed.json"))
    args = ap.parse_args(argv)
    pin_blas_threads(1)
    out = {"machine": {"cpus": os.cpu_count(), "blas_threads": 1}, "commit": commit(), "levels": []}
    for lv in args.levels:
        r = bench_level(lv, args.repeats, args.seed, lv in args.stand_in_rotor)
        out["levels"].append(r)
        m = r["median"]
        worst = max(row["pad_condensation_rel_diff"] for row in r["realisations"])
        tag = " (rotor stand-in)" if r["rotor_stand_in"] else ""
        print(f"{lv:8s} {r['n_dof']:7d} DOF, {r['contact_pairs']} pairs{tag}: "
              f"pad condensation {m['pad_condensation_s']:.2f} s (was {m['pad_condensation_replaced_s']:.2f} s, "
              f"rel. diff <= {worst:.1e}), iterations {m['iterations_s']:.2f} s "
              f"(was {m['iterations_replaced_s']:.2f} s), "
              f"contact {m['contact_s']:.2f} s (was {m['contact_replaced_s']:.2f} s)", flush=True)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
