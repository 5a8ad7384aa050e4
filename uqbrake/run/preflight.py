"""Checks of a run's destination and resources before anything is created or started.

Each function looks at one input the command line passes on (an output folder, a Dask scheduler
address, an input file), creates nothing, and raises :class:`~uqbrake.errors.UqbrakeError` with one
line that names the option, the value given, what is wrong and what was expected. They are called
before a store is opened or a job starts, so a bad input costs no computation and leaves no folder
behind.
"""

from __future__ import annotations

import os
import socket
from pathlib import Path
from urllib.parse import urlsplit

from uqbrake.errors import UqbrakeError

__all__ = ["SCHEDULER_SCHEMES", "NETWORK_SCHEMES", "check_out_folder", "check_out_file", "check_input_file",
           "check_run_store", "check_scheduler"]

#: Address schemes of Dask's communication layer that ``--scheduler`` accepts.
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "inproc", "ucx")
#: Schemes that need ``host:port`` and whose port :func:`check_scheduler` tries to reach.
NETWORK_SCHEMES = ("tcp", "tls", "ws", "wss")


def _nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists (the current folder for a relative path)."""
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_parent(path: Path, option: str, shown: str) -> None:
    """The nearest existing ancestor of a path to be created is a writable folder."""
    parent = _nearest_existing(path.parent if path.parent != path else path)
    if not parent.is_dir():
        raise UqbrakeError(f"{option} {shown}: {parent} is a file; expected a folder above it to create it in")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UqbrakeError(f"{option} {shown}: folder {parent} is not writable; expected a folder you may write to")


def check_out_folder(path, *, option: str = "--out", marker: str = "manifest.json",
                     what: str = "an existing run store") -> Path:
    """Check that ``path`` can become (or already is) the output folder of a run.

    Accepted: a path that does not exist yet under a writable folder, an empty folder, or a
    folder holding ``marker`` (for a run store, its ``manifest.json``: the run resumes there).

    Parameters
    ----------
    path : str or path-like
        The folder the user named.
    option : str
        The option's name in messages (default ``"--out"``).
    marker : str
        Entry that marks a folder this command may reuse (default ``"manifest.json"``).
    what : str
        What such a folder is, for messages (default ``"an existing run store"``).

    Returns
    -------
    pathlib.Path
        ``path`` as given, as a :class:`~pathlib.Path`.

    Raises
    ------
    UqbrakeError
        ``path`` is a file (or another non-folder), a non-empty folder without ``marker`` (the
        message counts its entries), or not writable, or the nearest existing folder above a new
        ``path`` is a file or not writable.
    """
    p = Path(path)
    expected = f"expected a folder (a new one, or {what})"
    if p.exists() or p.is_symlink():
        if not p.is_dir():
            kind = "a file" if p.is_file() else "not a folder"
            raise UqbrakeError(f"{option} {path}: is {kind}; {expected}")
        if not (p / marker).exists():
            entries = sum(1 for _ in p.iterdir())
            if entries:
                raise UqbrakeError(f"{option} {path}: folder holds {entries} entr{'y' if entries == 1 else 'ies'} "
                                   f"and no {marker}; {expected}, or an empty folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise UqbrakeError(f"{option} {path}: folder is not writable; expected a folder you may write to")
        return p
    _check_parent(p, option, str(path))
    return p


def check_out_file(path, *, option: str = "--json") -> Path:
    """Check that ``path`` can be written as an output file (its folders may still be missing).

    Parameters
    ----------
    path : str or path-like
    option : str
        The option's name in messages.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    UqbrakeError
        ``path`` is a folder, or the nearest existing folder above it is a file or not writable.
    """
    p = Path(path)
    if p.is_dir():
        raise UqbrakeError(f"{option} {path}: is a folder; expected a file name to write")
    if p.exists() and not os.access(p, os.W_OK):
        raise UqbrakeError(f"{option} {path}: file is not writable; expected a file you may overwrite")
    if not p.exists():
        _check_parent(p, option, str(path))
    return p


def check_input_file(path, *, option: str, what: str, suffixes: tuple[str, ...] = ()) -> Path:
    """Check that ``path`` names an existing file, with one of ``suffixes`` when given.

    Parameters
    ----------
    path : str or path-like
    option : str
        The option (or argument) name in messages, e.g. ``"--measured"`` or ``"SPEC"``.
    what : str
        What the file should hold, for messages, e.g. ``"a study spec (TOML)"``.
    suffixes : tuple of str, optional
        Accepted lower-case endings such as ``(".csv", ".uff")``; empty: any.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    UqbrakeError
        Unknown ending, no such file, or a folder.
    """
    p = Path(path)
    if suffixes and not p.name.lower().endswith(tuple(suffixes)):
        raise UqbrakeError(f"{option} {path}: unknown ending {p.suffix or '(none)'!r}; expected {what} "
                           f"ending in {', '.join(suffixes)}")
    if p.is_dir():
        raise UqbrakeError(f"{option} {path}: is a folder; expected {what}")
    if not p.is_file():
        raise UqbrakeError(f"{option} {path}: no such file; expected {what}")
    return p


def check_run_store(path, *, option: str = "store") -> Path:
    """Check that ``path`` is a run store folder (one holding ``manifest.json``), for reading.

    Parameters
    ----------
    path : str or path-like
    option : str
        The argument's name in messages (default ``"store"``).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    UqbrakeError
        No such folder, a file, or a folder without ``manifest.json``.
    """
    p = Path(path)
    expected = "expected a run store folder (written by 'uqbrake run')"
    if not p.exists():
        raise UqbrakeError(f"{option} {path}: is not a run store (no such folder); {expected}")
    if not p.is_dir():
        raise UqbrakeError(f"{option} {path}: is not a run store (a file); {expected}")
    if not (p / "manifest.json").is_file():
        raise UqbrakeError(f"{option} {path}: is not a run store (no manifest.json); {expected}")
    return p


def _scheduler_parts(address: str, option: str) -> tuple[str, str | None, int | None]:
    """``(scheme, host, port)`` of a scheduler address, checked for syntax only."""
    example = "tcp://host:8786"
    text = str(address).strip()
    if "://" not in text:
        raise UqbrakeError(f"{option} {address}: expected an address like {example}")
    parts = urlsplit(text)
    scheme = parts.scheme.lower()
    if scheme not in SCHEDULER_SCHEMES:
        raise UqbrakeError(f"{option} {address}: unknown scheme {parts.scheme!r}; expected one of "
                           f"{', '.join(SCHEDULER_SCHEMES)}, as in {example}")
    if scheme == "inproc":
        return scheme, None, None
    if parts.path.strip("/") or parts.query or parts.fragment:
        raise UqbrakeError(f"{option} {address}: unexpected path {parts.path + parts.query!r}; "
                           f"expected an address like {example}")
    try:
        port = parts.port
    except ValueError:
        port = -1
    host = parts.hostname
    if not host:
        raise UqbrakeError(f"{option} {address}: no host; expected an address like {example}")
    if port == -1 or (port is not None and not 1 <= port <= 65535):
        raise UqbrakeError(f"{option} {address}: port {parts.netloc.rpartition(':')[2]!r} is not an integer "
                           f"in 1..65535; expected an address like {example}")
    if port is None and scheme in NETWORK_SCHEMES:
        raise UqbrakeError(f"{option} {address}: no port; expected an address like {scheme}://{host}:8786")
    return scheme, host, port


def check_scheduler(address, *, timeout_s: float = 3.0, option: str = "--scheduler") -> str:
    """Check a Dask scheduler address: its syntax, then (tcp, tls, ws, wss) that its port answers.

    Reachability is a plain TCP connection (:func:`socket.create_connection`) that is closed at
    once: it shows that something listens there, not that it is a Dask scheduler.

    Parameters
    ----------
    address : str
        ``scheme://host:port`` with a scheme of :data:`SCHEDULER_SCHEMES`; ``inproc://...`` and
        ``ucx://host[:port]`` are checked for syntax only.
    timeout_s : float
        Longest wait for the connection [s] (default 3).
    option : str
        Where the address came from, for messages (default ``"--scheduler"``).

    Returns
    -------
    str
        The normalised address: lower-case scheme, ``host:port`` (IPv6 hosts in brackets), no
        trailing slash.

    Raises
    ------
    UqbrakeError
        Not an address of a known scheme with a host and an integer port in 1..65535, or no
        connection within ``timeout_s`` (the message says why: refused, timed out, unknown host).
    """
    scheme, host, port = _scheduler_parts(address, option)
    if scheme == "inproc":
        return str(address).strip()
    shown_host = f"[{host}]" if ":" in host else host
    normal = f"{scheme}://{shown_host}" + ("" if port is None else f":{port}")
    if scheme not in NETWORK_SCHEMES:
        return normal
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except ConnectionRefusedError:
        why = "connection refused"
    except socket.gaierror as exc:
        why = f"unknown host {host!r}: {exc.strerror or exc}"
    except (TimeoutError, socket.timeout):
        why = "timed out"
    except OSError as exc:
        why = exc.strerror or str(exc)
    else:
        return normal
    raise UqbrakeError(f"{option} {address}: no Dask scheduler reachable within {timeout_s:g} s ({why})")
