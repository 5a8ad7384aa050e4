"""The paper's Coulomb study with a correlated (Karhunen-Loeve) lining roughness, validated.

The FE validation of the paper study (``experiments/results/paper_study_coarse/validation_*``) found
that with the paper's i.i.d. roughness (one independent height per lining node, not a surrogate
input) the four declared inputs explain almost nothing of a family's growth rate (Q2 ~ 0): the
roughness decides. This study replaces the i.i.d. heights by a translated Gaussian random field
per pad (same Beta marginal on 0-360 um, squared-exponential correlation of length
``--corr-length``, ``--terms`` KL latents per pad), so that *every* random input is a surrogate
input and the roughness can be judged as one Sobol group. It runs, from
``uqbrake/data/studies/paper_coulomb.toml``:

1. an optimised LHS of ``--n`` realisations (training) and a direct Monte Carlo store of ``--mc``
   realisations (another seed, plain MC) on the FE brake (``--level``, nominal basis);
2. ``uqbrake validate``: joint tracking, per unstable family Q2, P from each surrogate vs the
   direct-MC occurrence with intervals, |dP| against nested training prefixes (plot);
3. ``uqbrake fit`` on the training store: Sobol indices with the roughness latents as one group.

Usage::

    python experiments/kl_roughness_study.py --level coarse --n 120 --mc 300 \\
        --out runs/kl_study_coarse --results experiments/results/kl_roughness_coarse
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paper_study import PAPER_N, derived_spec  # noqa: E402


def kl_spec(path: Path, *, corr_length_m: float, terms_per_pad: int) -> Path:
    """Rewrite the ``[roughness]`` table of a derived paper spec to the KL field (in place)."""
    text = path.read_text()
    new = (f'[roughness]\nmodel = "kl"           # translated Gaussian field per pad, '
           'same Beta marginal (from [inputs])\n'
           f"corr_length = {corr_length_m!r}   # m, squared-exponential correlation length on the lining surface\n"
           f"n_terms = {2 * int(terms_per_pad)}           # {int(terms_per_pad)} KL latents per pad "
           "(rough_1.. inboard, the rest outboard)\n")
    text, k = re.subn(r"\[roughness\]\n(?:.*\n)*?\n", new + "\n", text, count=1)
    if k != 1:
        raise ValueError(f"{path}: no [roughness] table to replace")
    text = text.replace("paper's inputs", "paper's inputs with KL roughness", 1)
    path.write_text(text)
    return path


def main(argv=None) -> int:
    from uqbrake.run.threads import pin_blas_threads

    pin_blas_threads(1)  # this script owns its process; library runs limit BLAS threads only inside their calls
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="coarse", choices=("coarse", "default", "fine"))
    ap.add_argument("--n", type=int, default=120, help="training LHS size (default 120)")
    ap.add_argument("--mc", type=int, default=300, help="direct MC realisations (default 300)")
    ap.add_argument("--corr-length", type=float, default=0.03, help="roughness correlation length [m] (default 0.03)")
    ap.add_argument("--terms", type=int, default=4, help="KL latents per pad (default 4)")
    ap.add_argument("--out", default="runs/kl_study", help="stores (default runs/kl_study)")
    ap.add_argument("--results", default=None, help="folder of the committed outputs")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler", default=None, help="Dask scheduler address")
    ap.add_argument("--surrogates", nargs="+", default=["pce", "gp", "classified"])
    ap.add_argument("--n-mc", type=int, default=200_000, help="surrogate samples per probability")
    ap.add_argument("--skip-runs", action="store_true", help="only the analysis of existing stores")
    args = ap.parse_args(argv)

    from uqbrake.cli import main as cli
    from uqbrake.inputs.roughness import kl_basis
    from uqbrake.run.runner import run_study
    from uqbrake.study.spec import load_spec

    out = Path(args.out)
    results = Path(args.results) if args.results else out / "results"
    results.mkdir(parents=True, exist_ok=True)
    train = kl_spec(derived_spec("coulomb", results, level=args.level, basis="nominal", n=args.n, name="kl_coulomb"),
                    corr_length_m=args.corr_length, terms_per_pad=args.terms)
    mc = kl_spec(derived_spec("coulomb", results, level=args.level, basis="nominal", n=args.mc, name="kl_coulomb_mc",
                              design="mc", seed=20_000 + PAPER_N["coulomb"]),
                 corr_length_m=args.corr_length, terms_per_pad=args.terms)
    summary = {"level": args.level, "n_train": args.n, "n_mc": args.mc, "corr_length_m": args.corr_length,
               "kl_terms_per_pad": args.terms, "workers": args.workers, "out": out.as_posix(), "timings_s": {}}
    earlier = results / "summary.json"
    if args.skip_runs and earlier.is_file():  # keep the runs' counts and timings of the run that made the stores
        old = json.loads(earlier.read_text())
        summary.update({k: v for k, v in old.items() if k in ("kl_coulomb", "kl_coulomb_mc", "workers")})
        summary["timings_s"].update({k: v for k, v in old.get("timings_s", {}).items() if k.startswith("run ")})
    # energy fraction of the truncated field per pad (the translated field is renormalised to unit variance)
    from uqbrake.oracles import fe_model, pad_surface_coords

    sp = load_spec(train)
    for spec in (train, mc):
        s = load_spec(spec)
        t0 = time.perf_counter()
        if not args.skip_runs:
            print(f"[run] {s.name}: {s.n} realisations", flush=True)
            st = run_study(s, out / "stores" / s.name, workers=args.workers, scheduler=args.scheduler, progress=None)
            summary[s.name] = {"done": st.n_done, "failed": st.n_failed}
            summary["timings_s"][f"run {s.name}"] = time.perf_counter() - t0
    try:
        from uqbrake.oracles import build_oracle

        oracle = build_oracle(sp)
        fe = fe_model(oracle.model_path, args.level)
        pad = fe.pairs.pad
        coords = pad_surface_coords(fe.pairs)
        summary["kl_energy_fraction_per_pad"] = [
            float(kl_basis(coords[pad == p], args.corr_length, args.terms).energy_fraction) for p in sorted(set(pad))]
    except Exception as exc:  # the energy figure is informative only
        summary["kl_energy_fraction_per_pad"] = f"not computed: {exc}"
    stores = out / "stores"
    sizes = ",".join(str(k) for k in (25, 50, 100, args.n) if k <= args.n)
    t0 = time.perf_counter()
    js = results / "validation_kl_coulomb.json"
    rc_val = cli(["validate", str(stores / "kl_coulomb"), "--mc", str(stores / "kl_coulomb_mc"), "--law", "coulomb_kl",
                  "--surrogate", *args.surrogates, "--sizes", sizes, "--json", str(js), "--plot",
                  str(results / "validation_kl_coulomb"), "--n-mc", str(args.n_mc)])
    summary["timings_s"]["validate"] = time.perf_counter() - t0
    rc_fit = 0
    for kind in ("pce", "classified"):  # Sobol indices of the growth rate and of the indicator, roughness as a group
        t0 = time.perf_counter()
        rc = cli(["fit", str(stores / "kl_coulomb"), "--surrogate", kind, "--unstable-only", "--json",
                  str(results / f"fit_kl_coulomb_{kind}.json"), "--n-mc", str(args.n_mc)])
        rc_fit = rc_fit or rc
        summary["timings_s"][f"fit {kind}"] = time.perf_counter() - t0
    summary["rc"] = {"validate": rc_val, "fit": rc_fit}
    (results / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"[kl_roughness_study] results in {results}")
    return int(rc_val or rc_fit)


if __name__ == "__main__":
    sys.exit(main())
