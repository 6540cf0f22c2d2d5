"""The one exception type for what the user gave kickcap.

:class:`InputError` means a file, a field, an argument or a device delivered something
other than what was expected; its message names the file (or argument), the field and
what was expected, so the command line shows it without a traceback. Every loader's
own error (``RigError``, ``BodyError``, ``PoseFormatError``, ...) is one. Anything else
that escapes a command is a bug in kickcap, reported as an internal error with its
traceback in a log file (``app.cli``).

It is a ``ValueError`` too, so code that catches ``ValueError`` keeps working.
"""

from __future__ import annotations


class InputError(ValueError):
    """Input that is not what was expected; the message names the file and the field."""
