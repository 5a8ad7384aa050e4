"""Reliability of the run store under process death: runs SIGKILLed at random points, then resumed.

The guarantees these tests keep, for a study run by ``uqbrake run`` / :func:`run_study`:

* **No record lost**: every record a killed run wrote is still there, whole, after the kill; a
  resume computes only what is missing and then every design row has its record.
* **None duplicated**: the store ends with exactly one finished record file per design key
  (``records/KEY.npz``), no failed records and no temporaries (``.tmp-*``).
* **Bit-identical**: every record (:meth:`RealisationRecord.fingerprint`), ``design.parquet`` and
  ``results.parquet`` equal those of one uninterrupted in-process run, however often, wherever
  and with which chunk size the runs were killed.
* **No orphan workers**: when the runner is SIGKILLed, no process it started (pool workers,
  multiprocessing's resource tracker) outlives it for more than a few seconds; a finished run
  leaves none behind either.
* **A lost Dask worker costs nothing but time**: a SIGKILLed worker of a loopback
  ``distributed`` cluster is restarted by its nanny and its tasks are run again, by the scheduler
  itself or, where the scheduler gives them up (``KilledWorker``), by a resume; the records are
  the same as a local run's.

Kill points are drawn by seeded generators (``numpy.random.default_rng``); what is asserted holds
wherever a kill lands. The fast tests run with the rest; the slow variants (more trials, larger
studies) run with ``python -m pytest -m slow tests/test_reliability.py``. Other files in the store's
root (a writer lock, a ledger, a quarantine folder) are tolerated: only ``records/*.npz`` names
are compared.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from reliability_helpers import (
    alive,
    assert_complete_store,
    assert_no_tagged_processes,
    check_partial_store,
    cli_env,
    cli_run_cmd,
    count_records,
    fingerprints,
    has_children,
    subprocess_path,
    tagged_pids,
    wait_until,
    write_paced_spec,
)
from study_doubles import PACE_ENV
from uqbrake.run.runner import run_study
from uqbrake.run.store import RunStore
from uqbrake.study.spec import load_spec

pytestmark = pytest.mark.skipif(not Path("/proc/self/environ").is_file(), reason="needs Linux /proc")

PACE_S = 0.02  # nap of the paced oracle per realisation in the killed runs [s]
CHUNK_SIZES = (1, 2, 3, 5, 8)


def _reference(tmp_path, monkeypatch, n):
    """An uninterrupted in-process run of the paced study (nap 0: records do not depend on it)."""
    spec_path = write_paced_spec(tmp_path / "paced.toml", n)
    monkeypatch.setenv(PACE_ENV, "0")
    ref_dir = tmp_path / "reference"
    s = run_study(load_spec(spec_path), ref_dir, progress=False)
    assert (s.n_done, s.n_failed, s.backend) == (n, 0, "in-process")
    monkeypatch.delenv(PACE_ENV)
    return spec_path, ref_dir, fingerprints(ref_dir)


def _launch_and_kill(cmd, out, n, phase, threshold, tag, log_path):
    """Start ``uqbrake run`` and SIGKILL it at ``phase``:

    * ``"records"``: once ``threshold`` record files exist,
    * ``"spawn"``: once the runner has started a child (its pool is starting up),
    * ``"end"``: once all ``n`` record files exist (it builds results.parquet, or has exited);
      never for a store complete before the launch (a kill at once would end a bare interpreter).

    Returns ``(landed, tagged)``: whether the kill ended the run (else it had finished: exit 0)
    and the run's processes just before the kill.
    """
    records = out / "records"
    complete_before = count_records(records) >= n
    with open(log_path, "wb") as err:
        proc = subprocess.Popen(cmd, env=cli_env(tag, PACE_S), stdout=subprocess.DEVNULL, stderr=err)
    trigger = {
        "records": lambda: count_records(records) >= threshold,
        "spawn": lambda: has_children(proc.pid),
        "end": lambda: not complete_before and count_records(records) >= n,
    }[phase]
    tagged: set[int] = set()
    deadline = time.monotonic() + 240
    try:
        while proc.poll() is None:
            if trigger():
                tagged = tagged_pids(tag)
                os.kill(proc.pid, signal.SIGKILL)
                break
            assert time.monotonic() < deadline, f"{phase} {threshold}: no kill point in 240 s"
            time.sleep(0.003)
        rc = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # the kill may come a moment after the run exited by itself: then it found nothing to end
    assert rc in (0, -signal.SIGKILL), f"exit {rc}: {Path(log_path).read_text()[-3000:]}"
    if rc == 0:
        assert count_records(records) == n
    return rc == -signal.SIGKILL, tagged


def kill_resume_trial(workdir: Path, spec_path: Path, n: int, reference: dict, ref_dir: Path, seed, n_kills: int,
                      phases: tuple[str, ...] | None = None):
    """One trial: ``n_kills`` runs of ``uqbrake run --workers 2`` SIGKILLed at seeded points (the
    first mid-way through a fresh store, the others while resuming it), then a resume to the end.
    The kills' phases (see :func:`_launch_and_kill`) are ``phases`` or, by default, drawn: the
    first ``"records"``, the others ``"records"`` (1/2), ``"spawn"`` (1/4) or ``"end"`` (1/4).
    After each kill: nothing lost (every record whole and bit-identical, none fewer than before)
    and none of the run's processes alive. At the end: :func:`assert_complete_store`."""
    rng = np.random.default_rng(seed)
    chunk = int(rng.choice(CHUNK_SIZES))
    workdir.mkdir(parents=True, exist_ok=True)
    out = workdir / "store"
    records = out / "records"
    cmd = cli_run_cmd(spec_path, out, workers=2, chunk_size=chunk)
    log = [f"seed {seed}: chunk size {chunk}"]
    landed_mid_run = 0
    kept: set[str] = set()
    for k in range(n_kills):
        before = count_records(records)
        left = n - before
        drawn = "records" if k == 0 else str(rng.choice(["records", "records", "spawn", "end"]))
        phase = phases[k] if phases is not None else drawn
        if phase == "records" and left < 2:
            phase = "end"
        # a threshold in the first three quarters of what is left (the first: of the first half)
        span = max(1, (left // 2) if k == 0 else (3 * left) // 4)
        threshold = before + int(rng.integers(1, span + 1)) if phase == "records" else None
        tag = uuid.uuid4().hex
        t_launch = time.monotonic()
        landed, tagged = _launch_and_kill(cmd, out, n, phase, threshold, tag, workdir / f"run{k}.log")
        at_kill = count_records(records)
        if landed and phase == "records" and left > 1:
            # the pool was running: the tag finds its processes, so "none outlive" means something
            assert len(tagged) >= 2, (phase, threshold, tagged)
        t_kill = time.monotonic()
        assert_no_tagged_processes(tag, what=f"kill {k} ({phase})")
        t_gone = time.monotonic()
        now = check_partial_store(out, reference)
        assert kept <= now, sorted(kept - now)  # no record lost
        kept = now
        landed_mid_run += landed and len(now) < n
        log.append(f"kill {k}: {phase} {threshold or ''} -> {'killed' if landed else 'finished first'} with "
                   f"{before} -> {at_kill} records after {t_kill - t_launch:.1f} s; its {len(tagged)} processes "
                   f"gone {t_gone - t_kill:.1f} s later")
    # the first kill comes with at least half of the study still to do
    assert landed_mid_run >= 1, log
    tag = uuid.uuid4().hex
    done = subprocess.run(cmd, env=cli_env(tag, PACE_S), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert_no_tagged_processes(tag, what="finished run")
    assert_complete_store(out, ref_dir, n)
    log.append(f"resume: {done.stdout.strip()}")
    print("\n  ".join(log))


def test_sigkilled_pool_runs_resume_to_the_uninterrupted_records(tmp_path, monkeypatch):
    """One seeded trial: a kill at a record count in the fresh run, one while the resume starts its
    pool, the resume to the end. (Each launch of a two-worker run spends seconds starting up:
    its runner and both workers import the package; so the fast variant has one trial and kills
    the resume before its workers have imported it; the slow one has ten, with drawn phases.)"""
    n = 120
    spec_path, ref_dir, reference = _reference(tmp_path, monkeypatch, n)
    kill_resume_trial(tmp_path / "trial", spec_path, n, reference, ref_dir, seed=[2024, 0], n_kills=2,
                      phases=("records", "spawn"))


@pytest.mark.slow
def test_sigkilled_pool_runs_resume_to_the_uninterrupted_records_many_trials(tmp_path, monkeypatch):
    """Ten seeded trials of two to four kills each (chunk sizes and kill phases drawn too)."""
    n = 300
    spec_path, ref_dir, reference = _reference(tmp_path, monkeypatch, n)
    seeds = np.random.default_rng(7).integers(0, 2**31, size=10)
    for trial, s in enumerate(seeds):
        n_kills = int(np.random.default_rng(int(s)).integers(2, 5))
        kill_resume_trial(tmp_path / f"trial{trial}", spec_path, n, reference, ref_dir,
                          seed=[int(s), trial], n_kills=n_kills)


# --- Dask ------------------------------------------------------------------------------------
@pytest.mark.parametrize("allowed_failures", [None, 0], ids=["default", "allowed-failures-0"])
def test_a_sigkilled_dask_worker_costs_nothing_but_time(tmp_path, monkeypatch, allowed_failures):
    """SIGKILL one of two nanny-managed workers of a loopback cluster while it computes.

    What ``distributed`` does (scheduler.remove_worker): the nanny sees its worker process exit,
    unregisters it and starts a new one; the scheduler marks each task the dead worker was
    processing as *suspicious* once and, while a task's count is at most
    ``distributed.scheduler.allowed-failures`` (default 3), sends it to another worker. So with
    the default the run itself loses nothing: every chunk comes back and no record fails. With
    ``allowed-failures = 0`` those tasks err with ``KilledWorker``; the runner records each of
    their realisations as failed ("... lost") and a resume computes exactly those. (Finished tasks
    whose records the runner has written are released, so the dead worker's copies of them are
    not computed again.)
    """
    distributed = pytest.importorskip("distributed")
    import dask

    # The test's own client is the default client, on another event loop than the runner's own
    # client: the runner tracks its futures on its client's loop (``as_completed(loop=...)``);
    # without it, a future recomputed after the kill failed its gather ("RuntimeError:
    # <asyncio.locks.Event ...> is bound to a different event loop") and its chunk was recorded as
    # lost (1 run in 12 here).
    n, chunk = 40, 2
    spec_path, ref_dir, reference = _reference(tmp_path, monkeypatch, n)
    spec = load_spec(spec_path)
    monkeypatch.setenv(PACE_ENV, "0.05")  # inherited by the workers the nannies spawn
    monkeypatch.setenv("PYTHONPATH", subprocess_path())
    out = tmp_path / "dask"
    cfg = {} if allowed_failures is None else {"distributed.scheduler.allowed-failures": allowed_failures}
    seen, victim = [], {}
    t0 = time.monotonic()
    with dask.config.set(cfg), distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                                        dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        allowed = cluster.scheduler.allowed_failures
        assert allowed == (3 if allowed_failures is None else allowed_failures)
        pids = client.run(os.getpid)  # {worker address: pid}
        assert len(pids) == 2

        def on_record(rec):
            seen.append(rec.key)
            if not victim and len(seen) >= 2 * chunk:  # both workers busy, 16 of 20 tasks to go
                processing = client.processing()
                addr = max(sorted(processing), key=lambda a: len(processing[a]))
                assert processing[addr], processing
                victim.update(addr=addr, pid=pids[addr], processing=len(processing[addr]), after=len(seen))
                os.kill(pids[addr], signal.SIGKILL)

        s = run_study(spec, out, scheduler=cluster.scheduler_address, chunk_size=chunk, progress=False,
                      on_record=on_record)
        assert victim and wait_until(lambda: not alive(victim["pid"]), 30)
        # tasks the dead worker was processing, each counted once
        suspicious = sum(tp.suspicious for tp in cluster.scheduler.task_prefixes.values())
        assert suspicious >= 1
        assert s.n_computed == n and len(seen) == n == len(set(seen))  # one record per row, none twice
        failures = RunStore.read(out).status()["failures"]
        if allowed > 0:
            # retried by the scheduler on the other worker: nothing failed, nothing to resume
            assert (s.n_done, s.n_failed) == (n, 0) and failures == [], [f["error"] for f in failures]
        else:
            assert s.n_failed == chunk * suspicious and s.n_done == n - s.n_failed
            assert all("KilledWorker" in f["error"] and "lost" in f["error"] for f in failures)
            r = run_study(spec, out, scheduler=cluster.scheduler_address, chunk_size=chunk, progress=False)
            assert (r.n_computed, r.n_done, r.n_failed) == (s.n_failed, n, 0)
        # the nanny has replaced the dead worker
        client.wait_for_workers(2, timeout=60)
        now = client.run(os.getpid)
        assert len(now) == 2 and victim["pid"] not in now.values()
        every_pid = set(pids.values()) | set(now.values())
    assert wait_until(lambda: not any(alive(p) for p in every_pid), 30)  # no worker outlives the cluster
    assert_complete_store(out, ref_dir, n)
    print(f"\n  allowed-failures {allowed}: killed {victim}; {suspicious} suspicious "
          f"task(s); first run {s.n_done} done, {s.n_failed} failed; {time.monotonic() - t0:.1f} s")
