"""Run a study: map its realisations over workers into a resumable :class:`~uqbrake.run.store.RunStore`.

* Seeds: realisation ``i`` gets ``numpy.random.SeedSequence(spec.seed).spawn(n)[i]`` (spawn key
  ``(i,)``), so its result does not depend on which worker runs it, nor on how many there are.
* Backends: in-process (``workers=1``), a local process pool (``workers=N``), or a Dask
  ``distributed`` cluster (``scheduler="tcp://host:port"`` or a ``distributed.Client``).
  Realisations travel in chunks, so cheap oracles are not swamped by task overhead.
* Threads: every realisation is computed with one BLAS/OpenMP thread. In the runner's process
  the limit holds for the run only and the caller's settings are restored after it
  (:func:`~uqbrake.run.threads.blas_threads`); the pool's worker processes and Dask worker
  processes that run a study's tasks are pinned for good
  (:func:`~uqbrake.run.threads.pin_blas_threads`).
* Failures: any exception of the oracle is caught per realisation, retried ``retries`` times
  (attempt ``k > 0`` uses the seed's child ``spawn_key + (k,)``), then recorded with its message;
  the run goes on.
* Resume: records already in the store are never recomputed; failed ones are tried again.
  The parent process writes every record (workers need no access to the store's folder).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from uqbrake.errors import UqbrakeError
from uqbrake.inputs.design import grown_unit_design, map_to_inputs
from uqbrake.oracles import build_oracle
from uqbrake.run.lock import WriterLock
from uqbrake.run.store import RealisationRecord, RunStore, jsonable, record_key
from uqbrake.run.threads import blas_threads, pin_blas_threads

__all__ = ["RunSummary", "SchedulerUnavailable", "design_table", "run_study", "run_chunk", "realisation_seeds"]


@dataclass(frozen=True)
class RunSummary:
    """What one call of :func:`run_study` did (counts are design rows).

    Attributes
    ----------
    store : str
        The store folder.
    n_design : int
        Design rows of the study.
    n_computed : int
        Realisations this call computed (finished or failed).
    n_done, n_failed : int
        Design rows with a finished record, and with only a failed one, after this call.
    n_skipped : int
        Design rows not computed by this call (already finished, or failed and not retried).
    wall_s : float
        Wall time of the call [s].
    backend : str
        ``"in-process"``, ``"process-pool(N)"`` or ``"dask"``.
    quarantined : tuple of dict
        Damaged record files this call moved to the store's ``quarantine/`` folder and computed
        again: ``{name, reason}`` each.
    stale_lock : str or None
        The earlier writer whose lock entry this call found left behind (it had died), if any.
    design_sizes : tuple of int
        The sizes the store's design grew through (:mod:`uqbrake.run.growth`).
    grown_from : int or None
        The design's size before this call, when this call grew it.
    n_orphaned : int
        Finished records left outside the design by ``new_design``.
    """

    store: str
    n_design: int
    n_computed: int
    n_done: int
    n_failed: int
    n_skipped: int
    wall_s: float
    backend: str
    quarantined: tuple = ()
    stale_lock: str | None = None
    design_sizes: tuple = ()
    grown_from: int | None = None
    n_orphaned: int = 0

    def to_dict(self) -> dict:
        """The fields as a JSON-ready dictionary (the ``last_run`` entry of the store's manifest)."""
        return dict(self.__dict__)


def realisation_seeds(seed: int, n: int) -> list[np.random.SeedSequence]:
    """The per-realisation seeds of a study.

    Parameters
    ----------
    seed : int
        The study's seed.
    n : int
        Number of realisations.

    Returns
    -------
    list of numpy.random.SeedSequence
        ``SeedSequence(seed).spawn(n)``: child ``i`` has spawn key ``(i,)``.
    """
    return np.random.SeedSequence(int(seed)).spawn(int(n))


def _oracle_uses_seed(oracle) -> bool:
    from uqbrake.oracles import ExternalOracle, HoffmannOracle, MatricesOracle

    if isinstance(oracle, (HoffmannOracle, ExternalOracle)):
        return False
    if isinstance(oracle, MatricesOracle):
        return oracle.method != "dense"
    return True


def design_table(spec, oracle=None, sizes=None):
    """The design of ``spec``: one row per realisation.

    Parameters
    ----------
    spec : StudySpec
    oracle : callable, optional
        The study's oracle (default :func:`~uqbrake.oracles.registry.build_oracle` of ``spec``); it
        decides whether the record keys include the seed.
    sizes : sequence of int, optional
        The sizes the design grew through, the last one ``spec.n``
        (:func:`~uqbrake.inputs.design.grown_unit_design`; default ``(spec.n,)``: not grown).

    Returns
    -------
    pandas.DataFrame
        Columns ``index``, ``key``, ``seed_entropy``, ``spawn_key`` (str, comma-separated), one
        column per uncertain parameter.

    Raises
    ------
    SpecError
        A velocity friction law gets a sample with ``mu_s <= mu_k`` (the marginals' supports overlap).
    """
    import pandas as pd

    oracle = build_oracle(spec) if oracle is None else oracle
    names = list(spec.parameters)
    sizes = (spec.n,) if sizes is None else tuple(int(k) for k in sizes)
    if sizes[-1] != spec.n:
        raise ValueError(f"design sizes {list(sizes)} must end with the spec's n = {spec.n}")
    U = grown_unit_design(spec.design.method, sizes, len(names), seed=spec.seed,
                          optimization=spec.design.optimization, levels=spec.design.levels)
    X = map_to_inputs(U, spec.parameters)
    if spec.friction_law == "velocity":
        cols = {k: (X[:, names.index(k)] if k in names else np.full(spec.n, spec.fixed[k])) for k in ("mu_s", "mu_k")}
        bad = np.flatnonzero(~(cols["mu_s"] > cols["mu_k"]))
        if bad.size:
            i = int(bad[0])
            from uqbrake.study.spec import SpecError

            raise SpecError(f"{spec.source_path or spec.name}: parameters.mu_s, parameters.mu_k: the velocity "
                            f"friction law needs mu_s > mu_k in every sample; {bad.size} samples violate "
                             f"it, first row {i}: mu_s = {cols['mu_s'][i]!r}, mu_k = {cols['mu_k'][i]!r}")
    seeds = realisation_seeds(spec.seed, spec.n)
    uses_seed = _oracle_uses_seed(oracle)
    odict = spec.oracle_dict()
    keys = []
    for i in range(spec.n):
        params = {**spec.fixed, **{k: float(X[i, j]) for j, k in enumerate(names)}}
        ss = seeds[i]
        keys.append(record_key(odict, params, (ss.entropy, ss.spawn_key) if uses_seed else None))
    df = pd.DataFrame({"index": np.arange(spec.n, dtype=np.int64), "key": keys,
                       "seed_entropy": [int(s.entropy) for s in seeds],
                       "spawn_key": [",".join(map(str, s.spawn_key)) for s in seeds]})
    for j, k in enumerate(names):
        df[k] = X[:, j]
    return df


# --- the worker side -------------------------------------------------------------------------
def _worker_init(parent_pid: int) -> None:
    """Process-pool worker set-up: one BLAS thread for good (the runner started this process), and
    exit when the parent dies (a SIGKILLed runner would otherwise leave its workers computing
    queued chunks nobody collects)."""
    import threading

    pin_blas_threads(1)

    def watch():
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, daemon=True, name="uqbrake-parent-watch").start()


