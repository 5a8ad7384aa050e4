"""The checksum ledger of a run store: ``DIR/ledger.jsonl``, one line per record file written.

Each line is a JSON object ``{"name": "KEY.npz", "size": BYTES, "sha256": HEX}``. The writer
appends a record's line *before* it moves the record into place, so a record file that exists
has its line (a writer killed in between leaves a line without a file: that realisation is
simply pending). A later line for the same name supersedes an earlier one. A writer killed in
the middle of an append leaves a last line without its newline; readers skip it and the next
writer cuts it off (:func:`repair_tail`) before appending.

Records written before the ledger existed have no line; they are checked by reading them (the
``.npz`` archive carries a CRC-32 per array) and given a line by the next ``uqbrake run``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

from uqbrake.files import atomic_write

__all__ = ["LEDGER_NAME", "RecordSum", "append_sums", "read_ledger", "repair_tail", "rewrite_ledger"]

#: The ledger's file name inside a store folder.
LEDGER_NAME = "ledger.jsonl"


@dataclass(frozen=True)
class RecordSum:
    """Size and SHA-256 of one record file as written.

    Attributes
    ----------
    name : str
        The file name inside ``records/`` (``KEY.npz`` or ``KEY.failed.npz``).
    size : int
        Bytes.
    sha256 : str
        Hex digest of the file's bytes.
    """

    name: str
    size: int
    sha256: str

    @classmethod
    def of(cls, name: str, data: bytes) -> "RecordSum":
        """The sum of ``data`` to be written as ``records/name``."""
        return cls(name=name, size=len(data), sha256=hashlib.sha256(data).hexdigest())

    def line(self) -> bytes:
        """The ledger line (JSON and a newline)."""
        return (json.dumps({"name": self.name, "size": self.size, "sha256": self.sha256}) + "\n").encode()


def read_ledger(root) -> dict[str, RecordSum]:
    """The latest :class:`RecordSum` of every record file named in ``root/ledger.jsonl``.

    Lines that do not parse (a last line cut by a killed writer) are skipped. Returns an empty
    dictionary when there is no ledger.
    """
    path = Path(root) / LEDGER_NAME
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return {}
    sums: dict[str, RecordSum] = {}
    for raw in data.split(b"\n"):
        if not raw.strip():
            continue
        try:
            d = json.loads(raw)
            s = RecordSum(name=str(d["name"]), size=int(d["size"]), sha256=str(d["sha256"]))
        except (ValueError, KeyError, TypeError):
            continue
        sums[s.name] = s
    return sums


def repair_tail(root) -> bool:
    """Cut a last line left without its newline by a killed writer; ``True`` if one was cut.
    (Writer only: appending after such a line would glue two entries together.)"""
    path = Path(root) / LEDGER_NAME
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return False
    if not data or data.endswith(b"\n"):
        return False
    keep = data[: data.rfind(b"\n") + 1]
    with open(path, "r+b") as fh:
        fh.truncate(len(keep))
    return True


def append_sums(root, sums: Iterable[RecordSum]) -> None:
    """Append the lines of ``sums`` to the ledger in one write (writer only)."""
    payload = b"".join(s.line() for s in sums)
    if payload:
        with open(Path(root) / LEDGER_NAME, "ab") as fh:
            fh.write(payload)


def rewrite_ledger(root, sums: Mapping[str, RecordSum]) -> None:
    """Replace the ledger by one line per entry of ``sums`` (sorted by name), atomically (writer only)."""
    atomic_write(Path(root) / LEDGER_NAME, b"".join(sums[k].line() for k in sorted(sums)))
