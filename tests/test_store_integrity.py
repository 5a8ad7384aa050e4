"""A store that heals and refuses: damaged records are found (by size, and by SHA-256), refused by
every reader with one line naming the record and the repair command, moved to quarantine and
computed again by the next run; one writer at a time (a lock naming its holder, stale entries of
killed writers taken over); readers see a consistent snapshot while a writer runs."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from test_runner import HOFFMANN, PYTHON, fingerprints, hoffmann_spec
from uqbrake.analysis.occurrence import read_study
from uqbrake.cli import main
from uqbrake.run.ledger import LEDGER_NAME, read_ledger
from uqbrake.run.lock import StoreBusy, WriterLock, live_writer, read_holder
from uqbrake.run.runner import run_study
from uqbrake.run.store import RunStore, StoreError

HERE = Path(__file__).resolve().parent


@pytest.fixture()
def store12(tmp_path):
    """A finished 12-realisation Hoffmann store, its spec file, and a clean reference copy."""
    spec_path = tmp_path / "h.toml"
    spec_path.write_text(HOFFMANN.format(n=12, seed=1))
    assert main(["run", str(spec_path), "--out", str(tmp_path / "s"), "--no-progress"]) == 0
    run_study(hoffmann_spec(n=12), tmp_path / "ref", progress=False)
    return tmp_path / "s", spec_path, fingerprints(tmp_path / "ref")


def _records(root):
    return sorted((Path(root) / "records").glob("*.npz"))


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_every_record_has_its_ledger_line(store12):
    root, _, ref = store12
    sums = read_ledger(root)
    files = _records(root)
    assert sorted(sums) == [p.name for p in files]
    assert all(sums[p.name].size == p.stat().st_size for p in files)
    assert RunStore.read(root).verify(deep=True) == []
    assert fingerprints(root) == ref


def test_truncated_and_emptied_records_are_reported_refused_quarantined_and_recomputed(store12, capsys):
    root, spec_path, ref = store12
    a, b = _records(root)[:2]
    a.write_bytes(a.read_bytes()[:200])
    b.write_bytes(b"")
    capsys.readouterr()
    # status: found by size, exit 1, the two rows named
    assert main(["status", str(root), "--json"]) == 1
    st = json.loads(capsys.readouterr().out)
    assert (st["n_done"], st["n_damaged"], st["n_pending"], st["n_design"]) == (10, 2, 0, 12)
    assert sorted(d["name"] for d in st["damaged"]) == sorted([a.name, b.name])
    assert st["repair"] == f"uqbrake run {spec_path.resolve()} --out {root}"
    # every reader refuses with one line naming a damaged record and the repair command
    for argv in (["track", str(root)], ["analyze", str(root), "--json", str(root.parent / "a.json")],
                 ["fit", str(root), "--json", str(root.parent / "f.json")], ["report", str(root)]):
        assert main(argv) == 2, argv
        line = _one_line(capsys.readouterr().err)
        assert "is damaged" in line and "Repair: uqbrake run" in line, line
        assert a.name in line or b.name in line
        assert "1 more damaged" in line
    assert not (root.parent / "a.json").exists() and not (root.parent / "f.json").exists()
    # the run moves both aside, says so, and computes exactly those two again
    assert main(["run", str(spec_path), "--out", str(root), "--no-progress", "--json"]) == 0
    out = capsys.readouterr()
    summary = json.loads(out.out)
    assert summary["n_computed"] == 2 and summary["n_done"] == 12
    assert sorted(q["name"] for q in summary["quarantined"]) == sorted([a.name, b.name])
    assert out.err.count("moved to") == 2
    quarantined = sorted(p.name.split(".")[0] for p in (root / "quarantine").iterdir())
    assert quarantined == sorted([a.stem, b.stem])
    assert len(RunStore.read(root).manifest()["quarantined"]) == 2
    assert fingerprints(root) == ref  # bit-identical to an undamaged run
    assert RunStore.read(root).verify(deep=True) == []


def test_bytes_changed_in_place_need_the_checksum(store12, capsys):
    root, spec_path, ref = store12
    p = _records(root)[3]
    data = bytearray(p.read_bytes())
    data[len(data) // 2] ^= 0xFF
    p.write_bytes(bytes(data))
    store = RunStore.read(root)
    assert store.verify() == []  # the size still matches
    [damage] = store.verify(deep=True)
    assert damage.name == p.name and "SHA-256" in damage.reason
    assert store.status(deep=True)["n_damaged"] == 1
    with pytest.raises(StoreError, match=rf"record {p.name} \(design row \d+\) is damaged: SHA-256"):
        read_study(root)  # readers hash what they read
    s = run_study(hoffmann_spec(n=12), root, progress=False)
    assert s.n_computed == 1 and [q["name"] for q in s.quarantined] == [p.name]
    assert fingerprints(root) == ref


def test_a_store_written_before_the_ledger_is_read_checked_and_given_one(store12):
    root, _, ref = store12
    (root / LEDGER_NAME).unlink()
    store = RunStore.read(root)
    assert store.verify() == [] and store.verify(deep=True) == []
    assert fingerprints(root) == ref  # readable as it is
    victim = _records(root)[5]
    victim.write_bytes(b"")
    [d] = store.verify()
    assert d.name == victim.name and "not in the ledger" in d.reason
    s = run_study(hoffmann_spec(n=12), root, progress=False)
    assert s.n_computed == 1
    assert sorted(read_ledger(root)) == [p.name for p in _records(root)]  # every record now has its line
    assert fingerprints(root) == ref


def test_a_ledger_line_cut_by_a_kill_and_a_line_without_its_record(store12):
    root, _, ref = store12
    victim = _records(root)[0]
    victim.unlink()  # as if killed after the line was appended and before the record was moved in
    with open(root / LEDGER_NAME, "ab") as fh:
        fh.write(b'{"name": "ffffffffffffffffffffffffffffffff.npz", "si')  # a kill in the middle of an append
    store = RunStore.read(root)
    assert store.verify() == []
    st = store.status()
    assert (st["n_done"], st["n_pending"], st["n_damaged"]) == (11, 1, 0)
    s = run_study(hoffmann_spec(n=12), root, progress=False)
    assert s.n_computed == 1 and s.quarantined == ()
    assert (root / LEDGER_NAME).read_bytes().endswith(b"\n")
    assert all(json.loads(ln) for ln in (root / LEDGER_NAME).read_text().splitlines())
    assert fingerprints(root) == ref


def test_a_damaged_manifest_is_one_line(store12, capsys):
    root, _, _ = store12
    (root / "manifest.json").write_text('{"study": "x", ')
    assert main(["status", str(root)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "manifest.json is damaged" in line


# --- one writer at a time ----------------------------------------------------------------------
def test_a_second_writer_is_refused_naming_the_holder_and_changes_nothing(tmp_path):
    spec = hoffmann_spec(n=6)
    root = tmp_path / "s"
    run_study(spec, root, progress=False)
    design = pd.read_parquet(root / "design.parquet")
    with WriterLock(root):
        holder = live_writer(root)
        assert holder is not None and holder.pid == os.getpid()
        with pytest.raises(StoreBusy, match=rf"is being written by PID {os.getpid()} on host .* one writer at a time"):
            run_study(spec.with_n(20), root, progress=False)
    assert pd.read_parquet(root / "design.parquet").equals(design)  # the design did not change
    assert live_writer(root) is None and read_holder(root) is None  # released and cleared


def test_wait_takes_the_store_when_the_writer_finishes(tmp_path):
    spec = hoffmann_spec(n=6)
    root = tmp_path / "s"
    run_study(spec, root, progress=False)
    lock = WriterLock(root).__enter__()
    threading.Timer(0.5, lock.__exit__, args=(None, None, None)).start()
    t0 = time.monotonic()
    s = run_study(spec.with_n(8), root, progress=False, wait_s=30)
    assert 0.3 < time.monotonic() - t0 < 25 and s.n_done == 8 and s.n_computed == 2
    with WriterLock(root):
        with pytest.raises(StoreBusy, match=r"after waiting 0.2 s"):
            run_study(spec, root, progress=False, wait_s=0.2)


def _cli(*args):
    code = "import sys; from uqbrake.cli import main; sys.exit(main(sys.argv[1:]))"
    return [sys.executable, "-c", code, *map(str, args)]


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))


def _wait_for_records(root, count, proc, timeout=120):
    records = Path(root) / "records"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if records.is_dir() and sum(n.endswith(".npz") for n in os.listdir(records)) >= count:
            return
        time.sleep(0.01)
    raise AssertionError(f"no {count} records in time: {proc.poll()=}")


SLOWER = """
import time
from study_doubles import slow