def _run_one(oracle, item, retries: int, keep_shapes: bool) -> RealisationRecord:
    from uqbrake.version import __version__

    index, key, params, entropy, spawn_key = item
    err = None
    t0 = time.perf_counter()
    # an oracle with ``takes_realisation`` (the external solver) also gets the row and record key
    where = {"index": index, "key": key} if getattr(oracle, "takes_realisation", False) else {}
    for attempt in range(int(retries) + 1):
        sk = tuple(spawn_key) if attempt == 0 else (*spawn_key, attempt)
        seed = np.random.SeedSequence(entropy, spawn_key=sk)
        try:
            res = oracle(params, seed=seed, **where)
        except Exception as exc:  # any oracle failure is recorded, the run goes on
            err = f"{type(exc).__name__}: {exc}"
            continue
        diag = {k: v for k, v in res.diagnostics.items() if not str(k).startswith("t_")}
        timings = {k: v for k, v in res.diagnostics.items() if str(k).startswith("t_")}
        timings["t_realisation_s"] = time.perf_counter() - t0
        shapes = res.mode_shapes if keep_shapes else np.zeros((0, res.n_modes), complex)
        return RealisationRecord(
            key=key, index=index, params=params, seed_entropy=entropy, spawn_key=spawn_key, status="done",
            attempts=attempt + 1, eigenvalues=res.eigenvalues, residuals=res.residuals, mode_shapes=shapes,
            observation_dofs=res.observation_dofs if keep_shapes else None, method=res.method,
            unstable_tol=res.unstable_tol, diagnostics=jsonable(diag), timings=timings,
            oracle_version=__version__,
        )
    return RealisationRecord(
        key=key, index=index, params=params, seed_entropy=entropy, spawn_key=spawn_key, status="failed",
        error=err, attempts=int(retries) + 1, timings={"t_realisation_s": time.perf_counter() - t0},
        oracle_version=__version__,
    )


