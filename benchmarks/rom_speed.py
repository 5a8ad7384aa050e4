"""Reduced-order FE brake oracle (oracle.rom) against the full-space oracle on held-out samples.

Model: the FE brake at ``--level`` (default coarse) with Rayleigh damping (the full-space solver
needs a sparse C) and Coulomb friction, flat lining, band ``--fmin``..``--fmax``. Inputs as in
``benchmarks/oracle_speed.py``: mu_c ~ U(0.30, 0.55), E_x, E_z ~ nominal x LogN(0, 0.2),
G_xz ~ nominal x LogN(0, 0.47); ``--mu-min``/``--mu-max`` widen or move the friction range
(default 0.30, 0.55, as above; the default brake's 7.46 kHz pair is unstable already at
mu_c = 0.30 with nominal moduli, so a lower ``--mu-min`` gives held-out samples on both sides of
its threshold). Training points: a seeded Latin hypercube on the 2 %..98 %
quantile box of those inputs; held-out points: independent seeded samples of the distributions.
The basis holds right and left eigenvectors of the training points (``--right-only``: right only)
in a band 5 % wider than the reported one (``--train-margin``), and the nominal frictionless real
modes below that band (:func:`oracle.rom.modes_below`).

For each held-out sample: ROM seconds (reduced solve + full-space residuals from the offline
reduced forms of :mod:`oracle.rom.residual`, shapes lifted at the observation DOFs), the same with
explicitly formed residuals (``residual="explicit"``) and how far its backward errors are from the
reduced ones, full-space seconds
(``solve_full``), frequency errors, real-part errors (relative to |Re| for modes the full solver
calls unstable), backward-error indicator and first-order error bound of the ROM; then the
oracle with fallback and enrichment run over the same samples (its full solves are the cached
reference ones), and the instability occurrence per mode family (families = modes of the nominal
full solution, paired by the Hungarian method) from ROM vs full.

The error control (:mod:`oracle.rom.online`): per sample, whether the second-order error estimate
covers the true error of every band mode, whether some possibly unstable mode's real part is off by
more than the tolerance (5 % of max(|Re|, 1e-4 |lambda|)) and whether the control accepted the
sample (none of those may be accepted) and, if not, why (``"rejection"``, from
:meth:`oracle.rom.RomOracle.rejection`); the mean seconds per realisation counting each rejected
sample's full solve.

Usage: ``python benchmarks/rom_speed.py [--n-train 6] [--n-test 6] [--level default] [--fmin F1 --fmax F2]
[--mu-min 0.30 --mu-max 0.55] [--out NAME]``; writes ``benchmarks/results/rom_speed.json`` (or ``NAME.json``).
``benchmarks/results/rom_speed_default_unstable_scaled.json`` is the default mesh in a band holding an
unstable family with the current error control (the command is in its ``"command"`` entry;
``rom_speed_default_unstable.json`` and ``..._loofix.json`` the same before the scaled estimator and the
round-off floor of the leave-one-out). Ratios of estimates to true errors leave out pairs closer than
:data:`oracle.rom.LOO_NOISE_FLOOR` (the reference's round-off; counted in
``n_pairs_at_reference_round_off``); every pair's numbers are in the sample's ``"modes"``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
from scipy.stats import lognorm, qmc

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import write_json  # noqa: E402

from oracle.cea import match_eigenvalues, solve_full  # noqa: E402
from oracle.fe.model import build_model  # noqa: E402
from oracle.fe.spec import load_spec  # noqa: E402
from oracle.rom import LOO_KEYS, LOO_NOISE_FLOOR, RomOracle, RomSettings, modes_below, train_basis  # noqa: E402
from oracle.rom.fe import fe_parametric_qep  # noqa: E402
from oracle.rom.residual import residual_forms  # noqa: E402
from uqbrake.run.threads import pin_blas_threads  # noqa: E402

SIGMA = {"E_x": 0.2, "E_z": 0.2, "G_xz": 0.47}
#: ROM and full eigenvalues farther apart than this fraction of |lambda| count as unmatched
MATCH_TOL = 0.02
#: default friction coefficient range of mu_c ~ U(lo, hi) [-]
MU_RANGE = (0.30, 0.55)


def _from_unit(u, nominal, mu_range=MU_RANGE):
    """Map unit-cube points to parameter dicts via the inputs' quantile functions.

    Parameters
    ----------
    u : array_like, shape (k, 4) or (4,)
        Points of the unit cube: (mu_c, E_x, E_z, G_xz) quantiles.
    nominal : dict
        Nominal ``E_x, E_z, G_xz`` [Pa] (the medians of their log-normal laws).
    mu_range : (float, float)
        ``(lo, hi)`` of mu_c ~ U(lo, hi) [-], ``0 <= lo < hi``.

    Returns
    -------
    list of dict
        One ``{"mu_c", "E_x", "E_z", "G_xz"}`` per row of ``u``.
    """
    lo, hi = (float(m) for m in mu_range)
    if not 0.0 <= lo < hi:
        raise ValueError(f"mu_c range must satisfy 0 <= lo < hi, got lo={lo}, hi={hi}")
    out = []
    for row in np.atleast_2d(u):
        p = {"mu_c": float(lo + (hi - lo) * row[0])}
        for x, (name, s) in zip(row[1:], SIGMA.items(), strict=True):
            p[name] = float(nominal[name] * lognorm(s).ppf(x))
        out.append(p)
    return out


def _ratio(a, b, mask, f) -> float | None:
    """``f`` of ``a / b`` over ``mask`` (None when the mask is empty)."""
    return float(f(a[mask] / b[mask])) if np.any(mask) else None


def _fmt(x) -> str:
    return "n/a" if x is None else f"{x:.3g}"


def _opt(f, rows, key):
    """``f`` over the rows' non-None ``key`` values (None when there are none)."""
    v = [r[key] for r in rows if r[key] is not None]
    return f(v) if v else None


