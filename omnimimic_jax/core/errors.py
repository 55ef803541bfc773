"""The project's error for bad input: a file, a field or a value a user can fix.

Every module raises a subclass of :class:`InputError` (a bad export, label bank, checkpoint, manifest,
motion file, command-line value) with a message that names the file, the field and what was expected.
The entry points (:func:`experiments.cli.run`) print such an error as one line, ``error: <message>``,
and exit 1; anything else is a bug and keeps its traceback (as does an InputError with
``OMNIMIMIC_DEBUG=1``).
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input the user can fix; the message names the file, the field and what was expected."""