def run_chunk(oracle, items: Sequence, retries: int = 0, keep_shapes: bool = True) -> list[RealisationRecord]:
    """Worker task: run ``items`` ``(index, key, params, entropy, spawn_key)`` one after another.

    Computes with one BLAS thread and leaves the calling process's thread settings as it found
    them (:func:`~uqbrake.run.threads.blas_threads`).
    """
    with blas_threads(1):
        return [_run_one(oracle, it, retries, keep_shapes) for it in items]


def _chunk_result(future, chunk) -> list[RealisationRecord]:
    """The records of a finished task, or, when the task itself failed (a worker process died:
    ``BrokenProcessPool``, Dask's ``KilledWorker``, ...), a failed record per realisation."""
    from uqbrake.version import __version__

    try:
        return future.result()
    except Exception as exc:  # the task was lost, not one realisation: record all of it, go on
        err = f"{type(exc).__name__}: {exc} (worker task of {len(chunk)} realisations lost)"
        return [RealisationRecord(key=key, index=index, params=params, seed_entropy=entropy, spawn_key=sk,
                                  status="failed", error=err, oracle_version=__version__)
                for index, key, params, entropy, sk in chunk]


def _chunk_task(items, oracle, n_retries, keep_shapes, parent_pid):
    """:func:`run_chunk` with the items first, as ``Client.map`` passes them, in a Dask worker.

    A worker process other than the runner's is pinned to one BLAS thread for good first: its
    tasks run in threads that share the process's pools, so a limit scoped to one task would be
    undone by another task's exit while the first still computes. Workers inside the runner's
    own process (``Client(processes=False)``) are not pinned: the runner holds the one-thread
    limit there for the whole run.
    """
    if os.getpid() != parent_pid:
        pin_blas_threads(1)
    return run_chunk(oracle, items, n_retries, keep_shapes)


# --- the parent side -------------------------------------------------------------------------
def _chunks(items: list, size: int) -> list[list]:
    return [items[i:i + size] for i in range(0, len(items), size)]


def _progress(total: int, enabled: bool | None, initial: int):
    from tqdm import tqdm

    if enabled is None:
        enabled = sys.stderr.isatty()
    return tqdm(total=total, initial=initial, disable=not enabled, unit="real", dynamic_ncols=True,
                smoothing=0.1, file=sys.stderr, desc="realisations")