def _accepted_with(rom, rs, estimate) -> bool:
    """Whether ``rom``'s acceptance rule (``control="indicator"``) passes ``rs`` with another estimate."""
    lam = rs.eigenvalues
    real_tol = rom.rtol_real * np.maximum(np.abs(lam.real), rom.real_floor * np.abs(lam))
    ok = (rs.backward_error <= rom.indicator_tol) & ((estimate <= real_tol) | (lam.real + estimate <= 0))
    return bool(np.all(ok) and lam.size >= rom.min_modes)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="coarse")
    ap.add_argument("--model", default=None, help="brake spec TOML (default: the shipped default_brake.toml)")
    ap.add_argument("--fmin", type=float, default=1000.0)
    ap.add_argument("--fmax", type=float, default=3000.0)
    ap.add_argument("--n-train", type=int, default=8)
    ap.add_argument("--n-test", type=int, default=10)
    ap.add_argument("--energy", type=float, default=1 - 1e-8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--train-margin", type=float, default=0.05, help="training band = band widened by this fraction")
    ap.add_argument("--right-only", action="store_true", help="train on right eigenvectors only (no left ones)")
    ap.add_argument("--mu-min", type=float, default=MU_RANGE[0], help="mu_c ~ U(mu_min, mu_max)")
    ap.add_argument("--mu-max", type=float, default=MU_RANGE[1], help="mu_c ~ U(mu_min, mu_max)")
    ap.add_argument("--out", default="rom_speed", help="result name under benchmarks/results")
    args = ap.parse_args(argv)
    mu_range = (args.mu_min, args.mu_max)
    _from_unit(np.zeros(4), {k: 1.0 for k in SIGMA}, mu_range)  # refuse a bad range before any solve
    pin_blas_threads(1)
    load = os.getloadavg()[0]
    band = dict(fmin=args.fmin, fmax=args.fmax)
    spec = load_spec(args.model, level=args.level).replace(choices={"damping.model": "rayleigh"})
    t = time.perf_counter()
    model = build_model(spec)
    prob = fe_parametric_qep(model)
    t_build = time.perf_counter() - t
    nominal = {k: spec[f"pads.lining.{k}"] for k in SIGMA}
    lo, hi = 0.02, 0.98
    u_train = lo + (hi - lo) * qmc.LatinHypercube(d=4, seed=args.seed).random(args.n_train)
    train = _from_unit(u_train, nominal, mu_range)
    test = _from_unit(np.random.default_rng(args.seed + 1).random((args.n_test, 4)), nominal, mu_range)

    t0 = time.perf_counter()
    wide = dict(fmin=args.fmin * (1 - args.train_margin), fmax=args.fmax * (1 + args.train_margin))
    low = modes_below(prob, {"mu_c": 0.0}, wide["fmin"])  # no spurious interior Ritz values (modes_below)
    basis = train_basis(prob, train, energy=args.energy, left=not args.right_only, loo_band=(args.fmin, args.fmax),
                        extra_vectors=low, **wide)
    t_train = time.perf_counter() - t0
    print(f"training: {args.n_train} points ({'right' if args.right_only else 'right + left'} eigenvectors) "
          f"+ POD in {t_train:.1f} s, basis size {basis.size} "
          f"of {basis.diagnostics['n_snapshots']} snapshots ({model.n_dof} DOFs)")

    nominal_full = solve_full(*prob.matrices({}), **band)
    obs = model.observation_dofs  # shapes lifted there only, as the fe_brake_rom study oracle does
    t = time.perf_counter()
    rom = RomOracle(prob, basis, RomSettings(fallback=False, **band), observation_dofs=obs)
    t_rom_setup = time.perf_counter() - t
    t = time.perf_counter()
    residual_forms(prob, basis.V)
    t_forms = time.perf_counter() - t
    explicit = RomOracle(prob, basis, RomSettings(fallback=False, residual="explicit", indicator_tol=rom.indicator_tol,
                                                  min_modes=rom.min_modes, **band), observation_dofs=obs)
    kappa_product = (basis.diagnostics.get("loo_effectivity") or 1.0) / 2.0
    print(f"indicator tolerance {rom.indicator_tol:.3g} (10 x training floor {rom.training_floor:.3g}); "
          f"estimator {rom.estimator}: leave-one-out effectivity "
          f"{basis.diagnostics.get(LOO_KEYS[rom.estimator])}, used {rom.effectivity:.3g} "
          f"(product estimator: {basis.diagnostics.get('loo_effectivity')})")
    rows, fulls = [], {}
    occ_full = np.zeros(nominal_full.n_modes)
    occ_rom = np.zeros(nominal_full.n_modes)
    for k, p in enumerate(test):
        t = time.perf_counter()
        res, rec = rom.solve(p)
        t_rom = time.perf_counter() - t
        t = time.perf_counter()
        rs_explicit = explicit.rom_solve(p)
        t_rom_explicit = time.perf_counter() - t
        rs_fast = rom.rom_solve(p)
        eta_rel_diff = float(np.max(np.abs(rs_fast.backward_error - rs_explicit.backward_error)
                                    / rs_explicit.backward_error, initial=0.0))
        t = time.perf_counter()
        full = solve_full(*prob.matrices(p), **band)
        t_full = time.perf_counter() - t
        fulls[k] = full
        i, j = match_eigenvalues(full.eigenvalues, res.eigenvalues)
        close = np.abs(res.eigenvalues[j] - full.eigenvalues[i]) <= MATCH_TOL * np.abs(full.eigenvalues[i])
        n_unmatched = int(full.n_modes - close.sum())
        i, j = i[close], j[close]
        lf, lr = full.eigenvalues[i], res.eigenvalues[j]
        ferr = np.abs(lr.imag - lf.imag) / lf.imag
        un = full.unstable[i]
        rerr = np.abs(lr.real - lf.real)[un] / np.abs(lf.real[un])
        bound = np.asarray(res.diagnostics["rom_error_bound"])[j]
        est = np.asarray(res.diagnostics["rom_error_estimate"])[j]
        err = np.abs(lr - lf)
        # the other estimator on the same solve: eps * eta over its own leave-one-out effectivity
        acc_product = _accepted_with(rom, rs_fast, rs_fast.bound * rs_fast.backward_error / kappa_product)
        meas = rs_fast.measure[j] if rs_fast.measure is not None else np.full(j.size, np.nan)
        prod = rs_fast.bound[j] * rs_fast.backward_error[j]
        sig = err > LOO_NOISE_FLOOR * np.abs(lf)
        rtol = rom.rtol_real * np.maximum(np.abs(lf.real), rom.real_floor * np.abs(lf))
        beyond = ((lf.real > 0) | (lr.real > 0)) & (np.abs(lr.real - lf.real) > rtol)
        fam_f, fam_full = match_eigenvalues(nominal_full.eigenvalues, full.eigenvalues)
        occ_full[fam_f] += full.unstable[fam_full]
        # the ROM mode paired with the full mode of each family
        rom_of_full = dict(zip(i.tolist(), j.tolist(), strict=True))
        for fa, fu in zip(fam_f, fam_full, strict=True):
            if fu in rom_of_full:
                occ_rom[fa] += res.unstable[rom_of_full[fu]]
        row = {"params": p, "t_rom_s": t_rom, "t_rom_explicit_residual_s": t_rom_explicit,
               "max_rel_diff_backward_error_reduced_vs_explicit": eta_rel_diff, "t_full_s": t_full,
               "n_modes_full": full.n_modes,
               "n_modes_rom": res.n_modes, "n_full_unmatched": n_unmatched, "max_freq_rel_err": float(ferr.max()),
               "n_unstable_full": int(full.unstable.sum()), "n_unstable_rom": int(res.unstable.sum()),
               "max_real_rel_err_unstable": float(rerr.max()) if rerr.size else None,
               "max_abs_err": float(np.abs(lr - lf).max()),
               # pairs closer than the reference's round-off say nothing about an estimate (LOO_NOISE_FLOOR)
               "n_pairs_at_reference_round_off": int(np.sum(~sig)),
               "bound_covers_error": bool(np.all(bound[sig] >= err[sig])),
               "min_bound_over_error": _ratio(bound, err, sig, np.min),
               "max_backward_error": rec.max_backward_error,
               "estimate_covers_error": bool(np.all(est[sig] >= err[sig])),
               "min_estimate_over_error": _ratio(est, err, sig, np.min),
               "real_part_beyond_tolerance": bool(beyond.any()),
               "min_measure_over_error": _ratio(meas, err, sig, np.min),
               "max_measure_over_error": _ratio(meas, err, sig, np.max),
               "min_product_over_error": _ratio(prod, err, sig, np.min),
               "max_product_over_error": _ratio(prod, err, sig, np.max),
               "modes": {"freq_hz": (lf.imag / (2 * np.pi)).tolist(), "re_full": lf.real.tolist(),
                         "re_rom": lr.real.tolist(), "abs_error": err.tolist(), "estimate": est.tolist(),
                         "measure": meas.tolist(), "product": prod.tolist(), "bound": bound.tolist()},
               "accepted_product_estimator": acc_product,
               "accepted": rec.n_rejected == 0 and res.n_modes >= rom.min_modes,
               "rejection": rom.rejection(rs_fast)}
        rows.append(row)
        print(f"sample {k}: ROM {t_rom:.3f} s (explicit residuals {t_rom_explicit:.3f} s, backward errors equal to "
              f"{eta_rel_diff:.1e} relative), full {t_full:.1f} s, modes {res.n_modes}/{full.n_modes} "
              f"({n_unmatched} unmatched), "
              f"freq err {row['max_freq_rel_err']:.2e}, unstable {row['n_unstable_rom']}/{row['n_unstable_full']}, "
              f"Re err (unstable) {row['max_real_rel_err_unstable']}, eta {rec.max_backward_error:.2e}, "
              f"estimate/error >= {_fmt(row['min_estimate_over_error'])} (scaled measure/error "
              f"{_fmt(row['min_measure_over_error'])}..{_fmt(row['max_measure_over_error'])}, product/error "
              f"{_fmt(row['min_product_over_error'])}..{_fmt(row['max_product_over_error'])}), "
              f"real part beyond tolerance {row['real_part_beyond_tolerance']}, accepted {row['accepted']} "
              f"(product estimator: {row['accepted_product_estimator']})")

    # the controlled oracle: fallback + enrichment, reusing the reference solves
    keyed = {tuple(sorted(p.items())): fulls[k] for k, p in enumerate(test)}
    ctl = RomOracle(prob, basis, RomSettings(indicator_tol=rom.indicator_tol, **band),
                    full_solver=lambda p: keyed[tuple(sorted(p.items()))], observation_dofs=obs)
    t = time.perf_counter()
    recs = [ctl.solve(p)[1] for p in test]
    t_ctl = time.perf_counter() - t
    fell = [r.index for r in recs if r.fell_back]
    acc_rows = [r for r in rows if r["accepted"]]
    t_rom_med = float(np.median([r["t_rom_s"] for r in rows]))
    t_full_med = float(np.median([r["t_full_s"] for r in rows]))
    summary = {
        "median_t_rom_s": t_rom_med, "median_t_full_s": t_full_med, "speedup": t_full_med / t_rom_med,
        "median_t_rom_explicit_residual_s": float(np.median([r["t_rom_explicit_residual_s"] for r in rows])),
        "max_rel_diff_backward_error_reduced_vs_explicit": max(
            r["max_rel_diff_backward_error_reduced_vs_explicit"] for r in rows),
        "t_residual_forms_s": t_forms, "t_rom_setup_s": t_rom_setup,
        "goal_t_rom_s": 0.2,
        "max_freq_rel_err_all": max(r["max_freq_rel_err"] for r in rows),
        "max_real_rel_err_unstable_all": max((r["max_real_rel_err_unstable"] or 0.0) for r in rows),
        "max_freq_rel_err_accepted": max((r["max_freq_rel_err"] for r in acc_rows), default=None),
        "max_real_rel_err_unstable_accepted": max(((r["max_real_rel_err_unstable"] or 0.0) for r in acc_rows),
                                                  default=None),
        "n_accepted": len(acc_rows), "n_test": len(rows),
        "n_accepted_product_estimator": sum(r["accepted_product_estimator"] for r in rows),
        "measure_over_error_range": [_opt(min, rows, "min_measure_over_error"),
                                     _opt(max, rows, "max_measure_over_error")],
        "product_over_error_range": [_opt(min, rows, "min_product_over_error"),
                                     _opt(max, rows, "max_product_over_error")],
        "n_pairs_at_reference_round_off": sum(r["n_pairs_at_reference_round_off"] for r in rows),
        "reference_round_off_floor": LOO_NOISE_FLOOR,
        "n_full_unmatched_all": sum(r["n_full_unmatched"] for r in rows),
        "bound_covers_error_all": all(r["bound_covers_error"] for r in rows),
        "estimate_covers_error_all": all(r["estimate_covers_error"] for r in rows),
        "min_estimate_over_error": _opt(min, rows, "min_estimate_over_error"),
        "n_real_part_beyond_tolerance": sum(r["real_part_beyond_tolerance"] for r in rows),
        "n_real_part_beyond_tolerance_accepted": sum(r["real_part_beyond_tolerance"] and r["accepted"] for r in rows),
        "mean_t_with_fallback_s": float(np.mean([r["t_rom_s"] + (0.0 if r["accepted"] else r["t_full_s"])
                                                 for r in rows])),
        "controlled_fell_back": fell, "controlled_final_basis_size": ctl.basis_size,
        "controlled_reasons": [r.reason for r in recs],
        "controlled_t_excluding_full_s": t_ctl,
        "occurrence_per_family": [
            {"nominal_freq_hz": float(f), "full": float(a / len(test)), "rom": float(b / len(test))}
            for f, a, b in zip(nominal_full.frequency_hz, occ_full, occ_rom, strict=True) if a or b],
    }
    print(f"offline residual forms {t_forms:.1f} s; ROM with explicit residuals "
          f"{summary['median_t_rom_explicit_residual_s']:.3f} s (median)")
    print(f"median seconds per realisation: ROM {t_rom_med:.3f} s, full {t_full_med:.1f} s "
          f"(x{summary['speedup']:.0f}); max freq err {summary['max_freq_rel_err_all']:.2e}, max Re err of "
          f"unstable modes {summary['max_real_rel_err_unstable_all']:.2e}; accepted {len(acc_rows)}/{len(rows)}; "
          f"controlled oracle fell back on {fell}, basis {basis.size} -> {ctl.basis_size}; samples with a real part "
          f"beyond tolerance: {summary['n_real_part_beyond_tolerance']} (accepted: "
          f"{summary['n_real_part_beyond_tolerance_accepted']}); mean seconds with fallback "
          f"{summary['mean_t_with_fallback_s']:.2f}")
    for o in summary["occurrence_per_family"]:
        print(f"  family {o['nominal_freq_hz']:.0f} Hz: unstable in {o['full']:.2f} (full) vs {o['rom']:.2f} (ROM)")
    payload = {"level": args.level, "n_dof": model.n_dof, "band_hz": [args.fmin, args.fmax], "load_avg_1min": load,
               "n_train": args.n_train, "n_test": args.n_test, "mu_c_range": list(mu_range),
               "command": " ".join(["python", "benchmarks/rom_speed.py", *(sys.argv[1:] if argv is None else argv)]),
               "left_vectors": not args.right_only,
               "training_band_hz": [wide["fmin"], wide["fmax"]], "seed": args.seed, "energy": args.energy,
               "basis_size": basis.size, "t_train_s": t_train, "indicator_tol": rom.indicator_tol,
               "training_floor": rom.training_floor, "loo_effectivity": basis.diagnostics.get("loo_effectivity"),
               "loo_effectivity_per_point": basis.diagnostics.get("loo_effectivity_per_point"),
               "estimator": rom.estimator,
               "loo_effectivity_scaled": basis.diagnostics.get("loo_effectivity_scaled"),
               "loo_effectivity_scaled_per_point": basis.diagnostics.get("loo_effectivity_scaled_per_point"),
               "effectivity_used": rom.effectivity, "t_full_build_s": t_build, "summary": summary, "samples": rows}
    path = write_json(args.out, payload)
    print(f"wrote {path}")
    return payload


if __name__ == "__main__":
    main()
