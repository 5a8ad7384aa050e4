"""The ``external`` oracle: a fake solver script plays ABAQUS for Hoffmann's 2-dof model.

The script reads the filled template (``name = value`` lines), writes ``M.mtx``, ``K0.mtx`` (the
structure) and ``Kf.mtx`` (the friction coupling, scaled by ``mu`` in the spec) as plain-text
Matrix Market with ``repr`` values (no imports: each realisation's process starts in tens of ms),
and exits 3 with a stderr line above ``FAKE_MU_MAX`` (default 0.38) to play a crash. The peer
result is the in-process ``hoffmann`` oracle on the same parameters.
"""

import json
import pickle
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from uqbrake.cli import main
from uqbrake.errors import SpecError
from uqbrake.oracles import ExternalOracle, ExternalSolverError, build_oracle
from uqbrake.run.runner import design_table, run_study
from uqbrake.run.store import RunStore, record_key
from uqbrake.study.spec import load_spec, parse_spec

SOLVER = r'''
import os, sys, time
args = sys.argv[1:]
inp, out = args[0], args[args.index("--out") + 1]
if "--sleep" in args:
    time.sleep(float(args[args.index("--sleep") + 1]))
v = {}
for line in open(inp):
    line = line.split("#")[0].strip()
    if "=" in line:
        k, x = line.split("=")
        v[k.strip()] = float(x)
mu = v["mu"]
if mu > float(os.environ.get("FAKE_MU_MAX", "0.38")):
    print("solver: starting", file=sys.stderr)
    print(f"solver: contact did not converge at mu = {mu!r}", file=sys.stderr)
    sys.exit(3)

def write(name, entries):
    with open(os.path.join(out, name), "w") as fh:
        fh.write("%%MatrixMarket matrix coordinate real general\n")
        fh.write(f"2 2 {len(entries)}\n")
        for i, j, a in entries:
            fh.write(f"{i} {j} {a!r}\n")

if "--garbage" in args:
    open(os.path.join(out, "M.mtx"), "w").write("this is not a matrix\n")
else:
    write("M.mtx", [(1, 1, v["m"]), (2, 2, v["m"])])
write("K0.mtx", [(1, 1, v["k11"]), (1, 2, v["k12"]), (2, 1, v["k21"]), (2, 2, v["k22"])])
if "--skip-kf" not in args:
    write("Kf.mtx", [(1, 2, -v["k3"])])
print("solver: done")
'''

TEMPLATE = """# Hoffmann job {index}, key {key} {{a literal brace}}
mu = {mu}
k22 = {k22}
m = {m}
k11 = {k11}
k12 = {k12}
k21 = {k21}
k3 = {k3}
"""

PARAMS = """
[fixed]
m = 1.0
k11 = 1.0
k12 = 0.1
k21 = 0.1
k3 = 1.0
[parameters.mu]
dist = "uniform"
low = 0.1
high = 0.45
[parameters.k22]
dist = "uniform"
low = 1.1
high = 1.3
"""

EXTERNAL = """
[study]
name = "external_hoffmann"
seed = 4
n = {n}
[design]
method = "lhs"
[oracle]
name = "external"
template = "job.txt"
command = [{python}, "solver.py", "{{input}}", "--out", "{{workdir}}"{extra}]
method = "dense"
M = [{{ file = "M.mtx" }}]
K = [{{ file = "K0.mtx" }}, {{ file = "Kf.mtx", scale = "mu" }}]
{oracle_lines}
""" + PARAMS

HOFFMANN = """
[study]
name = "external_hoffmann"
seed = 4
n = {n}
[design]
method = "lhs"
[oracle]
name = "hoffmann"
""" + PARAMS


def write_study(folder: Path, *, n=12, extra="", oracle_lines='workdir = "ext-runs"', template=TEMPLATE) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "solver.py").write_text(SOLVER)
    (folder / "job.txt").write_text(template)
    path = folder / "external.toml"
    path.write_text(EXTERNAL.format(n=n, python=json.dumps(sys.executable), extra=extra, oracle_lines=oracle_lines))
    return path


def hoffmann_eigenvalues(n=12) -> dict:
    spec = parse_spec(HOFFMANN.format(n=n), source="hoffmann.toml")
    oracle = build_oracle(spec)
    return {int(r["index"]): oracle({**spec.fixed, "mu": r["mu"], "k22": r["k22"]}).eigenvalues
            for _, r in design_table(spec, oracle).iterrows()}


def records(store_dir) -> dict:
    return {r.index: r for r in RunStore.read(store_dir).iter_records()}