def run_study(
    spec,
    out,
    *,
    workers: int | None = None,
    scheduler=None,
    retries: int | None = None,
    n: int | None = None,
    chunk_size: int | None = None,
    progress: bool | None = None,
    retry_failed: bool = True,
    on_record: Callable[[RealisationRecord], None] | None = None,
    wait_s: float = 0.0,
    warm_cache="auto",
    new_design: bool = False,
    only=None,
    design_tables: dict | None = None,
) -> RunSummary:
    """Run (or resume) ``spec`` into the store at ``out``.

    The store's writer lock is held for the whole call (:class:`~uqbrake.run.lock.WriterLock`);
    every stored record is checked against its SHA-256 first, and damaged ones are moved to the
    store's quarantine and computed again (:meth:`~uqbrake.run.store.RunStore.heal`; the run
    reads all records anyway to build ``results.parquet``). Nothing is created before the spec, the output
    folder and the Dask scheduler (when given as an address) have been checked.

    Parameters
    ----------
    spec : StudySpec
    out : path
        Store folder (created if missing; an existing one must hold the same study).
    workers : int, optional
        Local processes (default ``spec.run.workers``); 1 runs in this process.
    scheduler : str or distributed.Client, optional
        Dask scheduler address ``tcp://host:port`` or a client; overrides ``workers``.
    retries : int, optional
        Extra attempts of a failing realisation (default ``spec.run.retries``).
    n : int, optional
        Sample size instead of the spec's. On an existing store the design grows to it keeping every
        record (:mod:`uqbrake.run.growth`); default: the spec's ``n``, or the store's size if larger.
    chunk_size : int, optional
        Realisations per task (default ``spec.run.chunk_size``, 0: automatic).
    progress : bool, optional
        Progress bar on stderr (default: when stderr is a terminal).
    retry_failed : bool
        Run realisations recorded as failed again.
    on_record : callable, optional
        Called with each record after it is written (for tests and monitors).
    wait_s : float
        Seconds to wait for another writer of the same store to finish (default 0: refuse at once).
    warm_cache : "auto", path or None
        Root of the FE brake's on-disk warm cache (:mod:`uqbrake.oracles.fe_warm`): ``"auto"`` its
        default (``$UQBRAKE_CACHE``, else the user's cache folder), ``None`` or ``"off"`` none.
        Oracles without a warm-up ignore it.
    new_design : bool
        Give the store a fresh design of ``n`` rows even when that leaves finished records outside
        it (refused otherwise).
    only : sequence of int, optional
        Design indices to run now (the rest stay pending, as active learning chooses them;
        :mod:`uqbrake.learn`); default every pending row.
    design_tables : dict, optional
        Kept by a caller that runs the same spec into the same store many times (active learning):
        the design tables computed, by design sizes, reused by later calls instead of being
        recomputed (1.4 s for 20,000 rows).

    Returns
    -------
    RunSummary

    Raises
    ------
    StoreBusy
        Another process writes the store.
    StoreError
        The store holds another study, ``out`` cannot be a store, or the new design would leave
        finished records outside it (without ``new_design``).
    SchedulerUnavailable
        No Dask scheduler answers at ``scheduler``.
    """
    t0 = time.perf_counter()
    if n is not None:
        spec.with_n(n)  # a grid refuses another size before anything starts
    workers = int(workers or spec.run.workers)
    scheduler = scheduler if scheduler is not None else spec.run.scheduler
    oracle = build_oracle(spec)
    if not (isinstance(warm_cache, str) and warm_cache == "auto") and hasattr(oracle, "with_warm_cache"):
        from uqbrake.oracles.fe_warm import OFF

        off = warm_cache is None or str(warm_cache).strip().lower() in OFF
        oracle = oracle.with_warm_cache(None if off else warm_cache)
    if getattr(oracle, "warm_dir", None) is not None:
        from uqbrake.oracles.fe_warm import check_cache_root

        check_cache_root(oracle.warm_dir)
    root = _store_folder(out)
    client, own_client = _dask_client(scheduler) if scheduler is not None else (None, False)
    try:
        root.mkdir(parents=True, exist_ok=True)
        with WriterLock(root, wait_s=wait_s) as lock:
            summary = _run_locked(spec, root, oracle, client, workers, retries, chunk_size, progress, retry_failed,
                                  on_record, lock, n=n, new_design=new_design, only=only,
                                  design_tables=design_tables)
    finally:
        if own_client:
            client.close()
    return dataclasses.replace(summary, wall_s=time.perf_counter() - t0)