def slower(params, seed=None):
    time.sleep(0.025)
    return slow(params, seed=seed)
"""


def test_two_concurrent_writers_and_a_reader_while_one_runs(tmp_path):
    n = 300  # about 9 s of work: time for a second writer (a new Python process) to start
    (tmp_path / "slower_double.py").write_text(SLOWER)
    spec_path = tmp_path / "slow.toml"
    spec_path.write_text(PYTHON.format(fn="slow", n=n).replace("study_doubles:slow", "slower_double:slower"))
    root = tmp_path / "s"
    env = dict(_env(), PYTHONPATH=os.pathsep.join([str(tmp_path), _env()["PYTHONPATH"]]))
    first = subprocess.Popen(_cli("run", spec_path, "--out", root, "--no-progress", "--chunk-size", "1"), env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for_records(root, 10, first)
    # a second writer, same n or another n: refused in one line, exit 2, the design untouched
    for extra in ([], ["--n", "1000"]):
        second = subprocess.run(_cli("run", spec_path, "--out", root, "--no-progress", *extra), env=env,
                                capture_output=True, text=True, timeout=120)
        if first.poll() is not None:
            pytest.skip("the first writer finished before the second started (machine too fast for this test)")
        assert second.returncode == 2, second.stderr
        line = _one_line(second.stderr)
        assert f"is being written by PID {first.pid}" in line, line
        assert len(pd.read_parquet(root / "design.parquet")) == n
    # a reader meanwhile: a consistent snapshot every time
    seen_writer = False
    while first.poll() is None:
        st = RunStore.read(root).status(max_failures=0)
        assert st["n_done"] + st["n_failed"] + st["n_pending"] + st["n_damaged"] == st["n_design"] == n
        assert st["n_damaged"] == 0
        seen_writer |= st["writer"] is not None and f"PID {first.pid}" in st["writer"]
        time.sleep(0.05)
    assert first.returncode == 0, first.stderr
    assert seen_writer
    st = RunStore.read(root).status()
    assert (st["n_done"], st["n_records"], st["writer"]) == (n, n, None)


def test_a_killed_writers_lock_entry_is_taken_over(tmp_path, capsys):
    spec_path = tmp_path / "slow.toml"
    spec_path.write_text(PYTHON.format(fn="slow", n=200))
    root = tmp_path / "s"
    proc = subprocess.Popen(_cli("run", spec_path, "--out", root, "--no-progress", "--chunk-size", "1"), env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _wait_for_records(root, 5, proc)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    left = read_holder(root)
    assert left is not None and left.pid == proc.pid  # the entry stays behind ...
    assert live_writer(root) is None  # ... but names no live process
    sys.path.insert(0, str(HERE))
    assert main(["run", str(spec_path), "--out", str(root), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert f"took over {root}/writer.lock from PID {proc.pid}" in err
    design = pd.read_parquet(root / "design.parquet")
    assert sorted(p.name for p in _records(root)) == sorted(f"{k}.npz" for k in design["key"])
    assert RunStore.read(root).verify(deep=True) == []


def test_status_keeps_its_counts_consistent_with_a_damaged_failure(tmp_path):
    spec_text = PYTHON.format(fn="fails_above", n=10)
    from uqbrake.study.spec import parse_spec

    spec = parse_spec(spec_text, source="f.toml")
    run_study(spec, tmp_path / "s", progress=False)
    store = RunStore.read(tmp_path / "s")
    failed = sorted((tmp_path / "s" / "records").glob("*.failed.npz"))
    assert failed
    failed[0].write_bytes(b"")
    st = store.status()
    assert st["n_damaged"] == 1 and st["n_done"] + st["n_failed"] + st["n_damaged"] + st["n_pending"] == 10
    s = run_study(spec, tmp_path / "s", progress=False)
    assert [q["name"] for q in s.quarantined] == [failed[0].name]
    assert np.isclose(s.n_failed, len(failed))


def test_run_study_itself_creates_nothing_for_a_bad_out_or_an_unreachable_scheduler(tmp_path):
    import socket

    from uqbrake.errors import UqbrakeError

    spec = hoffmann_spec(n=4)
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(UqbrakeError, match="is a file; expected a folder"):
        run_study(spec, tmp_path / "file.txt", progress=False)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.monotonic()
    with pytest.raises(UqbrakeError, match=rf"tcp://127.0.0.1:{port}: no Dask scheduler reachable"):
        run_study(spec, tmp_path / "new", scheduler=f"tcp://127.0.0.1:{port}", progress=False)
    assert time.monotonic() - t0 < 10 and not (tmp_path / "new").exists()
    with pytest.raises(UqbrakeError, match="expected an address like tcp://host:8786"):
        run_study(spec, tmp_path / "new", scheduler="localhost:8786", progress=False)
    assert not (tmp_path / "new").exists()
