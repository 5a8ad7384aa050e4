"""Small CSV tables (measured frequencies, modes) whose errors name the file, the line and the column.

Lines are counted as an editor shows them: 1-based, the header, ``#`` comment lines and blank
lines included. A message reads ``data.csv: line 4, column 'frequency_hz': 'nan' is not a
positive finite number``.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

from uqbrake.errors import UqbrakeError

__all__ = ["CSVInputError", "CSVTable", "read_csv_table"]


class CSVInputError(UqbrakeError):
    """A CSV input that cannot be used; the message starts with the file name."""


@dataclass(frozen=True)
class CSVTable:
    """The rows of a CSV file below its header.

    Attributes
    ----------
    path : pathlib.Path
    columns : tuple of str
        The header's column names, stripped.
    rows : tuple of dict
        One ``{column: text}`` per data row (missing trailing fields are ``""``).
    lines : tuple of int
        The file line of each row (1-based, header and comment lines counted).
    """

    path: Path
    columns: tuple
    rows: tuple
    lines: tuple

    def require(self, *columns: str) -> None:
        """Refuse a table without all of ``columns``, naming the ones missing and the ones found."""
        missing = sorted(set(columns) - set(self.columns))
        if missing:
            raise CSVInputError(f"{self.path}: missing columns {missing}; found {sorted(self.columns)}")

    def number(self, k: int, column: str, *, positive: bool = False, empty: float | None = None) -> float:
        """Row ``k``'s ``column`` as a finite float (``> 0`` when ``positive``).

        ``empty`` is returned for an empty field when given; otherwise an empty field is an error.

        Raises
        ------
        CSVInputError
            ``FILE: line L, column 'C': 'TEXT' is not a [positive] finite number``.
        """
        text = self.rows[k].get(column, "").strip()
        if text == "" and empty is not None:
            return empty
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or (positive and value <= 0):
            raise CSVInputError(f"{self.path}: line {self.lines[k]}, column {column!r}: {text!r} is not a "
                                f"{'positive ' if positive else ''}finite number")
        return value

    def numbers(self, column: str, *, positive: bool = False, empty: float | None = None) -> list[float]:
        """:meth:`number` of every row."""
        return [self.number(k, column, positive=positive, empty=empty) for k in range(len(self.rows))]


def read_csv_table(path: str | os.PathLike, *, what: str = "a CSV table", hint: str = "") -> CSVTable:
    """Read a CSV file with a header line; ``#`` lines are comments, blank lines are skipped.

    Parameters
    ----------
    path : str or path-like
    what : str
        What the file should hold, for messages (e.g. ``"measured modes (CSV)"``).
    hint : str
        Appended to the message about a row with more fields than the header.

    Returns
    -------
    CSVTable

    Raises
    ------
    CSVInputError
        No such file, a folder, not UTF-8 text, no header, no data row, or a row with more fields
        than the header (its line named).
    """
    path = Path(path)
    if path.is_dir():
        raise CSVInputError(f"{path}: is a folder; expected {what}")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise CSVInputError(f"{path}: no such file; expected {what}") from None
    except UnicodeDecodeError as exc:
        raise CSVInputError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}); expected {what}") from None
    except OSError as exc:
        raise CSVInputError(f"{path}: cannot read ({exc.strerror}); expected {what}") from None
    kept = [(i + 1, line) for i, line in enumerate(text.splitlines(keepends=True))
            if not line.lstrip().startswith("#")]
    reader = csv.reader(line for _, line in kept)
    header, rows, lines = None, [], []
    try:
        for fields in reader:
            if not any(f.strip() for f in fields):
                continue
            line = kept[reader.line_num - 1][0]
            if header is None:
                header = tuple(f.strip() for f in fields)
                continue
            if len(fields) > len(header):
                raise CSVInputError(f"{path}: line {line} has {len(fields)} fields, more than the {len(header)} "
                                    f"columns of the header {list(header)}{hint}")
            rows.append(dict(zip(header, [*fields, *[""] * (len(header) - len(fields))], strict=True)))
            lines.append(line)
    except csv.Error as exc:
        line = kept[max(reader.line_num, 1) - 1][0] if kept else 1
        raise CSVInputError(f"{path}: line {line}: not valid CSV ({exc})") from None
    if header is None:
        raise CSVInputError(f"{path}: empty (no header line); expected {what}")
    if not rows:
        raise CSVInputError(f"{path}: no data rows below the header {list(header)}; expected {what}")
    return CSVTable(path, header, tuple(rows), tuple(lines))
