"""The run store: one directory per study, append-only, resumable, self-checking.

Layout::

    DIR/spec.toml            the spec as given (its text), for the record
    DIR/manifest.json        study name, spec hash, study hash (spec without n), n_design, the
                             sizes the design grew through, times, records moved to quarantine
    DIR/design.parquet       the inputs: index, key, seed spawn key, one column per parameter
    DIR/records/KEY.npz      one finished realisation (RealisationRecord), or
    DIR/records/KEY.failed.npz   one failed realisation, with its error message
    DIR/ledger.jsonl         size and SHA-256 of every record file (:mod:`uqbrake.run.ledger`)
    DIR/writer.lock          the one writer's lock (:mod:`uqbrake.run.lock`)
    DIR/quarantine/          damaged record files moved aside by a writer, never read again
    DIR/results.parquet      one row per finished realisation per mode, built from the records

``KEY`` is a hash of (oracle spec, parameters, and the realisation's seed when the oracle draws
random numbers), see :func:`record_key`.

Guarantees:

* **Atomic records.** Every file is written to a temporary name in the same folder and moved
  into place with :func:`os.replace`, which is atomic on POSIX file systems: a run killed at any
  instant leaves each record either complete or absent (stray temporaries are removed when a
  writer next opens the store).
* **Checksums.** A record's ledger line (size, SHA-256) is appended before the record is moved
  into place. Readers check every record they use against it (:meth:`RunStore.read_records`) and
  refuse a damaged store naming the record and the command that repairs it; a writer moves
  damaged records to ``quarantine/`` and computes them again (:meth:`RunStore.heal`).
* **One writer.** Writers hold ``writer.lock`` (:class:`~uqbrake.run.lock.WriterLock`); readers
  need no lock: records are immutable once in place, and the design and manifest are replaced
  atomically, so a reader sees a consistent snapshot.
* **Resume.** Records are found by key, so a rerun computes only what is missing.

Files are not fsync'ed: a power cut, unlike a killed process, may lose the last records written
(their ledger lines without files: they are simply computed again).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import time
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from uqbrake.errors import UqbrakeError
from uqbrake.files import atomic_write
from uqbrake.run.integrity import DamagedRecord, RecordDamage, check_file, key_of, load_checked
from uqbrake.run.ledger import LEDGER_NAME, RecordSum, append_sums, read_ledger, repair_tail, rewrite_ledger
from uqbrake.run.record import RECORD_FORMAT, RECORD_STATUSES, RealisationRecord, json_default, jsonable, record_key

__all__ = [
    "RealisationRecord",
    "RecordDamage",
    "RunStore",
    "StoreError",
    "record_key",
    "jsonable",
    "RECORD_STATUSES",
]

#: Version of the store layout (2: with the checksum ledger and the writer lock).
STORE_FORMAT = 2

#: The quarantine folder's name inside a store.
QUARANTINE = "quarantine"


class StoreError(UqbrakeError):
    """A run store that does not belong to the given study, or is damaged."""


def _utc() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


class RunStore:
    """A study's run store at ``root`` (see the module docstring).

    Use :meth:`open` to create one for a spec or check an existing one belongs to it, and
    :meth:`read` to inspect a store without its spec.
    """

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)
        self.records_dir = self.root / "records"

    # --- opening ------------------------------------------------------------------------------
    @classmethod
    def check_study(cls, root, spec) -> dict | None:
        """The manifest of the store at ``root`` if it holds ``spec``'s study (``None``: no store yet).

        The same study is the same spec apart from its sample size ``n``.

        Raises
        ------
        StoreError
            The store holds another study.
        """
        store = cls(root)
        if not (store.root / "manifest.json").exists():
            return None
        study_hash = _study_hash(spec)
        man = store.manifest()
        if man.get("study_hash") != study_hash:
            raise StoreError(
                f"{store.root} holds study {man.get('study')!r} with study hash {man.get('study_hash')}; "
                f"the spec {spec.source_path or spec.name!r} has study hash {study_hash}. "
                f"Use another --out folder (or remove this one) for a different study."
            )
        return man

    @classmethod
    def open(cls, root, spec, design_sizes=None) -> "RunStore":
        """Create the store for ``spec`` or open the existing one.

        An existing store must hold the same study (:meth:`check_study`); its design may have
        another size (see :mod:`uqbrake.run.growth`: it grows keeping its records).

        Parameters
        ----------
        root : path
        spec : StudySpec
            With the design's size as ``n``.
        design_sizes : sequence of int, optional
            The sizes the design grew through (default ``(spec.n,)``), kept in the manifest.

        Raises
        ------
        StoreError
            The store holds another study.
        """
        store = cls(root)
        study_hash = _study_hash(spec)
        existing = cls.check_study(root, spec)
        store.records_dir.mkdir(parents=True, exist_ok=True)
        store.clean()
        atomic_write(store.root / "spec.toml", spec.source_text.encode())
        man = existing if existing is not None else {"created_utc": _utc()}
        from uqbrake.version import __version__

        man.update({
            "format": STORE_FORMAT, "record_format": RECORD_FORMAT, "study": spec.name, "spec_hash": spec.hash,
            "study_hash": study_hash,
            "n_design": spec.n, "design_sizes": [int(k) for k in (design_sizes or (spec.n,))], "seed": spec.seed,
            "oracle": spec.oracle.name, "design_method": spec.design.method, "parameters": list(spec.parameters),
            "spec_source": _absolute_if_file(spec.source_path), "uqbrake_version": __version__,
        })
        store.write_manifest(man)
        return store

    @classmethod
    def read(cls, root) -> "RunStore":
        """Open an existing store for reading; ``StoreError`` if ``root`` is not one."""
        store = cls(root)
        if not (store.root / "manifest.json").is_file():
            raise StoreError(f"{store.root} is not a run store (no manifest.json)")
        return store

    def clean(self) -> int:
        """Remove temporaries of interrupted writes and failed records superseded by finished
        ones; returns how many files were removed."""
        removed = 0
        for folder in (self.root, self.records_dir):
            if folder.is_dir():
                for p in folder.glob(".tmp-*"):
                    p.unlink(missing_ok=True)
                    removed += 1
        done, failed = self.record_keys()
        for k in done & failed:
            (self.records_dir / f"{k}.failed.npz").unlink(missing_ok=True)
            removed += 1
        return removed

    # --- manifest and design ------------------------------------------------------------------
    def manifest(self) -> dict:
        """The manifest's entries; ``StoreError`` (one line) when it is missing or damaged."""
        path = self.root / "manifest.json"
        try:
            man = json.loads(path.read_text())
        except FileNotFoundError:
            raise StoreError(f"{self.root} is not a run store (no manifest.json)") from None
        except (ValueError, UnicodeDecodeError) as exc:
            raise StoreError(f"{path} is damaged ({type(exc).__name__}: {exc}); a writer replaces it atomically, so "
                             f"something else changed it: restore it from a backup or start a new store") from None
        if not isinstance(man, dict):
            raise StoreError(f"{path} is damaged: expected a JSON object, found {type(man).__name__}")
        return man

    def write_manifest(self, man: Mapping) -> None:
        man = dict(man, updated_utc=_utc())
        atomic_write(self.root / "manifest.json", (json.dumps(man, indent=2, default=json_default) + "\n").encode())

    def write_design(self, design) -> None:
        """Write the design table (a pandas DataFrame) atomically as ``design.parquet``."""
        buf = io.BytesIO()
        design.to_parquet(buf, index=False)
        atomic_write(self.root / "design.parquet", buf.getvalue())

    def read_design(self):
        """The design table (pandas DataFrame) or ``StoreError`` if none was written."""
        import pandas as pd

        path = self.root / "design.parquet"
        if not path.is_file():
            raise StoreError(f"{self.root} has no design.parquet yet")
        try:
            return pd.read_parquet(path)
        except Exception as exc:  # pyarrow's errors have no common base we could name here
            raise StoreError(f"{path} is damaged ({type(exc).__name__}: {exc}); rerun the study's `uqbrake run` to "
                             f"write it again ({self.repair_command()})") from None

    # --- records ------------------------------------------------------------------------------
    def record_path(self, key: str, status: str = "done") -> Path:
        return self.records_dir / (f"{key}.npz" if status == "done" else f"{key}.failed.npz")

    def record_keys(self) -> tuple[set, set]:
        """Keys of finished and of failed records, from the file names alone."""
        done, failed = set(), set()
        for name in self._record_names():
            (failed if name.endswith(".failed.npz") else done).add(key_of(name))
        return done, failed

    def _record_names(self) -> list[str]:
        if not self.records_dir.is_dir():
            return []
        return [n for n in os.listdir(self.records_dir) if not n.startswith(".") and n.endswith(".npz")]

    def ledger(self) -> dict[str, RecordSum]:
        """The ledger's latest :class:`~uqbrake.run.ledger.RecordSum` per record file name."""
        return read_ledger(self.root)

    def write_record(self, rec: RealisationRecord, *, had_failed: bool = True) -> Path:
        """Write ``rec``: its ledger line first, then the file, atomically; a finished record
        replaces an earlier failure of the same key (pass ``had_failed=False`` when the caller
        knows there is none, to save a system call). Writer only."""
        path = self.record_path(rec.key, rec.status)
        data = rec.to_bytes()
        append_sums(self.root, [RecordSum.of(path.name, data)])
        atomic_write(path, data)
        if rec.status == "done" and had_failed:
            self.record_path(rec.key, "failed").unlink(missing_ok=True)
        return path

    def read_record(self, key: str, ledger: Mapping[str, RecordSum] | None = None) -> RealisationRecord:
        """The record of ``key`` (finished if there is one, else failed), checked against the ledger.

        Raises
        ------
        KeyError
            No record of ``key``.
        StoreError
            The record is damaged (the message names it and the repair command).
        """
        sums = self.ledger() if ledger is None else ledger
        for status in ("done", "failed"):
            p = self.record_path(key, status)
            try:
                return load_checked(p, sums.get(p.name))
            except FileNotFoundError:
                continue
            except DamagedRecord as exc:
                raise self.damage_error([exc.damage]) from None
        raise KeyError(f"no record {key} in {self.records_dir}")

    def read_records(self, keys: Iterable[str]) -> list[RealisationRecord]:
        """The records of ``keys`` in that order, each checked against one snapshot of the ledger.

        Raises
        ------
        KeyError
            A key without a record.
        StoreError
            Any of them is damaged: the message names the first, counts all damaged records of
            the store (a fast check) and gives the repair command.
        """
        return list(self.iter_records(keys))

    def iter_records(self, keys: Iterable[str] | None = None):
        """Records of ``keys`` in that order (default: all finished and failed, in sorted key order),
        read one at a time and checked as :meth:`read_records` does."""
        names = set(self._record_names())  # listed before the ledger is read: every listed file has its line
        sums = self.ledger()
        if keys is None:
            keys = sorted({key_of(n) for n in names})
        for k in keys:
            status = "done" if f"{k}.npz" in names else "failed" if f"{k}.failed.npz" in names else None
            if status is None:
                raise KeyError(f"no record {k} in {self.records_dir}")
            p = self.record_path(k, status)
            try:
                yield load_checked(p, sums.get(p.name))
            except DamagedRecord as exc:
                others = [d for d in self.verify() if d.name != exc.damage.name]
                raise self.damage_error([exc.damage, *others]) from None

    def design_records(self):
        """``(index, record or None)`` for every design row, in design order (``None``: not run)."""
        done, failed = self.record_keys()
        design = self.read_design()
        stored = done | failed
        records = self.iter_records([k for k in design["key"] if k in stored])  # one ledger snapshot
        for index, key in zip(design["index"], design["key"], strict=True):
            yield int(index), (next(records) if key in stored else None)

    # --- integrity ----------------------------------------------------------------------------
    def verify(self, *, deep: bool = False, ledger: Mapping[str, RecordSum] | None = None) -> list[RecordDamage]:
        """Damaged record files, sorted by name (see :mod:`uqbrake.run.integrity` for the two depths).

        Parameters
        ----------
        deep : bool
            SHA-256 of every file (reads them all) instead of sizes.
        ledger : mapping, optional
            A snapshot of :meth:`ledger` (default: read after listing the records); a record moved in
            after the snapshot is checked as a file without a line, which a complete file passes.
        """
        names = self._record_names()
        sums = self.ledger() if ledger is None else ledger
        out = []
        for name in sorted(names):
            d = check_file(self.records_dir / name, sums.get(name), deep=deep)
            if d is not None:
                out.append(d)
        return out

    def repair_command(self) -> str:
        """The ``uqbrake run`` command that heals this store (its spec file, or the store's copy)."""
        man = self.manifest()
        src = man.get("spec_source")
        spec = src if src and Path(src).is_file() else str(self.root / "spec.toml")
        return f"uqbrake run {spec} --out {self.root}"

    def damage_error(self, damages: list[RecordDamage]) -> "StoreError":
        """The one-line :class:`StoreError` for damaged records: the first (with its design row),
        how many there are, and the repair command."""
        first = damages[0]
        row = self._design_row(first.key)
        where = f" (design row {row})" if row is not None else ""
        more = f"; {len(damages) - 1} more damaged" if len(damages) > 1 else ""
        return StoreError(f"{self.root}: record {first.name}{where} is damaged: {first.reason}{more}. "
                          f"Repair: {self.repair_command()} (moves damaged records to "
                          f"{QUARANTINE}/ and computes them again)")

    def _design_row(self, key: str) -> int | None:
        try:
            design = self.read_design()
        except StoreError:
            return None
        rows = design.loc[design["key"] == key, "index"]
        return int(rows.iloc[0]) if len(rows) else None

    def heal(self, *, deep: bool = False) -> list[RecordDamage]:
        """Writer only: move damaged record files to ``quarantine/`` and bring the ledger up to date.

        The ledger is rewritten with one line per record file in place; a file without a line
        (written before the ledger existed) that checks out gets one. Each quarantined file is
        listed in the manifest (``quarantined``: name, reason, where it went, when).

        Parameters
        ----------
        deep : bool
            Check checksums, not only sizes (:meth:`verify`).

        Returns
        -------
        list of RecordDamage
            The files moved aside; their realisations are pending again.
        """
        repair_tail(self.root)
        damaged = self.verify(deep=deep)
        moved = []
        for d in damaged:
            moved.append({"name": d.name, "reason": d.reason, "moved_to": self._quarantine(d.name), "utc": _utc()})
        sums = self.ledger()
        fresh = {}
        for name in self._record_names():
            s = sums.get(name)
            fresh[name] = s if s is not None else RecordSum.of(name, (self.records_dir / name).read_bytes())
        if fresh != sums or not (self.root / LEDGER_NAME).is_file():
            rewrite_ledger(self.root, fresh)
        if moved:
            man = self.manifest()
            man["quarantined"] = [*man.get("quarantined", []), *moved]
            self.write_manifest(man)
        return damaged

    def _quarantine(self, name: str) -> str:
        qdir = self.root / QUARANTINE
        qdir.mkdir(exist_ok=True)
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        target = qdir / f"{name}.{stamp}"
        i = 1
        while target.exists():
            target = qdir / f"{name}.{stamp}.{i}"
            i += 1
        os.replace(self.records_dir / name, target)
        return str(target.relative_to(self.root))

    # --- tables -------------------------------------------------------------------------------
    def build_results(self, cache: Mapping[str, RealisationRecord] | None = None):
        """Write ``results.parquet``: one row per finished realisation (design row) per mode.

        Columns: ``index, key, mode`` (0-based, by frequency), the parameters, ``eig_real`` [1/s],
        ``eig_imag`` [rad/s], ``freq_hz``, ``damping_ratio``, ``unstable``, ``residual``.
        ``cache`` holds records already in memory (so a run does not re-read what it wrote).
        Returns the DataFrame.
        """
        import pandas as pd

        design = self.read_design()
        done, _ = self.record_keys()
        pnames = [c for c in design.columns if c not in ("index", "key", "seed_entropy", "spawn_key")]
        cols: dict[str, list] = {k: [] for k in ("index", "key", "mode", "eig_real", "eig_imag", "freq_hz",
                                                  "damping_ratio", "unstable", "residual")}
        pcols: dict[str, list] = {p: [] for p in pnames}
        cache = dict(cache or {})
        rows = [r for r in design[["index", "key", *pnames]].itertuples(index=False) if r[1] in done]
        missing = sorted({r[1] for r in rows if r[1] not in cache or cache[r[1]].status != "done"})
        cache.update(zip(missing, self.read_records(missing), strict=True))
        for idx, key, *pvals in rows:
            rec = cache[key]
            lam = rec.eigenvalues
            m = lam.size
            cols["index"].extend([idx] * m)
            cols["key"].extend([key] * m)
            cols["mode"].extend(range(m))
            cols["eig_real"].extend(lam.real)
            cols["eig_imag"].extend(lam.imag)
            cols["freq_hz"].extend(lam.imag / (2 * np.pi))
            with np.errstate(invalid="ignore", divide="ignore"):
                cols["damping_ratio"].extend(-lam.real / np.abs(lam))
            cols["unstable"].extend(rec.unstable)
            cols["residual"].extend(rec.residuals)
            for p, v in zip(pnames, pvals, strict=True):
                pcols[p].extend([v] * m)
        df = pd.DataFrame({**{k: cols[k] for k in ("index", "key", "mode")}, **pcols,
                           **{k: cols[k] for k in list(cols)[3:]}})
        df = df.astype({"index": "int64", "mode": "int64", "unstable": "bool"})
        buf = io.BytesIO()
        df.to_parquet(buf, index=False)
        atomic_write(self.root / "results.parquet", buf.getvalue())
        return df

    def status(self, *, max_failures: int | None = None, deep: bool = False) -> dict:
        """Progress and health of the study.

        Parameters
        ----------
        max_failures : int, optional
            List at most this many failures.
        deep : bool
            Check every record's SHA-256 (reads them all) instead of its size.

        Returns
        -------
        dict
            ``n_design``, ``n_done``, ``n_failed``, ``n_damaged``, ``n_pending`` (design rows: done +
            failed + damaged + pending = design), ``n_records`` (record files, including ones no
            longer in the design), ``failures`` ``[{index, key, error, attempts, params}]`` sorted by
            index, ``damaged`` ``[{index, name, reason}]``, ``verified`` (``"size"`` or
            ``"sha256"``), ``repair`` (the repair command, or ``None``), ``writer`` (the live
            writer, or ``None``), ``quarantined`` (files moved aside so far), ``last_run``.
        """
        from uqbrake.run.lock import live_writer

        man = self.manifest()
        sums = self.ledger()
        damages = {d.name: d for d in self.verify(deep=deep, ledger=sums)}
        done, failed = self.record_keys()
        done = {k for k in done if f"{k}.npz" not in damages}
        bad_failed = {k for k in failed if f"{k}.failed.npz" in damages}
        failed -= bad_failed
        try:
            design = self.read_design()
            keys, index = list(design["key"]), [int(i) for i in design["index"]]
        except StoreError:
            keys, index = [], []
        n_done = sum(k in done for k in keys)
        damaged_rows = [(i, d) for i, k in zip(index, keys, strict=True) if k not in done
                        for d in [damages.get(f"{k}.npz") or damages.get(f"{k}.failed.npz")] if d is not None]
        failed_rows = [(i, k) for i, k in zip(index, keys, strict=True)
                       if k in failed and k not in done and f"{k}.npz" not in damages]
        failures = []
        for i, k in failed_rows[: max_failures if max_failures is not None else len(failed_rows)]:
            try:
                rec = load_checked(self.record_path(k, "failed"), sums.get(f"{k}.failed.npz"))
            except (DamagedRecord, FileNotFoundError):  # changed under us (a live writer): skip it
                continue
            failures.append({"index": i, "key": k, "error": rec.error, "attempts": rec.attempts, "params": rec.params})
        writer = live_writer(self.root)
        return {
            "store": str(self.root),
            "study": man.get("study"),
            "spec_hash": man.get("spec_hash"),
            "n_design": len(keys) if keys else int(man.get("n_design", 0)),
            "n_done": int(n_done),
            "n_failed": len(failed_rows),
            "n_damaged": len(damaged_rows),
            "n_pending": len(keys) - int(n_done) - len(failed_rows) - len(damaged_rows),
            "n_records": len({key_of(n) for n in self._record_names()}),
            "failures": failures,
            "damaged": [{"index": i, "name": d.name, "reason": d.reason} for i, d in damaged_rows],
            "verified": "sha256" if deep else "size",
            "repair": self.repair_command() if damaged_rows else None,
            "writer": None if writer is None else writer.describe(),
            "quarantined": len(man.get("quarantined", [])),
            "last_run": man.get("last_run"),
        }


def _absolute_if_file(path: str | None) -> str | None:
    """``path`` made absolute when it names an existing file (so the manifest works from any folder)."""
    if path and Path(path).is_file():
        return str(Path(path).resolve())
    return path


def _study_hash(spec) -> str:
    d = spec.to_dict()
    d.pop("n", None)
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()
