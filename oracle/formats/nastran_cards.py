"""NASTRAN bulk data cards: their fields in small-field (8 characters), large-field (``NAME*``,
16 characters, continued on a ``*`` line) and free-field (comma-separated) format, and the
numbers in them (``1.5-3`` means ``1.5E-3``).

A card is returned as its list of fields: field 1 is the card name, fields 2-9 of the first line
and of each continuation line follow in order (the continuation markers of fields 1 and 10 are
dropped), so that field ``k`` of the card is ``fields[k - 1]`` whatever the format. Lines starting
``$`` are comments; ``BEGIN BULK`` starts and ``ENDDATA`` ends the bulk data when present.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from oracle.formats.errors import line_error

__all__ = ["Card", "format_card", "format_real", "parse_int", "parse_real", "read_cards"]

_EXPONENT = re.compile(r"(?<=[0-9.])([+-])(?=\d+$)")


@dataclass(frozen=True)
class Card:
    """One bulk data card.

    Attributes
    ----------
    name : str
        Upper case, without the large-field ``*``.
    fields : tuple of str
        Fields 2, 3, ... of the card, stripped; ``""`` for a blank field.
    line : int
        The 1-based line of the file where the card starts.
    """

    name: str
    fields: tuple
    line: int


def _split(text: str, path, number: int) -> tuple[str, list[str], bool]:
    """``(field 1, data fields, is large-field)`` of one physical line."""
    if "," in text:
        parts = [p.strip() for p in text.rstrip("\n").split(",")]
        if len(parts) > 10 and any(parts[10:]):
            raise line_error(path, number, f"{len(parts)} free fields; expected at most 10 per line")
        head = parts[0]
        large = head.endswith("*") or head.startswith("*")
        per_line = 4 if large else 8
        return head, (parts[1:1 + per_line] + [""] * per_line)[:per_line], large
    text = text.rstrip("\n").expandtabs(8)
    head = text[:8].strip()
    if head.endswith("*") or head.startswith("*"):
        return head, [text[8 + 16 * k: 24 + 16 * k].strip() for k in range(4)], True
    return head, [text[8 + 8 * k: 16 + 8 * k].strip() for k in range(8)], False


def read_cards(path: str | os.PathLike, names=None) -> list[Card]:
    """The cards of a bulk data file.

    Parameters
    ----------
    path : str or path-like
    names : collection of str, optional
        Card names to return (upper case); default every card.

    Returns
    -------
    list of Card
        In file order. Trailing blank fields are dropped.
    """
    path = Path(path)
    with open(path, encoding="utf-8", errors="replace") as handle:
        lines = handle.readlines()
    if any(line.strip().upper().startswith("BEGIN BULK") for line in lines):
        start = next(i for i, line in enumerate(lines) if line.strip().upper().startswith("BEGIN BULK")) + 1
    else:
        start = 0
    cards, current = [], None
    for number, line in enumerate(lines[start:], start + 1):
        stripped = line.strip()
        if not stripped or stripped.startswith("$"):
            continue
        if stripped.upper().startswith("ENDDATA"):
            break
        head, data, _ = _split(line, path, number)
        is_continuation = head == "" or head[0] in "+*"
        if is_continuation:
            if current is None:
                raise line_error(path, number, "continuation line before any card; expected a card name in field 1")
            current[1].extend(data)
            continue
        if current is not None:
            cards.append(current)
        current = (head.rstrip("*").upper(), list(data), number)
    if current is not None:
        cards.append(current)
    out = []
    for name, fields, number in cards:
        if names is not None and name not in names:
            continue
        while fields and fields[-1] == "":
            fields.pop()
        out.append(Card(name, tuple(fields), number))
    return out


def parse_int(text: str, path, line: int, what: str) -> int:
    """The integer in a field; ``FormatError`` naming file, line and ``what`` otherwise."""
    try:
        return int(text)
    except ValueError:
        raise line_error(path, line, f"{what} {text!r}; expected an integer") from None


def parse_real(text: str, path, line: int, what: str) -> float:
    """The real number in a field (``1.5E-3``, ``1.5D-3``, ``1.5-3``, ``.5``; blank is 0.0)."""
    if text == "":
        return 0.0
    normal = _EXPONENT.sub(r"E\1", text.upper().replace("D", "E"))
    try:
        return float(normal)
    except ValueError:
        raise line_error(path, line, f"{what} {text!r}; expected a real number") from None


def format_real(value: float, width: int | None) -> str:
    """A real number as text: exact (shortest round-trip repr) when ``width`` is None or it fits,
    else the closest of the fixed-point and exponent forms (NASTRAN's ``-1.2345-5``, without
    ``E``) that fit ``width`` characters."""
    value = float(value)
    plain = repr(value).upper()
    if width is None or len(plain) <= width:
        return plain
    candidates = []
    for digits in range(17, 0, -1):
        mantissa, exponent = f"{value:.{digits - 1}E}".split("E")
        if "." not in mantissa:
            mantissa += "."
        candidates.append((f"{mantissa}{int(exponent):+d}", float(f"{mantissa}E{exponent}")))
    for decimals in range(width, -1, -1):
        text = f"{value:.{decimals}f}"
        candidates.append((text if "." in text else text + ".", float(text)))
    fitting = [(abs(v - value), len(t), t) for t, v in candidates if len(t) <= width]
    if not fitting:
        raise ValueError(f"{value!r} does not fit {width} characters; expected a wider field")
    return min(fitting)[2]


def format_card(name: str, fields, style: str) -> str:
    """One card's lines in ``style`` ``"free"``, ``"small"`` or ``"large"``.

    Parameters
    ----------
    name : str
    fields : sequence of str
        Fields 2, 3, ... already formatted to fit (8 or 16 characters).
    style : str

    Returns
    -------
    str
        The lines, each ending ``\\n``; continuation lines start ``+`` (``*`` for large field).
    """
    fields = list(fields)
    per_line = 4 if style == "large" else 8
    chunks = [fields[k:k + per_line] for k in range(0, max(len(fields), 1), per_line)]
    lines = []
    for k, chunk in enumerate(chunks):
        if style == "free":
            lines.append(",".join([name if k == 0 else "+"] + chunk))
        elif style == "small":
            lines.append(f"{name if k == 0 else '+':<8}" + "".join(f"{f:>8}" for f in chunk))
        else:
            lines.append(f"{name + '*' if k == 0 else '*':<8}" + "".join(f"{f:>16}" for f in chunk))
    return "\n".join(lines) + "\n"