def _store_folder(out) -> Path:
    """``out`` as a path, refused when it cannot become a store (see :func:`check_out_folder`)."""
    from uqbrake.run.preflight import check_out_folder

    return check_out_folder(out)


def _run_locked(spec, root, oracle, client, workers, retries, chunk_size, progress, retry_failed, on_record,
                lock, n=None, new_design=False, only=None, design_tables=None) -> RunSummary:
    """:func:`run_study` once the store's writer lock is held."""
    from uqbrake.run.growth import plan_design

    retries = spec.run.retries if retries is None else int(retries)
    chunk_size = spec.run.chunk_size if chunk_size is None else int(chunk_size)
    keep_shapes = spec.output.mode_shapes

    manifest = RunStore.check_study(root, spec)
    stored = None
    if manifest is not None and (root / "design.parquet").is_file():
        stored = RunStore(root).read_design()
    done = RunStore(root).record_keys()[0] if stored is not None else set()
    def table(s, sizes):
        if design_tables is None:
            return design_table(s, oracle, sizes)
        k = (int(s.n), tuple(int(x) for x in sizes))
        if k not in design_tables:
            design_tables[k] = design_table(s, oracle, sizes)
        return design_tables[k]

    plan = plan_design(spec, table, manifest, stored, done, n=n, new_design=new_design, where=str(root))
    spec, design = plan.spec, plan.design
    store = RunStore.open(root, spec, design_sizes=plan.sizes)
    healed = store.heal(deep=True)
    if hasattr(oracle, "bind_store"):  # e.g. fe_brake_rom keeps its trained basis in the store
        oracle = oracle.bind_store(store.root)
    store.write_design(design)
    done, failed = store.record_keys()

    rows = design
    if only is not None:
        chosen = {int(i) for i in only}
        bad = sorted(i for i in chosen if not 0 <= i < spec.n)
        if bad:
            raise ValueError(f"design indices {bad[:5]} are outside the design of {spec.n} rows")
        rows = design[design["index"].isin(sorted(chosen))]
    work = _pending(spec, rows, done, failed if not retry_failed else set())
    n_skipped = spec.n - len(work)

    cache: dict[str, RealisationRecord] = {}
    bar = _progress(spec.n, progress, n_skipped) if only is None else _progress(len(work), progress, 0)

    def take(records):
        for rec in records:
            store.write_record(rec, had_failed=rec.key in failed)
            cache[rec.key] = rec
            if on_record is not None:
                on_record(rec)
        bar.update(len(records))

    backend = "in-process"
    try:
        if client is not None:
            backend = "dask"
            with blas_threads(1):  # for workers in this process; restored on exit
                _run_dask(client, oracle, work, chunk_size, retries, keep_shapes, take)
        elif workers > 1 and len(work) > 1:
            backend = f"process-pool({workers})"
            _run_pool(workers, oracle, work, chunk_size, retries, keep_shapes, take)
        else:
            with blas_threads(1):  # the caller's thread settings are restored on exit
                for item in work:
                    take([_run_one(oracle, item, retries, keep_shapes)])
    finally:
        bar.close()

    store.build_results(cache)
    st = store.status(max_failures=0)
    summary = RunSummary(store=str(store.root), n_design=spec.n, n_computed=len(work), n_done=st["n_done"],
                         n_failed=st["n_failed"], n_skipped=n_skipped, wall_s=0.0, backend=backend,
                         quarantined=tuple({"name": d.name, "reason": d.reason} for d in healed),
                         stale_lock=None if lock.stale is None else lock.stale.describe(),
                         design_sizes=tuple(plan.sizes), grown_from=plan.grown_from, n_orphaned=plan.n_orphaned)
    man = store.manifest()
    man["last_run"] = summary.to_dict()
    store.write_manifest(man)
    return summary


