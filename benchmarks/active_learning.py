"""Oracle runs to accuracy: active learning (AK-MCS, :mod:`uqbrake.learn`) against a Latin hypercube
of the same budget with the same Gaussian-process surrogate, on cases with a known P.

Cases:

* ``hoffmann``: the undamped Hoffmann model of ``experiments/hoffmann_mc.toml`` (mu ~ U(0.1, 0.4),
  k22 ~ U(1.1, 1.3)); exact P = 23/36. Limit states: the coupled pair's invariant, and the raw
  largest growth rate (the baseline that is flat on the stable side). Population 20,000.
* ``oscillator_grid``: the 3x3 friction-oscillator grid (:mod:`oracle.lumped.oscillator_grid`,
  Coulomb, undamped) with mu_c ~ U(0.05, 0.6) and k_c ~ U(0.5, 1.5) MN/m: nine coupling pairs, so
  the least stable pair changes with the inputs; P is the direct MC of the whole population.
  Limit states: the series system over adjacent pairs (``pairs``), the least stable mode's pair
  (``invariant``), the raw growth rate, and one GP per tracked mode family in a series system
  (``families``, the runs tracked together every round).
* ``four_branch``: the series system of four branches (Waarts 2000; Echard, Gayton and Lemaire
  2011, k = 6) in two standard normal inputs; P_f = 4.416e-3 (10^6 direct MC, Echard et al.).
  Population 10^5 (its own MC estimate is reported beside).

Audited variants (``audit K``, :mod:`uqbrake.learn.audit`): the same learner with K of its budget
kept for random runs held out of the fit, which correct its P and give it an interval that does
not rest on the surrogate's error model (Hoffmann's invariant with 10 of 30; the grid's ``pairs``
and ``families`` with 20 of 60; none for the four-branch case, whose P of 4e-3 a few random runs
cannot bound usefully).

For every method and budget: the estimate, its error against the exact value, and the runs it
took to come within (a) the half-width of a 1,000-run direct MC's 95 % interval and (b) 0.01
(Hoffmann, grid) or 10 % (four-branch) of the exact value, staying there. The FE brake with KL
roughness is run by ``uqbrake learn`` against its direct MC store (docs/results/surrogates.md).

Usage: ``python benchmarks/active_learning.py [--cases hoffmann four_branch] [--seeds 3] [--audit K]``; writes
``benchmarks/results/active_learning.json``. Seconds depend on machine load (recorded).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from scipy.special import ndtri
from scipy.stats import qmc

from _common import commit, write_json
from uqbrake.learn.criteria import StopRule, learned_probability
from uqbrake.learn.loop import active_learning, gp_limit_state


def four_branch(x: np.ndarray, k: float = 6.0) -> np.ndarray:
    """Failure where the returned value is > 0 (the negated four-branch performance function)."""
    x1, x2 = x[:, 0], x[:, 1]
    b = np.column_stack([3 + 0.1 * (x1 - x2) ** 2 - (x1 + x2) / np.sqrt(2),
                         3 + 0.1 * (x1 - x2) ** 2 + (x1 + x2) / np.sqrt(2),
                         (x1 - x2) + k / np.sqrt(2), (x2 - x1) + k / np.sqrt(2)])
    return -b.min(axis=1)


def hoffmann_g(theta: np.ndarray, kind: str) -> np.ndarray:
    """The Hoffmann limit state at rows (mu, k22) from its complex eigenvalues."""
    import pandas as pd

    from oracle.cea.solve import solve_cea
    from oracle.lumped.hoffmann import hoffmann_qep
    from uqbrake.learn.margins import realisation_margins

    rows = []
    for i, (mu, k22) in enumerate(theta):
        res = solve_cea(*hoffmann_qep(float(mu), k11=1.0, k12=0.1, k21=0.1, k22=float(k22), k3=1.0), method="dense")
        rows += [{"index": i, "eig_real": lam.real, "eig_imag": lam.imag} for lam in res.eigenvalues]
    return realisation_margins(pd.DataFrame(rows), kind).to_numpy()


def grid_g(theta: np.ndarray, kind: str) -> np.ndarray:
    """The 3x3 friction-oscillator grid's limit state at rows (mu_c, k_c) (Coulomb, undamped)."""
    import pandas as pd

    from oracle.cea.solve import solve_cea
    from oracle.friction import CoulombFriction
    from oracle.lumped import OscillatorGrid, oscillator_grid_qep
    from uqbrake.learn.margins import realisation_margins

    rows = []
    for i, (mu, kc) in enumerate(theta):
        res = solve_cea(*oscillator_grid_qep(CoulombFriction(float(mu)), OscillatorGrid(k_c=float(kc))),
                        method="dense")
        rows += [{"index": i, "eig_real": lam.real, "eig_imag": lam.imag} for lam in res.eigenvalues]
    return realisation_margins(pd.DataFrame(rows), kind).to_numpy()


