"""The entry points' error handling: expected errors as one line, bugs with their traceback."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path

from omnimimic_jax.core.errors import InputError

DEBUG_VARIABLE = "OMNIMIMIC_DEBUG"


def run(main: Callable[[], object]) -> None:
    """Call ``main()`` and exit: an :class:`~omnimimic_jax.core.errors.InputError` prints ``error: <message>``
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


def add_config_options(parser: argparse.ArgumentParser, what: str) -> None:
    """``--set KEY=VALUE`` (repeatable; as ``experiments.train`` takes it) and ``--bank DIR`` for the
    config of ``what`` ("the run", "every variant", "the timed runs")."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"override a config field of {what}: --set dotted.key=value (repeatable)",
    )
    parser.add_argument(
        "--bank", default=None, help=f"label-bank directory of {what} (default: the config's bank_dir)"
    )


def add_run_options(parser: argparse.ArgumentParser, what: str, runs_layout: str, continue_help: str) -> None:
    """The options ``experiments.train`` and ``experiments.sweep`` share: the budget and seed of every
    run (``what`` names it: "the run", "every variant"), ``--set``, ``--bank``, ``--runs-dir`` (laid out
    as ``runs_layout``), ``--time-limit`` and ``--continue`` (``continue_help``)."""
    from omnimimic_jax.motion.sources import REPO_ROOT

    parser.add_argument(
        "--iterations", type=int, help=f"total training iterations of {what} (default: the config's)"
    )
    parser.add_argument("--num-envs", type=int, help=f"parallel envs of {what} (default: the config's)")
    parser.add_argument("--seed", type=int, help=f"training seed of {what}")
    add_config_options(parser, what)
    parser.add_argument(
        "--runs-dir", type=Path, default=REPO_ROOT / "runs", help=f"runs directory; {runs_layout}"
    )
    parser.add_argument("--time-limit", type=float, help="seconds: checkpoint and stop before this")
    parser.add_argument("--continue", dest="continue_latest", action="store_true", help=continue_help)
