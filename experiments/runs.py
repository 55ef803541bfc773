"""Where named experiments' runs stand, asked by the GPU job scripts of ``experiments/jobs``.

    python -m experiments.runs finished RUNS_DIR NAME [NAME ...]   exit 0 when every NAME's latest run
                                                                   has reached its config's iterations
    python -m experiments.runs latest RUNS_DIR NAME                print NAME's latest run directory
    python -m experiments.runs finished-states DIR [--relative-to ROOT]
                                                                   print the portable state of every
                                                                   finished run in DIR (a sweep's),
                                                                   relative to ROOT (default DIR): the
                                                                   exact names a pack excludes (tar -X)

The first two answer as :func:`omnimimic_jax.experiment.progress.finished` and ``latest_run`` do (the latest
run has the newest ``config.json``). The third lists what a pack of a sweep may leave behind: a finished
run's policy export (which its portable state is written beside) is all that evaluation reads, and a
state is what makes a variant's pack 7 MB instead of 1. The module imports no MJX, so a question costs
about a second.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from experiments import cli
from omnimimic_jax.experiment.progress import finished, target_iterations
from omnimimic_jax.learn.checkpoint import PORTABLE_FILE, latest_run
from omnimimic_jax.policy.export_format import exported_iteration


def finished_states(directory: Path) -> list[Path]:
    """The ``portable.npz`` of every run directly in ``directory`` whose policy export has reached the
    iterations of its ``config.json``, in name order."""
    out = []
    for config in sorted(directory.glob("*/config.json")):
        run = config.parent
        if (run / PORTABLE_FILE).is_file() and (exported_iteration(run) or 0) >= target_iterations(run):
            out.append(run / PORTABLE_FILE)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    questions = parser.add_subparsers(dest="question", required=True)
    ask_finished = questions.add_parser("finished", help="exit 0 when every NAME's latest run has finished")
    ask_finished.add_argument("runs_dir", type=Path, help="runs directory (as experiments.train --runs-dir)")
    ask_finished.add_argument("names", nargs="+", help="experiment names")
    ask_latest = questions.add_parser("latest", help="print NAME's latest run directory")
    ask_latest.add_argument("runs_dir", type=Path, help="runs directory (as experiments.train --runs-dir)")
    ask_latest.add_argument("name", help="experiment name")
    ask_states = questions.add_parser("finished-states", help="print the portable state of each finished run")
    ask_states.add_argument("directory", type=Path, help="a folder of run directories (a sweep's)")
    ask_states.add_argument("--relative-to", type=Path, help="paths relative to this folder (default DIR)")
    args = parser.parse_args(argv)
    if args.question == "finished-states":
        for path in finished_states(args.directory):
            print(path.relative_to(args.relative_to or args.directory))
        return 0
    if args.question == "finished":
        return 0 if finished(args.runs_dir, *args.names) else 1
    run = latest_run(args.runs_dir / args.name)
    if run is None:
        print(f"{args.runs_dir / args.name}: no run (no */config.json)", file=sys.stderr)
        return 1
    print(run)
    return 0


if __name__ == "__main__":
    cli.run(main)
