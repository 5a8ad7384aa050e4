"""Helpers of the reliability suite (tests/test_reliability.py): a paced study, the ``uqbrake run``
command line, finding a run's processes by an environment tag, and the store checks."""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path
from typing import Callable

import pandas as pd

from study_doubles import PACE_ENV
from uqbrake.run.store import RealisationRecord, RunStore

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: Every process of one ``uqbrake run`` launch (the runner and all it starts) inherits this
#: variable with the launch's own value, so its processes can be found in /proc however deep.
TAG_ENV = "UQBRAKE_RELIABILITY_TAG"

PACED = """
[study]
name = "reliability_paced"
seed = 11
n = {n}
[design]
method = "lhs"
[oracle]
name = "python"
function = "study_doubles:paced"
[parameters.mu]
dist = "uniform"
low = 0.1
high = 0.4
"""


def write_paced_spec(path: Path, n: int) -> Path:
    path.write_text(PACED.format(n=n))
    return path


def subprocess_path() -> str:
    """``PYTHONPATH`` for a child: this checkout's package and tests/ (for ``study_doubles``) first."""
    parts = [str(ROOT), str(HERE), *os.environ.get("PYTHONPATH", "").split(os.pathsep)]
    return os.pathsep.join(p for p in parts if p)


def cli_run_cmd(spec_path, out, *, workers: int, chunk_size: int) -> list[str]:
    code = "import sys; from uqbrake.cli import main; sys.exit(main(sys.argv[1:]))"
    return [sys.executable, "-c", code, "run", str(spec_path), "--out", str(out), "--no-progress",
            "--workers", str(workers), "--chunk-size", str(chunk_size)]


def cli_env(tag: str, pace_s: float) -> dict:
    return dict(os.environ, PYTHONPATH=subprocess_path(), **{TAG_ENV: tag, PACE_ENV: repr(float(pace_s))})


# --- processes ------------------------------------------------------------------------------
def alive(pid: int) -> bool:
    """The process exists and has not exited (zombies have)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(") ", 1)[1][0] not in "ZX"
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False


def tagged_pids(tag: str) -> set[int]:
    """Live processes whose environment holds ``TAG_ENV=tag``."""
    needle = f"\0{TAG_ENV}={tag}\0".encode()
    found = set()
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/environ", "rb") as fh:
                env = b"\0" + fh.read() + b"\0"
        except OSError:  # gone, or another user's
            continue
        if needle in env and alive(int(name)):
            found.add(int(name))
    return found


def cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            return fh.read().replace(b"\0", b" ").decode(errors="replace")[:200]
    except OSError:
        return "?"


def has_children(pid: int) -> bool:
    """``pid`` has started a child process (any of its threads)."""
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except FileNotFoundError:
        return False
    for t in tasks:
        try:
            if Path(f"/proc/{pid}/task/{t}/children").read_text().split():
                return True
        except FileNotFoundError:
            continue
    return False


def wait_until(pred: Callable[[], bool], timeout: float, interval: float = 0.05) -> bool:
    """Poll ``pred`` until it holds or ``timeout`` seconds have passed; its last value."""
    deadline = time.monotonic() + timeout
    while True:
        if pred():
            return True
        if time.monotonic() > deadline:
            return False
        time.sleep(interval)


def assert_no_tagged_processes(tag: str, timeout: float = 30.0, what: str = "") -> None:
    """Every process of launch ``tag`` ends within ``timeout`` seconds (the pool's workers watch
    their parent every 0.5 s; the resource tracker ends when its pipe closes)."""
    if not wait_until(lambda: not tagged_pids(tag), timeout, 0.1):
        left = {p: cmdline(p) for p in tagged_pids(tag)}
        for p in left:  # do not leave them running for the next test
            try:
                os.kill(p, signal.SIGKILL)
            except ProcessLookupError:
                pass
        raise AssertionError(f"{what}: processes outlived their parent by {timeout} s: {left}")


# --- the store ------------------------------------------------------------------------------
def record_names(records: Path) -> list[str]:
    """Names of the record files ``records/*.npz`` (temporaries, dot files and others left out)."""
    if not records.is_dir():
        return []
    return sorted(f for f in os.listdir(records) if f.endswith(".npz") and not f.startswith("."))


def count_records(records: Path) -> int:
    try:
        return sum(f.endswith(".npz") and not f.startswith(".") for f in os.listdir(records))
    except FileNotFoundError:
        return 0


def temporaries(out: Path) -> list[str]:
    return sorted(str(p.relative_to(out)) for d in (out, out / "records") if d.is_dir() for p in d.glob(".tmp-*"))


def fingerprints(store_dir) -> dict[str, str]:
    return {r.key: r.fingerprint() for r in RunStore.read(store_dir).iter_records()}


def check_partial_store(out: Path, reference: dict[str, str]) -> set[str]:
    """Every record file the store holds is a finished record, whole (it loads), of a design key,
    and bit-identical to the reference's; returns their names."""
    names = record_names(out / "records")
    assert not [f for f in names if f.endswith(".failed.npz")], names
    for f in names:
        rec = RealisationRecord.from_file(out / "records" / f)
        assert f == f"{rec.key}.npz" and rec.status == "done"
        assert rec.fingerprint() == reference[rec.key], f
    return set(names)


def assert_complete_store(out: Path, reference_dir: Path, n: int) -> None:
    """The store holds exactly one finished record per design key, no temporaries, records
    bit-identical to the reference store's, and a results table equal to the reference's."""
    design = pd.read_parquet(out / "design.parquet")
    assert list(design["index"]) == list(range(n))
    assert design.equals(pd.read_parquet(reference_dir / "design.parquet"))
    assert temporaries(out) == []
    assert record_names(out / "records") == sorted(f"{k}.npz" for k in design["key"])
    assert fingerprints(out) == fingerprints(reference_dir)
    st = RunStore.read(out).status()
    assert (st["n_design"], st["n_done"], st["n_failed"], st["n_pending"]) == (n, n, 0, 0)
    res = pd.read_parquet(out / "results.parquet")
    assert sorted(set(res["index"])) == list(range(n))
    pd.testing.assert_frame_equal(res, pd.read_parquet(reference_dir / "results.parquet"), check_exact=True)
