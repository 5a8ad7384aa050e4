"""Atomic file writes: a temporary file in the target's folder, then :func:`os.replace`.

A process killed at any instant leaves the target either as it was or complete. The temporary is
named ``.tmp-PID-NAME`` (one per process and target), which run stores remove when a writer next
opens them (:meth:`uqbrake.run.store.RunStore.clean`).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["atomic_write", "temporary_name"]


def temporary_name(path: str | os.PathLike) -> Path:
    """The temporary :func:`atomic_write` uses for ``path``: ``.tmp-PID-NAME`` beside it."""
    path = Path(path)
    return path.parent / f".tmp-{os.getpid()}-{path.name}"


def atomic_write(path: str | os.PathLike, data: bytes | str) -> Path:
    """Write ``data`` (bytes, or text written as UTF-8) to ``path`` atomically.

    The file gets the usual permissions of a new file (``0o666`` less the umask); the temporary
    is removed when the write fails.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    tmp = temporary_name(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    try:
        with open(tmp, "wb") as fh:
            fh.write(payload)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
