"""The entry points' error handling: expected errors as one line, bugs with their traceback."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

from omnimimic_jax.errors import InputError

DEBUG_VARIABLE = "OMNIMIMIC_DEBUG"


def run(main: Callable[[], object]) -> None:
    """Call ``main()`` and exit: an :class:`~omnimimic_jax.errors.InputError` prints ``error: <message>``
    on stderr and exits 1 (with ``OMNIMIMIC_DEBUG=1`` it is raised, traceback and all), as does a
    ``SystemExit`` with a message (the scripts' refusals); argparse's exits pass through; otherwise the
    exit status is what ``main`` returned if that is an int, 1 for False, else 0."""
    debug = os.environ.get(DEBUG_VARIABLE, "") not in ("", "0")
    try:
        result = main()
    except InputError as err:
        if debug:
            raise
        print(f"error: {err}", file=sys.stderr)
        sys.exit(1)
    except SystemExit as stop:
        # The scripts' own refusals (SystemExit with a message) read like the rest; argparse's (an int
        # status, its usage already printed) and clean exits pass through.
        if isinstance(stop.code, str) and not debug:
            print(f"error: {stop.code}", file=sys.stderr)
            sys.exit(1)
        raise
    if isinstance(result, bool):
        sys.exit(0 if result else 1)
    sys.exit(result if isinstance(result, int) else 0)
