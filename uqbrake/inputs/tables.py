"""Typed reading of TOML tables, with errors that name the file, the key, the value and the expectation.

A :class:`TableReader` carries the name of the file being read; each of its methods reads one key
(or one sub-table) and raises :class:`~uqbrake.errors.SpecError` with a message of the form
``FILE: KEY: expected WHAT, got VALUE``. The study spec (:mod:`uqbrake.study.spec`) and the
oracle kinds' ``[oracle]`` parsers (:mod:`uqbrake.oracles.registry`) read their tables with it.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from uqbrake.errors import SpecError

__all__ = ["MISSING", "TableReader", "is_number", "file_sha256"]


class _Missing:
    """Type of :data:`MISSING` (shown as "nothing (missing)" in messages)."""

    __slots__ = ()

    def __repr__(self) -> str:
        return "MISSING"


#: Marker of a key that is absent (``None`` is a legitimate default).
MISSING = _Missing()

_KINDS = ("str", "int", "number", "bool", "list")


def is_number(v) -> bool:
    """Whether ``v`` is an ``int`` or ``float`` (``bool`` is not a number here)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _has_kind(v, kind: str) -> bool:
    if kind == "str":
        return isinstance(v, str)
    if kind == "int":
        return isinstance(v, int) and not isinstance(v, bool)
    if kind == "number":
        return is_number(v) and math.isfinite(float(v))
    if kind == "bool":
        return isinstance(v, bool)
    return isinstance(v, list)


@dataclass(frozen=True)
class TableReader:
    """Reads keys of TOML tables from ``source`` (a file name, or ``"<spec>"``).

    ``path`` arguments are the dotted key of the table being read (``"oracle"``,
    ``"oracle.K[1]"``), used in messages only.
    """

    source: str

    def fail(self, key: str, value: Any, expected: str) -> SpecError:
        """The error ``SOURCE: KEY: expected EXPECTED, got VALUE`` (to be raised by the caller)."""
        shown = "nothing (missing)" if value is MISSING else f"{value!r}"
        return SpecError(f"{self.source}: {key}: expected {expected}, got {shown}")

    def table(self, parent: Mapping, key: str, path: str, *, required: bool) -> dict:
        """Sub-table ``parent[key]``; ``{}`` when absent and not ``required``."""
        v = parent.get(key, MISSING)
        if v is MISSING:
            if required:
                raise self.fail(path, v, "a table")
            return {}
        if not isinstance(v, dict):
            raise self.fail(path, v, "a table")
        return v

    def no_unknown(self, table: Mapping, allowed, path: str) -> None:
        """Refuse the first key of ``table`` that is not in ``allowed``."""
        for k in table:
            if k not in allowed:
                key = f"{path}.{k}" if path else k
                raise SpecError(f"{self.source}: {key}: unknown key (value {table[k]!r}); "
                                f"expected one of {sorted(allowed)}")

    def get(self, table: Mapping, key: str, path: str, kind: str, default=MISSING,
            check: Callable[[Any], bool] | None = None, expect: str = ""):
        """Value of ``table[key]``, of ``kind`` ("str", "int", "number", "bool", "list").

        ``default`` is returned when the key is absent (absent without a default is an error);
        ``check`` is an extra condition on a present value; ``expect`` says what was expected in
        the message (default: ``kind``). A "number" is returned as ``float`` (finite).
        """
        if kind not in _KINDS:
            raise ValueError(f"kind must be one of {list(_KINDS)}, got {kind!r}")
        v = table.get(key, MISSING)
        full = f"{path}.{key}"
        if v is MISSING:
            if default is MISSING:
                raise self.fail(full, v, expect or kind)
            return default
        if not _has_kind(v, kind) or (check is not None and not check(v)):
            raise self.fail(full, v, expect or kind)
        return float(v) if kind == "number" else v

    def resolve_path(self, key: str, value: str, base_dir: Path, *, want_dir: bool) -> Path:
        """``value`` relative to ``base_dir`` (the file's folder), else to the repository root
        above it (the first folder holding ``pyproject.toml``); resolved and checked to exist."""
        tried = []
        candidates = [base_dir / value]
        for parent in [base_dir, *base_dir.parents]:
            if (parent / "pyproject.toml").exists():
                candidates.append(parent / value)
                break
        for c in candidates:
            c = c.resolve()
            tried.append(str(c))
            if (c.is_dir() if want_dir else c.is_file()):
                return c
        raise self.fail(key, value, f"an existing {'folder' if want_dir else 'file'} (tried {tried})")


def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes, read in blocks of 1 MiB."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