def grid_components(theta: np.ndarray):
    """``components(runs)`` of the grid's tracked mode families (:mod:`uqbrake.learn.families`): the
    runs' CEAs (computed once each), tracked together every round against the reference that gives
    the fewest families (:func:`uqbrake.learn.families.best_tracking`)."""
    from oracle.cea.solve import solve_cea
    from oracle.friction import CoulombFriction
    from oracle.lumped import OscillatorGrid, oscillator_grid_qep
    from uqbrake.learn.families import family_components, reference_candidates
    from uqbrake.modes.tracking import track_modes

    cea = {}

    def components(runs):
        runs = [int(i) for i in runs]
        for i in runs:
            if i not in cea:
                mu, kc = theta[i]
                cea[i] = solve_cea(*oscillator_grid_qep(CoulombFriction(float(mu)), OscillatorGrid(k_c=float(kc))),
                                   method="dense")
        reals = {i: cea[i] for i in runs}
        fm, _tracking = family_components(lambda ref: track_modes(reals, reference=ref), reference_candidates(runs))
        return fm.reindex(runs).to_numpy(float), [str(c) for c in fm.columns]

    return components


def runs_to(history, exact, tol):
    """Fewest runs from which every later estimate stays within ``tol`` of ``exact`` (None: never)."""
    n_ok = None
    for n, est in history:
        if abs(est.p - exact) <= tol:
            n_ok = n if n_ok is None else n_ok
        else:
            n_ok = None
    return n_ok


def learn_row(seed, res, exact, tol_mc, tol, t0):
    """One learner run's row: the estimate, its error, runs to accuracy and, with an audit, the
    audited estimate and whether each interval holds the exact value."""
    row = {"seed": seed, "n_runs": res.n_runs, "p": res.estimate.p, "error": res.estimate.p - exact,
           "interval": [res.estimate.low, res.estimate.high], "stop": res.stop,
           "runs_to_mc1000": runs_to(res.history, exact, tol_mc), f"runs_to_{tol[0]}": runs_to(res.history, exact,
                                                                                                  tol[1]),
           "seconds": time.perf_counter() - t0}
    if res.audit is not None:
        a = res.audit
        row.update(audit_runs=a.n_audit, audited_p=a.p, audited_error=a.p - exact, audited_interval=[a.low, a.high],
                   audit_misclassified=a.misclassified, audit_consistent=a.consistent,
                   surrogate_interval_holds=bool(res.estimate.low <= exact <= res.estimate.high),
                   audited_interval_holds=bool(a.low <= exact <= a.high))
    return row


def lhs_gp(g_fn, to_space, population, n, rng):
    """P from a GP fitted on an n-point LHS (scrambled, seeded)."""
    U = qmc.LatinHypercube(d=population.shape[1], seed=rng).random(n)
    Xs = to_space(U)
    y = g_fn(Xs)
    m, s = gp_limit_state(Xs, y, rng)(population)
    return learned_probability(m, s)


