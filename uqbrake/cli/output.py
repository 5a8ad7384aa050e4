"""The one way a verb writes its JSON result: ``--json PATH``, where ``-`` is standard output.

Every verb that produces a result takes ``--json PATH`` (:func:`add_json_option`). ``PATH`` ``-``
writes the JSON document to standard output, and nothing else goes there: the verb's
human-readable summary goes to standard error instead (:func:`summary_stream`), except for
``cea`` and ``status``, whose tables the JSON replaces (as their help says). A file path is
checked before any work (:func:`check_json_target`) and written atomically (a temporary file in
the same folder, then :func:`os.replace`), so an interrupted verb never leaves half a document.

Numbers stay numbers: :func:`json_ready` turns numpy scalars and arrays into Python numbers and
lists, and NaN or infinities into ``null`` (JSON has no NaN), so every verb's JSON is strict JSON.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from uqbrake.errors import UqbrakeError
from uqbrake.files import atomic_write

__all__ = ["STDOUT", "add_json_option", "check_json_target", "dumps", "json_ready", "shown", "summary_stream",
           "write_json"]

#: The ``--json`` value that means standard output.
STDOUT = "-"


def add_json_option(parser, *, required: bool = False, bare: bool = False, what: str = "the result",
                    text: str = "the human-readable summary then goes to standard error") -> None:
    """Add ``--json PATH`` (``dest="json_out"``) to a verb's parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser or argument group
    required : bool
        The option must be given (verbs whose only output is the JSON).
    bare : bool
        ``--json`` without a value means ``-`` (standard output): the verbs where ``--json`` used
        to be a flag keep their meaning.
    what : str
        What the JSON holds, for the help text.
    text : str
        What becomes of the human-readable output under ``--json -``, for the help text.
    """
    extra = " ('--json' alone: the same)" if bare else ""
    help_text = f"write {what} as JSON to PATH; '-' writes it to standard output{extra}, and {text}"
    kwargs = {"nargs": "?", "const": STDOUT} if bare else {}
    parser.add_argument("--json", dest="json_out", metavar="PATH", default=None, required=required,
                        help=help_text, **kwargs)


def check_json_target(path, *, option: str = "--json") -> None:
    """Check before any work that ``path`` can be written (nothing to check for ``-`` or ``None``).

    Raises
    ------
    UqbrakeError
        ``path`` is a folder, or not writable, or the nearest existing folder above it is a file
        or not writable (:func:`uqbrake.run.preflight.check_out_file`).
    """
    from uqbrake.run.preflight import check_out_file

    if path is not None and path != STDOUT:
        check_out_file(path, option=option)


def shown(path) -> str:
    """``path`` as a summary line names it: ``standard output`` for ``-``."""
    return "standard output" if path == STDOUT else str(path)


def summary_stream(path):
    """Where a verb prints its human-readable summary: standard error when ``path`` is ``-``
    (standard output then holds exactly one JSON document), else standard output."""
    return sys.stderr if path == STDOUT else sys.stdout


def json_ready(obj):
    """``obj`` with numpy scalars and arrays as Python numbers and lists, tuples as lists, paths as
    strings and non-finite floats as ``None``; dict keys become strings."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, Path):
        return str(obj)
    tolist = getattr(obj, "tolist", None)  # numpy scalars and arrays
    if callable(tolist):
        return json_ready(tolist())
    raise TypeError(f"cannot write {type(obj).__name__} {obj!r} as JSON; expected numbers, text, lists or dicts")


def dumps(obj) -> str:
    """Strict JSON text of ``obj`` (:func:`json_ready`, ``indent=2``), ending in a newline."""
    return json.dumps(json_ready(obj), indent=2, allow_nan=False) + "\n"


def write_json(obj, path, *, option: str = "--json") -> None:
    """Write ``obj`` as JSON (``indent=2``) to ``path``, or to standard output for ``-``.

    A file is written atomically: a temporary file in its folder (created when missing), then
    :func:`os.replace`.

    Raises
    ------
    UqbrakeError
        The file cannot be written (the message names the option, the path and the reason).
    """
    text = dumps(obj)
    if path == STDOUT:
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(target, text)
    except OSError as exc:
        raise UqbrakeError(f"{option} {path}: cannot write ({exc.strerror or exc}); expected a writable file") from None
