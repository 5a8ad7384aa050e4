"""The FE brake's warm-up on disk: built once per model and setting, loaded by every later process.

A study on the FE brake first builds the model (mesh, assembly) and then what every realisation
reuses (:func:`oracle.fe.realisation.warm_up`: the rotor's condensed contact stiffness, the nominal
modes, the static basis): minutes on the default mesh, over an hour on the fine one. Both are kept
here, under a cache root shared by the processes that see it (local workers, later runs, Dask
workers on the same file system)::

    ROOT/fe/MODEL/model/            the built model: manifest.json, model.pkl
    ROOT/fe/MODEL/warm-SETTINGS/    its model cache after the warm-up: manifest.json, cache.pkl,
                                    T-0.npy ... (each static basis's tall array, memory-mapped on load)
    ROOT/fe/MODEL/lock              exclusive flock held while an entry of MODEL is built
    ROOT/fe/MODEL/refused/          entries that failed their check, moved aside (never read again)

``MODEL`` is the SHA-256 (first 32 hex digits) of the brake spec's content (values, choices,
tables, mesh level; not its path), the source code of the ``oracle`` package and the numpy and
scipy versions: a change to any of them gives another entry, so a stale entry is never found,
let alone used. ``SETTINGS`` digests the method, basis and band top. Every entry's manifest holds
its own fingerprint and the size and SHA-256 of each file; an entry whose manifest names another
fingerprint (copied from elsewhere) or whose files fail their check is *refused*: moved to
``refused/`` with a warning, and built again. Entries are written in a temporary folder and renamed
into place, under the lock, so a killed build leaves nothing half-written, and a second process
that asks while the first builds waits on the lock and then loads (a two-worker study pays one
warm-up).

The files are pickles: load only a cache root you would trust with your code. The root is
``$UQBRAKE_CACHE`` when set (``off`` disables the cache), else ``$XDG_CACHE_HOME/uqbrake``, else
``~/.cache/uqbrake`` (:func:`default_cache_root`); ``uqbrake run --warm-cache DIR|off`` overrides
it for one run, and ``uqbrake cache`` lists and prunes the entries.
"""

from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import json
import os
import pickle
import shutil
import socket
import time
import warnings
from pathlib import Path
from typing import Mapping

import numpy as np

from uqbrake.errors import UqbrakeError

__all__ = ["WarmCacheError", "FORMAT", "default_cache_root", "code_digest", "model_fingerprint",
           "settings_digest", "check_cache_root", "stored_model", "ensure_warm", "cache_entries", "prune_entries",
           "OFF"]

#: Format of the entries' manifests (a change refuses every older entry).
FORMAT = 1

#: Values of ``$UQBRAKE_CACHE`` and ``--warm-cache`` that turn the cache off.
OFF = ("off", "none", "0", "")


class WarmCacheError(UqbrakeError):
    """The cache root cannot be used (not a folder, not writable)."""


def default_cache_root(env: Mapping[str, str] | None = None) -> Path | None:
    """The cache root: ``$UQBRAKE_CACHE`` (``None`` when it is one of :data:`OFF`), else
    ``$XDG_CACHE_HOME/uqbrake``, else ``~/.cache/uqbrake``.

    Parameters
    ----------
    env : mapping, optional
        Environment to read (default ``os.environ``).
    """
    env = os.environ if env is None else env
    if "UQBRAKE_CACHE" in env:
        v = env["UQBRAKE_CACHE"]
        return None if v.strip().lower() in OFF else Path(v).expanduser()
    base = env.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "uqbrake"