def case_hoffmann(seeds: int, budget: int = 30, n_pop: int = 20000, audit: int = 10):
    rng = np.random.default_rng(1)
    lo, hi = np.array([0.1, 1.1]), np.array([0.4, 1.3])
    theta = lo + (hi - lo) * rng.random((n_pop, 2))
    exact = 23 / 36
    tol_mc = 1.96 * np.sqrt(exact * (1 - exact) / 1000)
    scale = lambda T: (T - lo) / (hi - lo)  # noqa: E731  (the GP works on the unit square)
    P = scale(theta)
    out = {"exact": exact, "population": n_pop, "mc_1000_half_width": tol_mc, "budget": budget, "methods": {}}
    for kind in ("invariant", "growth"):
        g_all = hoffmann_g(theta, kind)
        if kind == "growth":  # the CEA's own flag: the population's direct MC
            out["population_mc"] = float(np.mean(g_all > 0))
        for k_audit in (0, audit) if kind == "invariant" and audit else (0,):
            rows = []
            for s in range(seeds):
                t0 = time.perf_counter()
                res = active_learning(lambda i, g=g_all: g[i], P, n_initial=6,
                                      rule=StopRule(budget=budget, target=0.002), rng=np.random.default_rng(100 + s),
                                      audit=k_audit)
                rows.append(learn_row(s, res, exact, tol_mc, ("0.01", 0.01), t0))
            out["methods"][f"ak-mcs {kind}" + (f", audit {k_audit}" if k_audit else "")] = rows
        lhs = []
        for n in (10, 20, 30):
            for s in range(seeds):
                e = lhs_gp(lambda U, k=kind: hoffmann_g(lo + (hi - lo) * U, k), lambda U: U, P, n,
                           np.random.default_rng(200 + s))
                lhs.append({"seed": s, "n_runs": n, "p": e.p, "error": e.p - exact, "interval": [e.low, e.high]})
        out["methods"][f"lhs-gp {kind}"] = lhs
    return out


def case_four_branch(seeds: int, budget: int = 200, n_pop: int = 100_000):
    rng = np.random.default_rng(7)
    X = rng.standard_normal((n_pop, 2))
    g_all = four_branch(X)
    exact = 4.416e-3
    tol_mc = 1.96 * np.sqrt(exact * (1 - exact) / 1000)
    out = {"exact": exact, "exact_source": "10^6 direct MC, Echard, Gayton and Lemaire 2011",
           "population": n_pop, "population_mc": float(np.mean(g_all > 0)), "mc_1000_half_width": tol_mc,
           "budget": budget, "methods": {}}
    rows = []
    for s in range(seeds):
        t0 = time.perf_counter()
        res = active_learning(lambda i: g_all[i], X, n_initial=12, rule=StopRule(budget=budget, target=2e-4),
                              rng=np.random.default_rng(300 + s))
        rows.append(learn_row(s, res, exact, tol_mc, ("10pct", 0.1 * exact), t0))
    out["methods"]["ak-mcs"] = rows
    lhs = []
    n_ref = int(np.median([r["n_runs"] for r in rows]))
    for n in sorted({n_ref, 2 * n_ref}):
        for s in range(seeds):
            e = lhs_gp(four_branch, lambda U: ndtri(np.clip(U, 1e-12, 1 - 1e-12)), X, n, np.random.default_rng(400 + s))
            lhs.append({"seed": s, "n_runs": n, "p": e.p, "error": e.p - exact, "interval": [e.low, e.high]})
    out["methods"]["lhs-gp"] = lhs
    return out


#: the grid's input box: mu_c [-] and k_c [N/m]
GRID_LO, GRID_HI = np.array([0.05, 0.5e6]), np.array([0.6, 1.5e6])


def grid_population(n_pop: int) -> tuple:
    """The grid case's seeded population: inputs ``theta`` (n_pop, 2) and their unit-square images."""
    theta = GRID_LO + (GRID_HI - GRID_LO) * np.random.default_rng(11).random((n_pop, 2))
    return theta, (theta - GRID_LO) / (GRID_HI - GRID_LO)


