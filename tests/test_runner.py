"""Runner and run store: analytic check of a Hoffmann study, resume, failures, retries,
bit-identical records across backends and worker counts, SIGKILL at random points, CLI verbs."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from uqbrake.cli import main
from uqbrake.run.runner import design_table, run_study
from uqbrake.study.spec import parse_spec
from uqbrake.run.store import RunStore, StoreError

HERE = Path(__file__).resolve().parent

HOFFMANN = """
[study]
name = "small_hoffmann"
seed = {seed}
n = {n}
[design]
method = "mc"
[oracle]
name = "hoffmann"
[fixed]
m = 1.0
k11 = 1.0
k12 = 0.1
k21 = 0.1
k3 = 1.0
[parameters.mu]
dist = "uniform"
low = 0.1
high = 0.4
[parameters.k22]
dist = "uniform"
low = 1.1
high = 1.3
"""

PYTHON = """
[study]
name = "python_double"
seed = 3
n = {n}
[design]
method = "lhs"
[oracle]
name = "python"
function = "study_doubles:{fn}"
[parameters.mu]
dist = "uniform"
low = 0.1
high = 0.4
"""


def hoffmann_spec(n=40, seed=1):
    return parse_spec(HOFFMANN.format(n=n, seed=seed), source="hoffmann.toml")


def python_spec(fn, n=20):
    return parse_spec(PYTHON.format(fn=fn, n=n), source="python.toml")


def fingerprints(store_dir):
    store = RunStore.read(store_dir)
    return {r.key: r.fingerprint() for r in store.iter_records()}


def test_hoffmann_study_matches_closed_form_onset(tmp_path):
    spec = hoffmann_spec(n=200)
    summary = run_study(spec, tmp_path / "s", progress=False)
    assert (summary.n_done, summary.n_failed, summary.n_computed) == (200, 0, 200)
    res = pd.read_parquet(tmp_path / "s" / "results.parquet")
    assert len(res) == 400 and set(res["mode"]) == {0, 1}  # two modes per realisation
    design = pd.read_parquet(tmp_path / "s" / "design.parquet")
    # undamped onset mu_c = ((k11 - k22)^2 + 4 k12 k21) / (4 k21 k3)
    mu_c = ((1.0 - design["k22"]) ** 2 + 4 * 0.1 * 0.1) / (4 * 0.1 * 1.0)
    unstable = res.groupby("index")["unstable"].any().reindex(design["index"]).to_numpy()
    clear = np.abs(design["mu"] - mu_c).to_numpy() > 1e-6
    assert clear.sum() > 190
    assert np.array_equal(unstable[clear], (design["mu"] > mu_c).to_numpy()[clear])
    assert 0 < unstable.mean() < 1


def test_resume_recomputes_nothing_and_extending_n_reuses_records(tmp_path):
    out = tmp_path / "s"
    run_study(hoffmann_spec(n=20), out, progress=False)
    before = fingerprints(out)
    again = run_study(hoffmann_spec(n=20), out, progress=False)
    assert (again.n_computed, again.n_skipped, again.n_done) == (0, 20, 20)
    assert fingerprints(out) == before
    more = run_study(hoffmann_spec(n=20), out, n=35, progress=False)  # MC rows are a prefix
    assert (more.n_computed, more.n_done) == (15, 35)
    after = fingerprints(out)
    assert len(after) == 35 and all(after[k] == v for k, v in before.items())


def test_in_process_run_leaves_the_callers_blas_threads_as_it_found_them(tmp_path):
    from threadpoolctl import threadpool_info, threadpool_limits

    from uqbrake.run.threads import THREAD_ENV_VARS

    def pools():
        return {d["filepath"]: d["num_threads"] for d in threadpool_info()}

    run_study(hoffmann_spec(n=6), tmp_path / "one", progress=False)  # the caller at one thread (conftest)
    with threadpool_limits(limits=2):  # a notebook with two BLAS threads
        before, env = pools(), {v: os.environ.get(v) for v in THREAD_ENV_VARS}
        if all(n == 1 for n in before.values()):
            pytest.skip("no thread pool here accepts two threads")
        seen = []
        summary = run_study(hoffmann_spec(n=6), tmp_path / "two", workers=1, progress=False,
                            on_record=lambda rec: seen.append(pools()))
        after = pools()
        assert {p: after[p] for p in before} == before
        assert {v: os.environ.get(v) for v in THREAD_ENV_VARS} == env
    assert summary.backend == "in-process" and len(seen) == 6
    # inside the run every pool that was loaded computed with one thread ...
    assert all(rec_pools[p] == 1 for rec_pools in seen for p in before)
    # ... so the records are the ones a one-thread caller gets, bit for bit
    assert fingerprints(tmp_path / "two") == fingerprints(tmp_path / "one")


def test_run_chunk_leaves_the_callers_blas_threads(tmp_path):
    from threadpoolctl import threadpool_info, threadpool_limits

    from uqbrake.oracles import build_oracle
    from uqbrake.run.runner import run_chunk

    spec = hoffmann_spec(n=2)
    design = design_table(spec)
    items = [(int(i), k, {**spec.fixed, "mu": float(mu), "k22": float(k22)}, spec.seed, (int(i),))
             for i, k, mu, k22 in design[["index", "key", "mu", "k22"]].itertuples(index=False)]
    with threadpool_limits(limits=2):
        before = threadpool_info()
        recs = run_chunk(build_oracle(spec), items)
        assert threadpool_info() == before
    assert [r.status for r in recs] == ["done", "done"]


def test_store_refuses_another_study(tmp_path):
    run_study(hoffmann_spec(n=5), tmp_path / "s", progress=False)
    with pytest.raises(StoreError, match="holds study 'small_hoffmann'"):
        run_study(hoffmann_spec(n=5, seed=2), tmp_path / "s", progress=False)


def test_failures_are_recorded_and_the_run_goes_on(tmp_path, capsys):
    spec = python_spec("fails_above", n=30)
    summary = run_study(spec, tmp_path / "s", progress=False)
    mu = design_table(spec)["mu"].to_numpy()
    assert summary.n_failed == int((mu > 0.3).sum()) > 0
    assert summary.n_done == int((mu <= 0.3).sum()) > 0
    assert main(["status", str(tmp_path / "s"), "--json"]) == 0
    st = json.loads(capsys.readouterr().out)
    assert (st["n_design"], st["n_done"], st["n_failed"], st["n_pending"]) == (30, summary.n_done, summary.n_failed, 0)
    for f in st["failures"]:
        assert f["error"] == f"LinAlgError: singular pencil at mu = {f['params']['mu']:.6f}"
        assert f["params"]["mu"] > 0.3
    rows = list(RunStore.read(tmp_path / "s").design_records())
    assert [i for i, _ in rows] == list(range(30))
    assert [r.status == "failed" for _, r in rows] == list(mu > 0.3)
    # failed rows stay out of the results table
    res = pd.read_parquet(tmp_path / "s" / "results.parquet")
    assert set(res["index"]) == set(np.flatnonzero(mu <= 0.3))


def test_retries(tmp_path):
    spec = python_spec("fails_first_attempt", n=6)
    assert run_study(spec, tmp_path / "a", retries=0, progress=False).n_failed == 6
    s = run_study(spec, tmp_path / "a", retries=1, progress=False)  # resume retries the failures
    assert (s.n_done, s.n_failed, s.n_computed) == (6, 0, 6)
    store = RunStore.read(tmp_path / "a")
    assert [r.attempts for r in store.iter_records()] == [2] * 6
    assert store.record_keys()[1] == set()  # superseded failures are gone


def test_same_records_in_process_and_with_two_local_workers(tmp_path):
    spec = hoffmann_spec(n=24)
    a = run_study(spec, tmp_path / "one", workers=1, progress=False)
    b = run_study(spec, tmp_path / "two", workers=2, chunk_size=5, progress=False)
    assert a.backend == "in-process" and b.backend == "process-pool(2)"
    fa, fb = fingerprints(tmp_path / "one"), fingerprints(tmp_path / "two")
    assert len(fa) == 24 and fa == fb


def test_dask_local_cluster_gives_the_same_records(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec = hoffmann_spec(n=24)
    run_study(spec, tmp_path / "local", progress=False)
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        s = run_study(spec, tmp_path / "dask", scheduler=cluster.scheduler_address, chunk_size=4,
                      progress=False)
        assert s.backend == "dask" and s.n_done == 24
    assert fingerprints(tmp_path / "dask") == fingerprints(tmp_path / "local")


def test_dask_workers_in_this_process_leave_the_callers_blas_threads(tmp_path):
    distributed = pytest.importorskip("distributed")
    from threadpoolctl import threadpool_info, threadpool_limits

    spec = hoffmann_spec(n=8)
    run_study(spec, tmp_path / "local", progress=False)
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None) as client:
        with threadpool_limits(limits=2):
            before = threadpool_info()
            s = run_study(spec, tmp_path / "dask", scheduler=client, chunk_size=2, progress=False)
            assert threadpool_info() == before
    assert s.backend == "dask" and s.n_done == 8
    assert fingerprints(tmp_path / "dask") == fingerprints(tmp_path / "local")


def _cli_run_cmd(spec_path, out):
    code = "import sys; from uqbrake.cli import main; sys.exit(main(sys.argv[1:]))"
    return [sys.executable, "-c", code, "run", str(spec_path), "--out", str(out), "--no-progress",
            "--chunk-size", "1"]


def test_sigkill_at_random_points_then_resume_loses_and_duplicates_nothing(tmp_path):
    n = 150
    spec_path = tmp_path / "slow.toml"
    spec_path.write_text(PYTHON.format(fn="slow", n=n))
    out = tmp_path / "store"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    records = out / "records"
    rng = np.random.default_rng(2024)
    thresholds = np.sort(rng.integers(5, n - 10, size=3))
    killed_at = []
    for t in thresholds:
        proc = subprocess.Popen(_cli_run_cmd(spec_path, out), env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE)
        deadline = time.monotonic() + 120
        while proc.poll() is None and time.monotonic() < deadline:
            if records.is_dir() and sum(not f.startswith(".") for f in os.listdir(records)) >= t:
                break
            time.sleep(0.002)
        assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        killed_at.append(sum(not f.startswith(".") for f in os.listdir(records)))
    print("thresholds", thresholds, "records when killed", killed_at)
    assert killed_at == sorted(killed_at) and killed_at[-1] < n
    done = subprocess.run(_cli_run_cmd(spec_path, out), env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    names = [f for f in os.listdir(records)]
    assert not [f for f in names if f.startswith(".")]  # no temporaries left
    design = pd.read_parquet(out / "design.parquet")
    assert sorted(names) == sorted(f"{k}.npz" for k in design["key"])  # each record exactly once
    # and bit-identical to an uninterrupted in-process run
    from uqbrake.study.spec import load_spec

    run_study(load_spec(spec_path), tmp_path / "clean", progress=False)
    assert fingerprints(out) == fingerprints(tmp_path / "clean")
    res = pd.read_parquet(out / "results.parquet")
    assert sorted(set(res["index"])) == list(range(n))


def test_stray_temporary_is_removed_on_open(tmp_path):
    spec = hoffmann_spec(n=3)
    run_study(spec, tmp_path / "s", progress=False)
    stray = tmp_path / "s" / "records" / ".tmp-999-deadbeef.npz"
    stray.write_bytes(b"half a reco")
    s = run_study(spec, tmp_path / "s", progress=False)
    assert not stray.exists() and s.n_computed == 0


def test_cli_sample_writes_the_design(tmp_path, capsys):
    spec_path = tmp_path / "h.toml"
    spec_path.write_text(HOFFMANN.format(n=40, seed=1))
    assert main(["sample", str(spec_path), "--n", "7", "--out", str(tmp_path / "x.csv")]) == 0
    table = pd.read_csv(tmp_path / "x.csv")
    ref = design_table(hoffmann_spec(n=7))
    assert list(table.columns) == ["index", "key", "seed_entropy", "spawn_key", "mu", "k22"]
    assert np.array_equal(table[["mu", "k22"]].to_numpy(), ref[["mu", "k22"]].to_numpy())  # %.17g round-trips
    assert main(["sample", str(spec_path), "--out", str(tmp_path / "x.txt")]) == 2
    assert "expected a file ending in .csv or .parquet" in capsys.readouterr().err


def test_cli_run_and_status(tmp_path, capsys):
    spec_path = tmp_path / "h.toml"
    spec_path.write_text(HOFFMANN.format(n=12, seed=1))
    assert main(["run", str(spec_path), "--out", str(tmp_path / "s"), "--no-progress", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_done"] == 12 and summary["n_computed"] == 12
    assert main(["status", str(tmp_path / "s")]) == 0
    assert "12/12 done, 0 failed, 0 pending" in capsys.readouterr().out
    assert RunStore.read(tmp_path / "s").manifest()["spec_source"] == str(spec_path.resolve())
    assert main(["status", str(tmp_path / "nothing")]) == 2
    assert "not a run store" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text(HOFFMANN.format(n=12, seed=1).replace("high = 0.4", "high = 0.05"))
    assert main(["run", str(bad), "--out", str(tmp_path / "b")]) == 2
    assert "parameters.mu" in capsys.readouterr().err and not (tmp_path / "b").exists()


def test_velocity_law_sample_with_mu_s_below_mu_k_is_refused():
    from uqbrake.study.spec import SpecError

    text = PYTHON.format(fn="slow", n=50).replace("[parameters.mu]", """[friction]