def test_finished_realisations_equal_the_hoffmann_oracle_and_crashes_are_recorded(tmp_path, capsys, monkeypatch):
    spec_path = write_study(tmp_path / "study")
    spec = load_spec(spec_path)
    summary = run_study(spec, tmp_path / "s", progress=False)
    mu = design_table(spec)["mu"].to_numpy()
    crash = mu > 0.38
    assert 0 < crash.sum() < 12
    assert (summary.n_done, summary.n_failed) == (int((~crash).sum()), int(crash.sum()))
    peer = hoffmann_eigenvalues()
    recs = records(tmp_path / "s")
    for i, rec in recs.items():
        if crash[i]:
            assert rec.status == "failed"
            assert rec.error.startswith("ExternalSolverError: command exited 3 after ")
            assert f"; last stderr line: solver: contact did not converge at mu = {float(mu[i])!r}; workdir kept at " \
                   in rec.error
            assert "\n" not in rec.error
            continue
        assert rec.status == "done" and rec.eigenvalues.shape == peer[i].shape == (2,)
        np.testing.assert_allclose(rec.eigenvalues, peer[i], rtol=1e-12, atol=0)
        assert rec.diagnostics["external_exit_status"] == 0 and rec.diagnostics["n_dof"] == 2
        assert not any(k.startswith("t_") for k in rec.diagnostics)
        assert 0 < rec.timings["t_external_command_s"] < rec.timings["t_realisation_s"]
    # keys leave the seed out (a deterministic solver), and the run settings out of the hash
    row = design_table(spec).iloc[0]
    assert row["key"] == record_key(spec.oracle_dict(), {**spec.fixed, "mu": row["mu"], "k22": row["k22"]}, None)
    assert "workdir" not in spec.oracle_dict()["oracle"] and "timeout_s" not in spec.oracle_dict()["oracle"]
    # status lists the failures
    assert main(["status", str(tmp_path / "s"), "--json"]) == 0
    st = json.loads(capsys.readouterr().out)
    assert sorted(f["index"] for f in st["failures"]) == list(np.flatnonzero(crash))
    assert all("command exited 3" in f["error"] for f in st["failures"])
    # a rerun with the crash gone (and a longer timeout: a run-only setting) retries only the failures
    spec_path.write_text(spec_path.read_text().replace('workdir = "ext-runs"', 'workdir = "ext-runs"\ntimeout_s = 60'))
    monkeypatch.setenv("FAKE_MU_MAX", "1.0")
    again = run_study(load_spec(spec_path), tmp_path / "s", progress=False)
    assert (again.n_computed, again.n_done, again.n_failed) == (int(crash.sum()), 12, 0)
    recs2 = records(tmp_path / "s")
    for i in range(12):
        np.testing.assert_allclose(recs2[i].eigenvalues, peer[i], rtol=1e-12, atol=0)
        if not crash[i]:
            assert recs2[i].fingerprint() == recs[i].fingerprint()


def test_two_workers_give_the_in_process_records(tmp_path):
    spec = load_spec(write_study(tmp_path / "study"))
    oracle = build_oracle(spec)
    assert isinstance(oracle, ExternalOracle) and pickle.loads(pickle.dumps(oracle)) == oracle
    run_study(spec, tmp_path / "one", progress=False)
    run_study(spec, tmp_path / "two", workers=2, chunk_size=2, progress=False)
    one, two = records(tmp_path / "one"), records(tmp_path / "two")
    assert sorted(one) == sorted(two) == list(range(12))
    for i in one:
        assert (one[i].key, one[i].status) == (two[i].key, two[i].status)
        if one[i].status == "done":
            assert one[i].fingerprint() == two[i].fingerprint()
        else:  # the message holds the command's wall time
            assert one[i].error.split(" after ")[0] == two[i].error.split(" after ")[0]


def test_timeout_is_recorded_as_failed_and_its_workdir_kept(tmp_path):
    spec = load_spec(write_study(tmp_path / "study", n=1, extra=', "--sleep", "30"',
                                 oracle_lines='workdir = "ext-runs"\ntimeout_s = 1'))
    t0 = time.perf_counter()
    summary = run_study(spec, tmp_path / "s", progress=False)
    assert time.perf_counter() - t0 < 15
    assert (summary.n_done, summary.n_failed) == (0, 1)
    (rec,) = records(tmp_path / "s").values()
    assert rec.error.startswith("ExternalSolverError: command timed out after 1 s (oracle.timeout_s) and was killed")
    (kept,) = (tmp_path / "study" / "ext-runs").iterdir()
    assert kept.name == f"000000-{rec.key[:12]}" and str(kept) in rec.error
    assert (kept / "job.txt").is_file() and (kept / "command.stderr").is_file()


@pytest.mark.parametrize("keep, kept", [("failed", "failed"), ("none", ""), ("all", "failed done")])
def test_workdirs_are_kept_as_keep_says(tmp_path, keep, kept):
    spec = load_spec(write_study(tmp_path / "study", n=8, oracle_lines=f'workdir = "ext-runs"\nkeep = "{keep}"'))
    run_study(spec, tmp_path / "s", progress=False)
    recs = records(tmp_path / "s").values()
    assert {r.status for r in recs} == {"done", "failed"}
    expected = {f"{r.index:06d}-{r.key[:12]}" for r in recs if r.status in kept.split()}
    runs = tmp_path / "study" / "ext-runs"
    found = {p.name for p in runs.iterdir()} if runs.exists() else set()
    assert found == expected
    for r in recs:
        if r.status == "failed":
            assert r.error.endswith("workdir removed (keep = 'none')") == (keep == "none")
    if keep == "all":
        done = next(r for r in recs if r.status == "done")
        text = (runs / f"{done.index:06d}-{done.key[:12]}" / "job.txt").read_text()
        assert f"mu = {done.params['mu']!r}\n" in text and "{a literal brace}" in text
        assert f"# Hoffmann job {done.index}, key {done.key} " in text