def grid_families_learner(theta, P, g, seed: int, budget: int, audit: int = 0):
    """The grid's per-family learner (one GP per tracked family, the runs' signs the CEA's flag) for
    one seed of the benchmark."""
    return active_learning(lambda i: (g["pairs"][i], g["growth"][i] > 0), P, n_initial=6,
                           rule=StopRule(budget=budget, target=0.005), rng=np.random.default_rng(500 + seed),
                           components=grid_components(theta), audit=audit)


def case_oscillator_grid(seeds: int, budget: int = 60, n_pop: int = 20000, audit: int = 20):
    lo, hi = GRID_LO, GRID_HI
    theta, P = grid_population(n_pop)
    g = {kind: grid_g(theta, kind) for kind in ("pairs", "invariant", "growth")}
    exact = float(np.mean(g["growth"] > 0))  # the population's direct MC (the CEA's own flag)
    tol_mc = 1.96 * np.sqrt(exact * (1 - exact) / 1000)
    out = {"exact": exact, "exact_source": f"direct MC of the whole population ({n_pop})", "population": n_pop,
           "mc_1000_half_width": tol_mc, "budget": budget,
           "sign_agreement": {k: float(np.mean((g[k] > 0) == (g["growth"] > 0))) for k in ("pairs", "invariant")},
           "methods": {}}
    runs = [(kind, 0) for kind in ("pairs", "invariant", "growth", "families")]
    runs += [(kind, audit) for kind in ("pairs", "families")] if audit else []
    for kind, k_audit in runs:
        rows = []
        for s in range(seeds):
            t0 = time.perf_counter()
            if kind == "families":
                res = grid_families_learner(theta, P, g, s, budget, audit=k_audit)
            else:
                res = active_learning(lambda i, gg=g[kind]: gg[i], P, n_initial=6,
                                      rule=StopRule(budget=budget, target=0.005), rng=np.random.default_rng(500 + s),
                                      audit=k_audit)
            rows.append(learn_row(s, res, exact, tol_mc, ("0.01", 0.01), t0))
        out["methods"][f"ak-mcs {kind}" + (f", audit {k_audit}" if k_audit else "")] = rows
    lhs = []
    for n in (20, 60):
        for s in range(seeds):
            e = lhs_gp(lambda U: grid_g(lo + (hi - lo) * U, "pairs"), lambda U: U, P, n,
                       np.random.default_rng(600 + s))
            lhs.append({"seed": s, "n_runs": n, "p": e.p, "error": e.p - exact, "interval": [e.low, e.high]})
    out["methods"]["lhs-gp pairs"] = lhs
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["hoffmann", "four_branch", "oscillator_grid"])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--audit", type=int, default=None,
                    help="audit runs of the audited variants (default 10 for Hoffmann, 20 for the grid; 0: none)")
    args = ap.parse_args(argv)
    payload = {"commit": commit(), "load_average_1min": os.getloadavg()[0], "cases": {}}
    for c in args.cases:
        kw = {} if args.audit is None or c == "four_branch" else {"audit": args.audit}
        r = {"hoffmann": case_hoffmann, "four_branch": case_four_branch,
             "oscillator_grid": case_oscillator_grid}[c](args.seeds, **kw)
        payload["cases"][c] = r
        for name, rows in r["methods"].items():
            for row in rows:
                extra = "".join(f", {k} {row[k]}" for k in ("runs_to_mc1000", "runs_to_0.01", "runs_to_10pct")
                                if k in row)
                if "audited_p" in row:
                    extra += (f"; audited P {row['audited_p']:.4f} [{row['audited_interval'][0]:.4f}, "
                              f"{row['audited_interval'][1]:.4f}], {row['audit_misclassified']} of "
                              f"{row['audit_runs']} misclassified, "
                              f"{'consistent' if row['audit_consistent'] else 'CONTRADICTED'}")
                print(f"{c:11s} {name:26s} seed {row['seed']}: {row['n_runs']:3d} runs, P {row['p']:.5f} "
                      f"(exact {r['exact']:.5f}) [{row['interval'][0]:.5f}, {row['interval'][1]:.5f}]{extra}",
                      flush=True)
    path = write_json("active_learning", payload)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
