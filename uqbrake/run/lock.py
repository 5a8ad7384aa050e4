"""One writer per run store: the lock file ``DIR/writer.lock``.

``uqbrake run`` (:func:`~uqbrake.run.runner.run_study`) holds an exclusive :func:`fcntl.flock` on
``DIR/writer.lock`` from before it reads the store's manifest until its last write. The kernel
drops the lock when the holding process ends, however it ends (``kill -9`` included), so a lock
is never left behind by a dead process; the file itself stays, and names its last holder (host,
PID, start time, command line) so that a refused second writer can say who holds the store. A
holder that died without clearing the file is reported as a *stale* entry when the next writer
takes the lock.

A second writer does not wait unless asked to (``wait_s``): it is refused with one line naming
the holder (:class:`StoreBusy`). Readers (``status``, ``analyze``, ...) never lock; they only ask
whether a writer is live (:func:`live_writer`), to tell records being written from damaged ones.

On NFS, Linux emulates ``flock`` with POSIX byte-range locks, which work across hosts; the lock
needs a POSIX system (:mod:`fcntl`).
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from uqbrake.errors import UqbrakeError

__all__ = ["LOCK_NAME", "LockHolder", "StoreBusy", "WriterLock", "live_writer", "read_holder"]

#: The lock file's name inside a store folder.
LOCK_NAME = "writer.lock"


class StoreBusy(UqbrakeError):
    """Another live process writes the store."""


@dataclass(frozen=True)
class LockHolder:
    """Who holds (or last held) a store's writer lock.

    Attributes
    ----------
    host : str
        ``socket.gethostname()`` of the holder.
    pid : int
        Its process id.
    started_utc : str
        When it took the lock (ISO 8601, UTC).
    command : str
        Its command line.
    """

    host: str
    pid: int
    started_utc: str
    command: str

    @classmethod
    def this_process(cls) -> "LockHolder":
        """The holder entry of the calling process."""
        return cls(host=socket.gethostname(), pid=os.getpid(),
                   started_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                   command=" ".join([Path(sys.argv[0]).name if sys.argv else "python", *sys.argv[1:]])[:300])

    def describe(self) -> str:
        """``"PID 1234 on host brake-01 (uqbrake run spec.toml ...) since 2026-...Z"``."""
        return f"PID {self.pid} on host {self.host} ({self.command}) since {self.started_utc}"

    def is_alive(self) -> bool | None:
        """Whether the holder still runs: ``True``/``False`` on this host, ``None`` for another host
        (a process there cannot be looked up)."""
        if self.host != socket.gethostname():
            return None
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:  # another user's live process
            return True
        return True


def read_holder(root) -> LockHolder | None:
    """The holder entry written in ``root/writer.lock`` (``None``: no file, empty, or unreadable).

    An entry is left by a holder that died without clearing it; :func:`live_writer` tells the two
    apart.
    """
    try:
        text = (Path(root) / LOCK_NAME).read_text()
        d = json.loads(text)
        return LockHolder(host=str(d["host"]), pid=int(d["pid"]), started_utc=str(d["started_utc"]),
                          command=str(d["command"]))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def live_writer(root) -> LockHolder | None:
    """The live writer of the store at ``root``, or ``None``.

    A holder on another host counts as live (it cannot be checked from here); one on this host
    counts when its process still runs.
    """
    holder = read_holder(root)
    if holder is None or holder.is_alive() is False:
        return None
    return holder


class WriterLock:
    """Context manager holding the writer lock of the store at ``root``.

    Parameters
    ----------
    root : path
        The store folder (must exist).
    wait_s : float
        Seconds to wait for a busy store before giving up (0: refuse at once).

    Attributes
    ----------
    stale : LockHolder or None
        After entering: the entry of an earlier holder that ended without clearing the lock file
        (e.g. killed), if any.

    Raises
    ------
    StoreBusy
        On entering, when another process holds the lock after ``wait_s``.
    """

    def __init__(self, root, *, wait_s: float = 0.0):
        self.root = Path(root)
        self.wait_s = float(wait_s)
        self.stale: LockHolder | None = None
        self._fd: int | None = None

    def __enter__(self) -> "WriterLock":
        import fcntl

        path = self.root / LOCK_NAME
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        deadline = time.monotonic() + max(self.wait_s, 0.0)
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    holder = self._holder_of_busy_lock()
                    os.close(fd)
                    waited = f" after waiting {self.wait_s:g} s" if self.wait_s > 0 else ""
                    who = holder.describe() if holder is not None else "another process"
                    raise StoreBusy(f"{self.root} is being written by {who}{waited}; one writer at a time: "
                                    f"wait for it to finish (uqbrake run --wait SECONDS), or stop it") from None
                time.sleep(0.1)
        previous = read_holder(self.root)
        if previous is not None and previous.pid != os.getpid():
            self.stale = previous
        me = LockHolder.this_process()
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(me.__dict__) + "\n").encode(), 0)
        self._fd = fd
        return self

    def _holder_of_busy_lock(self) -> LockHolder | None:
        """The holder's entry; it may be a moment late (the holder writes it after locking)."""
        for _ in range(20):
            holder = read_holder(self.root)
            if holder is not None:
                return holder
            time.sleep(0.05)
        return None

    def __exit__(self, *exc) -> None:
        import fcntl

        if self._fd is None:
            return
        try:
            os.ftruncate(self._fd, 0)  # no holder any more
            fcntl.flock(self._fd, fcntl.LOCK_UN)
        finally:
            os.close(self._fd)
            self._fd = None