def test_default_workdir_is_a_temporary_folder_removed_after_success(tmp_path, monkeypatch):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    spec = load_spec(write_study(tmp_path / "study", n=6, oracle_lines=""))
    summary = run_study(spec, tmp_path / "s", progress=False)
    failed = [r for r in records(tmp_path / "s").values() if r.status == "failed"]
    assert summary.n_done > 0 and len(failed) == summary.n_failed > 0
    assert sorted(p.name.split("-")[2] for p in scratch.iterdir()) == sorted(f"{r.index:06d}" for r in failed)
    for r in failed:
        assert str(scratch) in r.error


def test_missing_and_unreadable_outputs_name_the_file(tmp_path):
    def oracle(extra):
        return build_oracle(load_spec(write_study(tmp_path / "study", n=1, extra=extra)))

    params = {"mu": 0.2, "k22": 1.2, "m": 1.0, "k11": 1.0, "k12": 0.1, "k21": 0.1, "k3": 1.0}
    res = oracle("")(params)
    assert res.eigenvalues.shape == (2,) and res.diagnostics["n_dof"] == 2
    with pytest.raises(ExternalSolverError, match=r"^command exited 0 after \d+\.\d s but wrote no Kf.mtx "
                                                  r"\(oracle.K\[1\].file\); workdir kept at "):
        oracle(', "--skip-kf"')(params)
    with pytest.raises(ExternalSolverError, match=r"^oracle.M\[0\].file: .*M.mtx.*; workdir kept at "):
        oracle(', "--garbage"')(params)
    bad = ExternalOracle(template_text="", input_name="x", command=("no-such-program-uqbrake",),
                         terms={"M": (("M.mtx", "1"),), "K": (("K.mtx", "1"),)}, workdir=str(tmp_path / "w"))
    with pytest.raises(ExternalSolverError, match=r"command 'no-such-program-uqbrake' could not be started"):
        bad(params)


@pytest.mark.parametrize("template, extra, lines, message", [
    ("mu = {mu}\nk22 = {k22}\np = {pressure}\n", "", "",
     r"oracle.template: expected placeholders among \['k11', 'k12', 'k21', 'k22', 'k3', 'm', 'mu', 'index', "
     r"'key', 'workdir'\]; unknown \['pressure'\], got 'job.txt'"),
    ("mu = {mu\n", "", "", r"oracle.template: expected a str.format template, a literal brace written \{\{ or \}\}"),
    ("mu = {mu:.3q}\n", "", "", r"oracle.template: expected a str.format template of floats and strings"),
    (TEMPLATE, ', "{speed}"', "", r"oracle.command\[5\]: expected placeholders among .*'input'\]; unknown \['speed'\]"),
    (TEMPLATE, "", 'keep = "sometimes"', r"oracle.keep: expected one of \['none', 'failed', 'all'\], got 'sometimes'"),
    (TEMPLATE, "", "timeout_s = 0", r"oracle.timeout_s: expected a number of seconds > 0, got 0"),
    (TEMPLATE, "", 'C = [{ file = "C.txt" }]', r"oracle.C\[0\].file: expected a matrix file ending in one of"),
    (TEMPLATE, "", 'C = [{ file = "../C.mtx" }]', r"oracle.C\[0\].file: expected a file name relative to"),
    (TEMPLATE, "", 'C = [{ file = "C.mtx", scale = "speed" }]', r"oracle.C\[0\].scale: expected names among"),
    (TEMPLATE.replace("k22 = {k22}\n", ""), "", "",
     r"parameters: expected every declared parameter to appear in oracle.template, .*got \['k22'\]"),
])
def test_bad_tables_are_refused_at_load_time_in_one_line(tmp_path, template, extra, lines, message):
    path = write_study(tmp_path / "study", template=template, extra=extra, oracle_lines=lines)
    with pytest.raises(SpecError, match=message) as err:
        load_spec(path)
    assert "\n" not in str(err.value) and str(err.value).startswith(str(path))


def test_template_and_solver_script_are_in_the_study_hash(tmp_path):
    path = write_study(tmp_path / "study")
    spec = load_spec(path)
    (tmp_path / "study" / "solver.py").write_text(SOLVER + "\n# changed\n")
    assert load_spec(path).oracle_dict() != spec.oracle_dict()
    path.write_text(path.read_text().replace('workdir = "ext-runs"', 'workdir = "elsewhere"\nkeep = "all"'))
    (tmp_path / "study" / "solver.py").write_text(SOLVER)
    assert load_spec(path).oracle_dict() == spec.oracle_dict()
    (tmp_path / "study" / "job.txt").write_text(TEMPLATE + "# changed\n")
    with pytest.raises(SpecError, match="oracle.template: expected the file .* as checked when the spec was loaded"):
        build_oracle(spec)