def _pending(spec, design, done: set, skip: set) -> list[tuple]:
    """The design rows still to run, as work items ``(index, key, params, entropy, spawn_key)``:
    rows whose key is neither in ``done`` nor in ``skip``, each key once (first row wins)."""
    pnames = list(spec.parameters)
    work, seen = [], set()
    for row in design[["index", "key", "seed_entropy", "spawn_key", *pnames]].itertuples(index=False):
        index, key, entropy, sk, *vals = row
        if key in done or key in seen or key in skip:
            continue
        seen.add(key)
        params = {**spec.fixed, **{k: float(v) for k, v in zip(pnames, vals, strict=True)}}
        work.append((int(index), key, params, int(entropy), tuple(int(s) for s in sk.split(","))))
    return work


def _run_pool(workers, oracle, work, chunk_size, retries, keep_shapes, take) -> None:
    """``work`` on a pool of ``workers`` spawned processes (pinned to one BLAS thread each)."""
    import multiprocessing as mp

    chunks = _chunks(work, chunk_size if chunk_size > 0 else _auto_chunk(len(work), workers))
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                             initializer=_worker_init, initargs=(os.getpid(),)) as pool:
        futures = {pool.submit(run_chunk, oracle, c, retries, keep_shapes): c for c in chunks}
        try:
            for fut in as_completed(futures):
                take(_chunk_result(fut, futures[fut]))
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def _auto_chunk(n_todo: int, n_workers: int) -> int:
    """About four tasks per worker (load balance), at most 256 realisations per task."""
    return max(1, min(256, math.ceil(n_todo / (4 * max(1, n_workers)))))


class SchedulerUnavailable(UqbrakeError):
    """No Dask scheduler answers at the given address."""


def _dask_client(scheduler, timeout_s: float = 10.0):
    """``(client, own)``: ``scheduler`` itself when it is a ``distributed.Client``, else a new
    client connected to the address (``own``: the caller closes it).

    Raises
    ------
    SchedulerUnavailable
        The address is malformed or nothing answers within ``timeout_s``.
    """
    from distributed import Client

    if isinstance(scheduler, Client):
        return scheduler, False
    from uqbrake.run.preflight import check_scheduler

    address = check_scheduler(scheduler, timeout_s=min(timeout_s, 3.0))
    try:
        return Client(address, timeout=f"{timeout_s:g}s"), True
    except (OSError, TimeoutError) as exc:
        raise SchedulerUnavailable(f"--scheduler {address}: no Dask scheduler answered within {timeout_s:g} s "
                                   f"({type(exc).__name__}: {exc})") from None


def _run_dask(client, oracle, work, chunk_size, retries, keep_shapes, take) -> None:
    """``work`` as tasks on the Dask ``client``'s cluster."""
    from distributed import as_completed as dask_as_completed

    if not work:
        return
    n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    chunks = _chunks(work, chunk_size if chunk_size > 0 else _auto_chunk(len(work), n_workers))
    # (Client.map has its own ``retries`` keyword, for lost workers: ours go through partial)
    task = functools.partial(_chunk_task, oracle=oracle, n_retries=retries, keep_shapes=keep_shapes,
                             parent_pid=os.getpid())
    futures = client.map(task, chunks, pure=False)
    by_key = {f.key: c for f, c in zip(futures, chunks, strict=True)}
    pending = set(futures)
    # ``loop=``: track the futures on this client's event loop, not on the default client's (a
    # caller inside ``with Client(...)`` of another loop would otherwise see recomputed futures
    # fail their gather and their chunks recorded as lost)
    completed = dask_as_completed(futures, loop=client.loop)
    del futures
    try:
        for fut in completed:
            take(_chunk_result(fut, by_key[fut.key]))
            pending.discard(fut)
            fut.release()  # its records are written: a worker lost later need not recompute it
    except BaseException:
        client.cancel(list(pending))
        raise
