"""Where named experiments' runs stand, asked by the GPU job scripts of ``experiments/jobs``.

    python -m experiments.runs finished RUNS_DIR NAME [NAME ...]   exit 0 when every NAME's latest run
                                                                   has reached its config's iterations
    python -m experiments.runs latest RUNS_DIR NAME                print NAME's latest run directory

Both answer as :func:`omnimimic_jax.learn.checkpoint.finished` and ``latest_run`` do (the latest run has
the newest ``config.json``). The module imports no MJX, so a question costs about a second.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from experiments import cli
from omnimimic_jax.learn.checkpoint import finished, latest_run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    questions = parser.add_subparsers(dest="question", required=True)
    ask_finished = questions.add_parser("finished", help="exit 0 when every NAME's latest run has finished")
    ask_finished.add_argument("runs_dir", type=Path, help="runs directory (as experiments.train --runs-dir)")
    ask_finished.add_argument("names", nargs="+", help="experiment names")
    ask_latest = questions.add_parser("latest", help="print NAME's latest run directory")
    ask_latest.add_argument("runs_dir", type=Path, help="runs directory (as experiments.train --runs-dir)")
    ask_latest.add_argument("name", help="experiment name")
    args = parser.parse_args(argv)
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
