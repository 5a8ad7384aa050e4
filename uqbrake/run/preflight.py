"""TEMPORARY stand-in (replaced by the bad-inputs branch)."""

from __future__ import annotations

from pathlib import Path

from uqbrake.errors import UqbrakeError


def check_out_folder(path, *, option="--out") -> Path:
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UqbrakeError(f"{option} {p}: is a file; expected a folder")
    return p


def check_scheduler(address, *, timeout_s=3.0) -> str:
    return str(address)
