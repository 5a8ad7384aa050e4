"""Is a record file what was written? Checks against the ledger (:mod:`uqbrake.run.ledger`).

Two depths:

* **fast** (``deep=False``): the file's size against its ledger line; a file without a line
  (written before the ledger existed) must open as a zip archive with a ``meta`` entry (this
  reads only the archive's directory at its end, so truncated and emptied files fail).
* **deep** (``deep=True``): the file's SHA-256 against its ledger line; a file without a line
  must parse completely as a record of its own key (each array's CRC-32 is checked on reading).

A record that is read for use (:func:`load_checked`) is always checked deeply: its bytes are
hashed as they are parsed, which costs little next to reading them.
"""

from __future__ import annotations

import hashlib
import zipfile
from dataclasses import dataclass
from pathlib import Path

from uqbrake.run.ledger import RecordSum
from uqbrake.run.record import RealisationRecord

__all__ = ["DamagedRecord", "RecordDamage", "check_file", "key_of", "load_checked"]


@dataclass(frozen=True)
class RecordDamage:
    """One damaged record file.

    Attributes
    ----------
    name : str
        File name inside ``records/`` (``KEY.npz`` or ``KEY.failed.npz``).
    reason : str
        What is wrong, e.g. ``"0 bytes, the ledger says 10,562"``.
    """

    name: str
    reason: str

    @property
    def key(self) -> str:
        """The record's content key."""
        return key_of(self.name)

    @property
    def status(self) -> str:
        """``"done"`` or ``"failed"``: which kind of record the file held."""
        return "failed" if self.name.endswith(".failed.npz") else "done"


class DamagedRecord(ValueError):
    """A record file that fails its check; carries the :class:`RecordDamage`."""

    def __init__(self, damage: RecordDamage):
        super().__init__(f"record {damage.name}: {damage.reason}")
        self.damage = damage


def key_of(name: str) -> str:
    """The content key in a record file name (``KEY.npz`` or ``KEY.failed.npz``)."""
    for suffix in (".failed.npz", ".npz"):
        if name.endswith(suffix):
            return name[: -len(suffix)]
    raise ValueError(f"{name!r} is not a record file name (KEY.npz or KEY.failed.npz)")


def _compare(name: str, data: bytes, expected: RecordSum) -> RecordDamage | None:
    if len(data) != expected.size:
        return RecordDamage(name, f"{len(data):,} bytes, the ledger says {expected.size:,}")
    digest = hashlib.sha256(data).hexdigest()
    if digest != expected.sha256:
        return RecordDamage(name, f"SHA-256 {digest[:12]}..., the ledger says "
                                  f"{expected.sha256[:12]}... (same size: bytes changed in place)")
    return None


def _parse(name: str, data: bytes) -> RealisationRecord | RecordDamage:
    try:
        rec = RealisationRecord.from_bytes(data)
    except Exception as exc:  # any failure to parse is damage; the reason names it
        what = "empty (0 bytes)" if not data else f"unreadable ({type(exc).__name__}: {exc})"
        return RecordDamage(name, f"{what}; not in the ledger")
    if rec.key != key_of(name):
        return RecordDamage(name, f"holds the record of key {rec.key}, not {key_of(name)}")
    want = "failed" if name.endswith(".failed.npz") else "done"
    if rec.status != want:
        return RecordDamage(name, f"holds a {rec.status!r} record under a {want!r} name")
    return rec


def check_file(path, expected: RecordSum | None, *, deep: bool = False) -> RecordDamage | None:
    """The damage of the record file at ``path``, or ``None`` when it checks out (or is gone).

    Parameters
    ----------
    path : path
        A file ``records/KEY.npz`` or ``records/KEY.failed.npz``.
    expected : RecordSum or None
        Its ledger line (``None``: the file has none).
    deep : bool
        Checksum (or full parse) instead of size (or archive directory); see the module docstring.
    """
    path = Path(path)
    try:
        if expected is not None and not deep:
            size = path.stat().st_size
            return None if size == expected.size else RecordDamage(
                path.name, f"{size:,} bytes, the ledger says {expected.size:,}")
        if expected is None and not deep:
            if path.stat().st_size == 0:
                return RecordDamage(path.name, "empty (0 bytes); not in the ledger")
            try:
                with zipfile.ZipFile(path) as z:
                    if "meta.npy" not in z.namelist():
                        return RecordDamage(path.name, "archive without its meta entry; not in the ledger")
            except (zipfile.BadZipFile, OSError, EOFError) as exc:
                return RecordDamage(path.name, f"unreadable ({type(exc).__name__}: {exc}); not in the ledger")
            return None
        data = path.read_bytes()
    except FileNotFoundError:
        return None
    if expected is not None:
        return _compare(path.name, data, expected)
    out = _parse(path.name, data)
    return out if isinstance(out, RecordDamage) else None


def load_checked(path, expected: RecordSum | None) -> RealisationRecord:
    """The record at ``path``, its bytes checked against ``expected`` (SHA-256) or, without a
    ledger line, by parsing alone.

    Raises
    ------
    DamagedRecord
        The bytes differ from the ledger's, or do not parse as the record of the file's key.
    FileNotFoundError
        No such file.
    """
    path = Path(path)
    data = path.read_bytes()
    if expected is not None:
        damage = _compare(path.name, data, expected)
        if damage is not None:
            raise DamagedRecord(damage)
    out = _parse(path.name, data)
    if isinstance(out, RecordDamage):
        if expected is not None:  # the checksum matched yet it does not parse: written so
            out = RecordDamage(out.name, out.reason.replace("; not in the ledger", "; its checksum matches the ledger"))
        raise DamagedRecord(out)
    return out