def code_digest() -> str:
    """SHA-256 of the ``oracle`` package's source files (path and bytes) and the numpy and scipy versions."""
    import scipy

    import oracle

    root = Path(oracle.__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
    h.update(f"numpy {np.__version__} scipy {scipy.__version__}".encode())
    return h.hexdigest()


def model_fingerprint(spec) -> str:
    """SHA-256 of a brake spec's content (its :func:`~oracle.fe.service.model_key` digest, not its
    path) and :func:`code_digest`."""
    from oracle.fe.service import model_key

    _, content = model_key(spec)
    return hashlib.sha256(f"format {FORMAT}\0{content}\0{code_digest()}".encode()).hexdigest()


def settings_digest(settings: Mapping) -> str:
    """SHA-256 of the warm-up settings (``method``, ``basis``, ``fmax``), sorted JSON."""
    return hashlib.sha256(json.dumps(dict(settings), sort_keys=True).encode()).hexdigest()


# --- entries on disk ---------------------------------------------------------------------------
def _model_dir(root: Path, fingerprint: str) -> Path:
    return Path(root) / "fe" / fingerprint[:32]


def _file_sum(path: Path) -> dict:
    with open(path, "rb") as fh:
        digest = hashlib.file_digest(fh, "sha256").hexdigest()
    return {"bytes": path.stat().st_size, "sha256": digest}


def _utc() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def _write_entry(final: Path, files: Mapping[str, callable], manifest: dict) -> None:
    """Write ``files`` (name -> writer(path)) and the manifest in a temporary folder, then rename it
    to ``final`` (the caller holds the lock)."""
    tmp = final.parent / f".tmp-{os.getpid()}-{final.name}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        sums = {}
        for name, write in files.items():
            write(tmp / name)
            sums[name] = _file_sum(tmp / name)
        man = {**manifest, "format": FORMAT, "files": sums, "created_utc": _utc(), "host": socket.gethostname(),
               "pid": os.getpid()}
        (tmp / "manifest.json").write_text(json.dumps(man, indent=2) + "\n")
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _check_entry(entry: Path, expected: Mapping) -> str | None:
    """Why ``entry`` must not be used (``None``: it may): its manifest must hold ``expected``'s
    values and every file must have its recorded size and SHA-256."""
    try:
        man = json.loads((entry / "manifest.json").read_text())
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        return f"manifest.json unreadable ({type(exc).__name__})"
    if not isinstance(man, dict) or man.get("format") != FORMAT:
        return f"manifest format {man.get('format') if isinstance(man, dict) else None!r}, expected {FORMAT}"
    for k, v in expected.items():
        if man.get(k) != v:
            return f"manifest {k} = {man.get(k)!r}, expected {v!r} (an entry of another model or setting)"
    for name, want in (man.get("files") or {}).items():
        p = entry / name
        if not p.is_file():
            return f"{name} missing"
        got = _file_sum(p)
        if got["bytes"] != want.get("bytes"):
            return f"{name} has {got['bytes']} bytes, expected {want.get('bytes')}"
        if got["sha256"] != want.get("sha256"):
            return f"{name} SHA-256 {got['sha256'][:12]}..., expected {str(want.get('sha256'))[:12]}..."
    return None


def _refuse(entry: Path, reason: str) -> None:
    """Move a refused entry to ``refused/`` beside it, with a warning."""
    dest = entry.parent / "refused" / f"{entry.name}-{time.strftime('%Y%m%dT%H%M%S')}-{os.getpid()}"
    dest.parent.mkdir(parents=True, exist_ok=True)
    os.replace(entry, dest)
    warnings.warn(f"uqbrake warm cache: refused {entry} ({reason}); moved to {dest} and built again",
                  RuntimeWarning, stacklevel=3)


class _Lock:
    """Exclusive :func:`fcntl.flock` on ``MODEL/lock`` (released when the process ends, however)."""

    def __init__(self, folder: Path):
        folder.mkdir(parents=True, exist_ok=True)
        self.path = folder / "lock"
        self.wait_s = 0.0

    def __enter__(self):
        self._fh = open(self.path, "a+")
        t0 = time.perf_counter()
        fcntl.flock(self._fh, fcntl.LOCK_EX)
        self.wait_s = time.perf_counter() - t0
        return self

    def __exit__(self, *exc):
        fcntl.flock(self._fh, fcntl.LOCK_UN)
        self._fh.close()


def check_cache_root(root) -> Path:
    """``root`` as a folder this process may write (created if missing); :class:`WarmCacheError`
    (one line) when it is a file, cannot be created or is not writable."""
    root = Path(root).expanduser()
    if root.exists() and not root.is_dir():
        raise WarmCacheError(f"warm cache {root}: expected a folder, found a file (use --warm-cache DIR or off)")
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise WarmCacheError(f"warm cache {root}: cannot create it ({exc.strerror}); use --warm-cache DIR or "
                             f"off") from None
    if not os.access(root, os.W_OK | os.X_OK):
        raise WarmCacheError(f"warm cache {root}: not writable; use --warm-cache DIR or off")
    return root


def _load_or_build(entry: Path, expected: dict, lock_dir: Path, load, build) -> tuple[object, str, float]:
    """``load(entry)`` when the entry passes its check, else ``build(entry)`` under the lock.

    Returns
    -------
    value, origin ("loaded" or "built"), seconds waited for the lock
    """
    if entry.is_dir():
        why = _check_entry(entry, expected)
        if why is None:
            return load(entry), "loaded", 0.0
    with _Lock(lock_dir) as lock:
        if entry.is_dir():  # built by another process while we waited, or refused above
            why = _check_entry(entry, expected)
            if why is None:
                return load(entry), "loaded", lock.wait_s
            _refuse(entry, why)
        return build(entry), "built", lock.wait_s


# --- the model ---------------------------------------------------------------------------------
def stored_model(spec, root):
    """The brake model of ``spec`` from the cache at ``root``, built and stored there when absent.

    Parameters
    ----------
    spec : oracle.fe.spec.BrakeSpec
    root : path

    Returns
    -------
    oracle.fe.model.BrakeModel
        With an empty ``cache`` (see :func:`ensure_warm`), and ``spec`` as given (the stored model
        has the same content; its file may have lived elsewhere).
    """
    from oracle.fe.model import build_model
    from oracle.fe.model_cache import ModelCache

    root = check_cache_root(root)
    fp = model_fingerprint(spec)
    folder = _model_dir(root, fp)
    expected = {"kind": "model", "fingerprint": fp}

    def load(entry):
        with open(entry / "model.pkl", "rb") as fh:
            m = pickle.load(fh)
        return dataclasses.replace(m, spec=spec, cache=ModelCache())

    def build(entry):
        t0 = time.perf_counter()
        m = build_model(spec)
        empty = dataclasses.replace(m, cache=ModelCache())

        def write(p):
            with open(p, "wb") as fh:
                pickle.dump(empty, fh, protocol=5)

        _write_entry(entry, {"model.pkl": write},
                     {**expected, "spec_source": spec.source, "level": spec.level, "n_dof": int(m.n_dof),
                      "build_s": time.perf_counter() - t0, "code": code_digest()})
        return m

    model, _, _ = _load_or_build(folder / "model", expected, folder, load, build)
    return model


# --- the warm-up -------------------------------------------------------------------------------
def ensure_warm(model, root, settings: Mapping) -> dict:
    """Fill ``model.cache`` with the warm-up of ``settings``: from memory, from the cache at
    ``root``, or computed (:func:`oracle.fe.realisation.warm_up`) and stored there.

    Parameters
    ----------
    model : oracle.fe.model.BrakeModel
    root : path
    settings : mapping
        ``method``, ``basis``, ``fmax`` [Hz] (the study's band top; ``None``: the spec's).

    Returns
    -------
    dict
        ``origin`` ("memory", "loaded" or "built"), ``seconds`` spent here, ``lock_wait_s``.
    """
    from oracle.fe.realisation import warm_up

    t0 = time.perf_counter()
    settings = {"method": str(settings["method"]), "basis": str(settings["basis"]),
                "fmax": None if settings.get("fmax") is None else float(settings["fmax"])}
    sd = settings_digest(settings)
    if sd in model.cache.warm_keys:
        return {"origin": "memory", "seconds": 0.0, "lock_wait_s": 0.0}
    root = check_cache_root(root)
    fp = model_fingerprint(model.spec)
    folder = _model_dir(root, fp)
    expected = {"kind": "warm", "fingerprint": fp, "settings": settings}

    def load(entry):
        with open(entry / "cache.pkl", "rb") as fh:
            portable = pickle.load(fh)
        bases = {}
        for k, (sb, name) in portable["static_bases"].items():
            bases[k] = dataclasses.replace(sb, T=np.load(entry / name, mmap_mode="r"))
        model.cache.restore({**portable, "static_bases": bases})

    def build(entry):
        t1 = time.perf_counter()
        steps = warm_up(model, method=settings["method"], basis=settings["basis"], fmax=settings["fmax"])
        portable = model.cache.portable()
        arrays, bases = {}, {}
        for i, (k, sb) in enumerate(portable["static_bases"].items()):
            name = f"T-{i}.npy"
            arrays[name] = sb.T
            bases[k] = (dataclasses.replace(sb, T=np.zeros((sb.T.shape[0], 0))), name)

        def write_cache(p):
            with open(p, "wb") as fh:
                pickle.dump({**portable, "static_bases": bases}, fh, protocol=5)

        files = {"cache.pkl": write_cache}
        for name, T in arrays.items():  # an out-of-core basis is formed block by block into its file
            files[name] = lambda p, T=T: T.write_npy(p) if hasattr(T, "write_npy") else np.save(p, T)
        _write_entry(entry, files, {**expected, "spec_source": model.spec.source, "level": model.spec.level,
                                    "n_dof": int(model.n_dof), "warm_up_s": time.perf_counter() - t1,
                                    "steps_s": steps, "code": code_digest(), "slots": model.cache.slots()})

    _, origin, wait = _load_or_build(folder / f"warm-{sd[:16]}", expected, folder, load, build)
    model.cache.warm_keys.add(sd)
    return {"origin": origin, "seconds": time.perf_counter() - t0, "lock_wait_s": wait}


# --- listing and pruning -----------------------------------------------------------------------
def cache_entries(root) -> list[dict]:
    """Every entry under ``root/fe``: ``path``, ``kind``, ``bytes``, ``created_utc``, ``spec_source``,
    ``level``, ``settings``, ``stale`` (built by other code than this), ``refused`` (moved aside)."""
    root = Path(root).expanduser()
    current = code_digest()
    out = []
    paths = sorted((root / "fe").glob("*/*/manifest.json")) + sorted((root / "fe").glob("*/refused/*/manifest.json"))
    for man_path in paths:
        entry = man_path.parent
        try:
            man = json.loads(man_path.read_text())
        except (OSError, ValueError, UnicodeDecodeError):
            man = {}
        size = sum(p.stat().st_size for p in entry.iterdir() if p.is_file())
        out.append({"path": str(entry), "kind": man.get("kind"), "bytes": size, "created_utc": man.get("created_utc"),
                    "spec_source": man.get("spec_source"), "level": man.get("level"), "settings": man.get("settings"),
                    "stale": man.get("code") != current, "refused": entry.parent.name == "refused"})
    return out


def prune_entries(root, *, everything: bool = False) -> list[dict]:
    """Remove stale and refused entries (every entry with ``everything``); returns those removed."""
    gone = []
    for e in cache_entries(root):
        if everything or e["stale"] or e["refused"]:
            shutil.rmtree(e["path"], ignore_errors=True)
            gone.append(e)
    return gone