law = "velocity"
[fixed]
v_s = 7.6
[parameters.mu_s]
dist = "uniform"
low = 0.36
high = 0.55
[parameters.mu_k]
dist = "uniform"
low = 0.33
high = 0.39
[parameters.mu]""")
    with pytest.raises(SpecError, match=r"needs mu_s > mu_k in every sample; \d+ samples violate it, first row"):
        design_table(parse_spec(text, source="v.toml"))
    # the paper's ranges (ours and literal readings) never overlap: every sample passes
    ok = text.replace("low = 0.36", "low = 0.39")
    t = design_table(parse_spec(ok, source="v.toml"))
    assert (t["mu_s"] > t["mu_k"]).all()


def test_a_dying_worker_is_recorded_and_the_run_goes_on(tmp_path):
    spec = python_spec("dies_above", n=16)
    s = run_study(spec, tmp_path / "s", workers=2, chunk_size=2, progress=False)
    assert s.n_done + s.n_failed == 16 and s.n_failed >= int((design_table(spec)["mu"] > 0.3).sum()) > 0
    st = RunStore.read(tmp_path / "s").status()
    assert all("BrokenProcessPool" in f["error"] and "lost" in f["error"] for f in st["failures"])


def test_output_options_and_grid_design(tmp_path):
    text = HOFFMANN.format(n=6, seed=1).replace('method = "mc"', 'method = "grid"\nlevels = [3, 2]')
    no_shapes = text + '[output]\nmode_shapes = false\n'
    run_study(parse_spec(no_shapes), tmp_path / "a", progress=False)
    recs = list(RunStore.read(tmp_path / "a").iter_records())
    assert len(recs) == 6 and all(r.mode_shapes.shape == (0, 2) and r.observation_dofs is None for r in recs)
    one_dof = text + '[output]\nobservation_dofs = [1]\n'
    run_study(parse_spec(one_dof), tmp_path / "b", progress=False)
    recs = list(RunStore.read(tmp_path / "b").iter_records())
    assert all(r.mode_shapes.shape == (1, 2) and list(r.observation_dofs) == [1] for r in recs)
    design = pd.read_parquet(tmp_path / "b" / "design.parquet")
    assert sorted(design["mu"].round(12)) == sorted([0.15, 0.15, 0.25, 0.25, 0.35, 0.35])
    assert sorted(set(design["k22"].round(12))) == [1.15, 1.25]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(") ")[1][0] not in "ZX"  # zombies have exited
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs /proc")
def test_sigkill_of_a_pool_run_ends_its_workers_and_resume_completes(tmp_path):
    spec_path = tmp_path / "slow.toml"
    spec_path.write_text(PYTHON.format(fn="slow", n=200))
    out = tmp_path / "store"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    cmd = _cli_run_cmd(spec_path, out)[:-1] + ["5", "--workers", "2"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    records = out / "records"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (records.is_dir() and len(os.listdir(records)) >= 20):
        time.sleep(0.01)
    children = [int(c) for c in Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()]
    assert len(children) >= 2  # the pool's workers (and multiprocessing's resource tracker)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(c) for c in children):
        time.sleep(0.1)
    assert not any(_alive(c) for c in children)
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    design = pd.read_parquet(out / "design.parquet")
    assert sorted(os.listdir(records)) == sorted(f"{k}.npz" for k in design["key"])
