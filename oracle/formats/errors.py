"""The one error type of the FE file readers and writers."""

from __future__ import annotations

import os

__all__ = ["FormatError", "line_error"]


class FormatError(ValueError):
    """An FE model file that cannot be read or a matrix that cannot be written in a format: the
    message names the file (and the line, 1-based, when there is one) and what was expected."""


def line_error(path: str | os.PathLike, line: int, message: str) -> FormatError:
    """``FormatError("path:line: message")``; ``line`` is 1-based."""
    return FormatError(f"{path}:{line}: {message}")
