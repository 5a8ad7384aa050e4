"""The one error base of uqbrake: bad user input that the command line prints as one line.

Every error a user can fix by changing an input (a spec, a file, an option, a store) derives from
:class:`UqbrakeError`, itself a :class:`ValueError`, so library callers may catch either. The
``uqbrake`` command line turns any of them into ``uqbrake: error: MESSAGE`` on standard error and
exit status 2, without a traceback. Messages say what was wrong and what was expected.
"""

from __future__ import annotations

__all__ = ["UqbrakeError", "SpecError"]


class UqbrakeError(ValueError):
    """Bad input to uqbrake: the message names what was given and what was expected."""


class SpecError(UqbrakeError):
    """A study spec (or a TOML file it reads) is invalid; the message names the file, the key, the
    value found and what was expected."""
