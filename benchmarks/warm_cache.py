"""The FE brake's warm-up paid once: a first study against a second one on the same model, and a
two-worker study (uqbrake/oracles/fe_warm.py).

Each study is a separate ``uqbrake run`` process (the paper's Coulomb spec, ``uqbrake/data/studies/
paper_coulomb.toml``, at ``--level`` with the static basis, ``--n`` realisations), so every figure
includes interpreter start-up and imports, as a user sees it:

1. **first study**, empty cache root: the process builds the model and its warm-up and stores them;
2. **second study** (another seed, another store), same model: loads both;
3. **two workers**, empty cache root: how many processes built, how many loaded.

"Time to the first realisation" is the time from starting the process to the moment its first
realisation starts computing: the first record file's modification time, less that realisation's
own compute time (its ``t_realisation_s`` minus its ``t_fe_warm_s``).

Run: ``python benchmarks/warm_cache.py --level default`` (writes
``benchmarks/results/warm_cache_<level>.json``; about 10 min of warm-up per empty root on the
default mesh, 2 cores).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import ROOT, commit, write_json  # noqa: E402


def _study(folder: Path, level: str, seed: int) -> Path:
    sys.path.insert(0, str(ROOT / "experiments"))
    from paper_study import derived_spec

    folder.mkdir(parents=True, exist_ok=True)
    return derived_spec("coulomb", folder, level=level, basis="static", n=4, name=f"warm_{level}_{seed}", seed=seed)


def _run(spec: Path, out: Path, cache: Path, n: int, workers: int) -> dict:
    """One ``uqbrake run`` process; its wall time, time to first realisation, and the records' warm-up."""
    from uqbrake.run.store import RunStore

    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    load = os.getloadavg()[0]
    t0 = time.time()
    subprocess.run([str(Path(sys.executable).parent / "uqbrake"), "run", str(spec), "--out", str(out), "--n", str(n),
                    "--workers", str(workers), "--no-progress", "--warm-cache", str(cache)],
                   check=True, env=env, cwd=ROOT)
    wall = time.time() - t0
    store = RunStore.read(out)
    recs = list(store.iter_records())
    first = min(recs, key=lambda r: store.record_path(r.key).stat().st_mtime)
    t_first_record = store.record_path(first.key).stat().st_mtime - t0
    own = first.timings["t_realisation_s"] - first.timings["t_fe_warm_s"]
    origins = [r.timings["t_fe_warm_origin"] for r in recs]
    return {"wall_s": wall, "workers": workers, "n": n, "load_average_1min_before": load,
            "time_to_first_realisation_s": t_first_record - own, "time_to_first_record_s": t_first_record,
            "first_warm_s": first.timings["t_fe_warm_s"], "first_origin": first.timings["t_fe_warm_origin"],
            "origins": {o: origins.count(o) for o in sorted(set(origins))},
            "warm_s_per_record": sorted(float(r.timings["t_fe_warm_s"]) for r in recs),
            "realisation_s_median": float(sorted(r.timings["t_realisation_s"] - r.timings["t_fe_warm_s"]
                                                 for r in recs)[len(recs) // 2])}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="default", choices=("coarse", "default", "fine"))
    ap.add_argument("--n", type=int, default=2, help="realisations per study (default 2)")
    ap.add_argument("--skip-two-workers", action="store_true")
    args = ap.parse_args(argv)
    from uqbrake.oracles.fe_warm import cache_entries

    with tempfile.TemporaryDirectory(prefix="warm-bench-") as tmp:
        tmp = Path(tmp)
        cache = tmp / "cache"
        out = {"level": args.level, "commit": commit(), "cpus": os.cpu_count(), "blas_threads": 1,
               "spec": "uqbrake/data/studies/paper_coulomb.toml (static basis)"}
        out["first_study"] = _run(_study(tmp / "a", args.level, 1), tmp / "store_a", cache, args.n, 1)
        print("first study", json.dumps(out["first_study"]), flush=True)
        out["second_study"] = _run(_study(tmp / "b", args.level, 2), tmp / "store_b", cache, args.n, 1)
        print("second study", json.dumps(out["second_study"]), flush=True)
        out["cache_entries"] = [{k: e[k] for k in ("kind", "bytes", "settings")} for e in cache_entries(cache)]
        if not args.skip_two_workers:
            out["two_workers"] = _run(_study(tmp / "c", args.level, 3), tmp / "store_c", tmp / "cache2",
                                      max(args.n, 4), 2)
            print("two workers", json.dumps(out["two_workers"]), flush=True)
        out["goal"] = {"second_study_time_to_first_realisation_s": 10.0, "two_worker_warm_ups": 1}
        out["met"] = {"second_study": out["second_study"]["time_to_first_realisation_s"] <= 10.0,
                      "two_workers": None if args.skip_two_workers else
                      out["two_workers"]["origins"].get("built", 0) == 1}
    path = write_json(f"warm_cache_{args.level}", out)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
