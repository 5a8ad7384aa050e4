"""Cost of the run store and runner on the Hoffmann MC study (experiments/hoffmann_mc.toml).

Measures, for 2000 dense 2-dof CEAs: the oracle alone, record serialisation, the atomic record
write, a whole in-process run, a resume with nothing left to do, and a 2-worker local pool.
Run: ``python benchmarks/run_store.py`` (writes benchmarks/results/run_store.json).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import ROOT, write_json  # noqa: E402

from uqbrake.run.threads import pin_blas_threads  # noqa: E402


def main() -> None:
    pin_blas_threads(1)
    from uqbrake.oracles import build_oracle
    from uqbrake.run.runner import design_table, run_chunk, run_study
    from uqbrake.study.spec import load_spec
    from uqbrake.run.store import RunStore

    spec = load_spec(ROOT / "experiments" / "hoffmann_mc.toml")
    oracle = build_oracle(spec)
    design = design_table(spec, oracle)
    params = [{**spec.fixed, "mu": m, "k22": k} for m, k in zip(design["mu"], design["k22"], strict=True)]
    out = {"study": spec.name, "n": spec.n}

    t = time.perf_counter()
    for p in params:
        oracle(p)
    out["oracle_ms_per_realisation"] = 1e3 * (time.perf_counter() - t) / spec.n

    items = [(i, k, p, spec.seed, (i,)) for i, (k, p) in enumerate(zip(design["key"], params, strict=True))]
    recs = run_chunk(oracle, items, retries=0, keep_shapes=True)  # not timed: the records serialised below
    t = time.perf_counter()
    blobs = [r.to_bytes() for r in recs]
    out["serialise_ms_per_record"] = 1e3 * (time.perf_counter() - t) / spec.n
    out["record_bytes"] = len(blobs[0])

    with tempfile.TemporaryDirectory() as tmp:
        store = RunStore.open(Path(tmp) / "w", spec)
        t = time.perf_counter()
        for r in recs:
            store.write_record(r, had_failed=False)
        out["write_ms_per_record"] = 1e3 * (time.perf_counter() - t) / spec.n

        for label, kw in (("run_in_process_s", {}), ("resume_nothing_left_s", {}),
                          ("run_2_workers_s", {"workers": 2})):
            folder = Path(tmp) / ("two" if "workers" in kw else "one")
            t = time.perf_counter()
            run_study(spec, folder, progress=False, **kw)
            out[label] = time.perf_counter() - t
    for k, v in out.items():
        print(f"{k:28s} {v:.4g}" if isinstance(v, float) else f"{k:28s} {v}")
    print("->", write_json("run_store", out))


if __name__ == "__main__":
    main()
