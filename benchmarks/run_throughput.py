"""``uqbrake run`` throughput on the FE brake: one worker, two local workers, a local Dask cluster.

The paper's Coulomb spec (``uqbrake/data/studies/paper_coulomb.toml``) at ``--level`` with the
static basis, ``--n`` realisations per backend into a fresh store, the model and its warm-up
loaded from the warm cache (``uqbrake/oracles/fe_warm.py``; the first backend fills it if it is
empty, and that run is repeated). Each backend's wall time includes every worker process's start,
its imports and its warm-up load; the Dask cluster is ``distributed.LocalCluster`` on loopback
(two single-threaded worker processes) and its start-up is timed apart.

Run: ``python benchmarks/run_throughput.py --level default --n 8`` (writes
``benchmarks/results/run_throughput_<level>.json``).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import ROOT, commit, write_json  # noqa: E402


def _one(spec, out: Path, **kw) -> dict:
    from uqbrake.run.runner import run_study
    from uqbrake.run.store import RunStore

    load = os.getloadavg()[0]
    t = time.perf_counter()
    s = run_study(spec, out, progress=False, **kw)
    wall = time.perf_counter() - t
    recs = list(RunStore.read(out).iter_records())
    own = [r.timings["t_realisation_s"] - r.timings.get("t_fe_warm_s", 0.0) for r in recs]
    origins = [r.timings.get("t_fe_warm_origin") for r in recs]
    return {"backend": s.backend, "n": s.n_computed, "failed": s.n_failed, "wall_s": wall,
            "realisations_per_min": 60.0 * s.n_computed / wall, "realisation_s_median": float(np.median(own)),
            "warm_origins": {o: origins.count(o) for o in sorted(set(map(str, origins)))},
            "load_average_1min_before": load}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="default", choices=("coarse", "default", "fine"))
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "experiments"))
    from paper_study import derived_spec

    from uqbrake.study.spec import load_spec

    out = {"level": args.level, "commit": commit(), "cpus": os.cpu_count(), "blas_threads": 1,
           "spec": "uqbrake/data/studies/paper_coulomb.toml (static basis)", "n": args.n, "backends": {}}
    with tempfile.TemporaryDirectory(prefix="throughput-") as tmp:
        tmp = Path(tmp)
        spec = load_spec(derived_spec("coulomb", tmp, level=args.level, basis="static", n=args.n,
                                      name=f"throughput_{args.level}"))
        first = _one(spec, tmp / "w1", workers=1)
        if "built" in first["warm_origins"]:  # the cache was empty: measure again, warm
            out["cold_first_run"] = first
            first = _one(spec, tmp / "w1b", workers=1)
        out["backends"]["workers_1"] = first
        print("1 worker", first, flush=True)
        out["backends"]["workers_2"] = _one(spec, tmp / "w2", workers=2)
        print("2 workers", out["backends"]["workers_2"], flush=True)
        if not args.no_dask:
            from distributed import Client, LocalCluster

            t = time.perf_counter()
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                              dashboard_address=None) as cluster, Client(cluster) as client:
                out["dask_cluster_start_s"] = time.perf_counter() - t
                out["backends"]["dask_local_2"] = _one(spec, tmp / "dask", scheduler=client)
            print("dask", out["backends"]["dask_local_2"], flush=True)
    one = out["backends"]["workers_1"]
    out["speedup_2_workers"] = out["backends"]["workers_2"]["realisations_per_min"] / one["realisations_per_min"]
    path = write_json(f"run_throughput_{args.level}", out)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
