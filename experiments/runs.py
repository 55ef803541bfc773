"""Where named experiments' runs stand, asked by the GPU job scripts of ``experiments/jobs``.

    python -m experiments.runs finished RUNS_DIR NAME [NAME ...]   exit 0 when every NAME's latest run
                                                                   has reached its config's iterations
    python -m experiments.runs latest RUNS_DIR NAME                print NAME's latest run directory
    python -m experiments.runs finished-states DIR [--relative-to ROOT]
                                                                   print the portable state of every
                                                                   finished run in DIR (a sweep's),
                                                                   relative to ROOT (default DIR): the
                                                                   exact names a pack excludes (tar -X)

    python -m experiments.runs unpack-sweep DEST PART [PART ...]   unpack a sweep pack (sweep.sh's
                                                                   OUT/sweep_NAME.tgz.partNN) into DEST,
                                                                   flat and ready to commit
    python -m experiments.runs best SWEEP_DIR                      print the run directory of the sweep's
                                                                   variant with the lowest Grid-9^3

The first two answer as :func:`omnimimic_jax.experiment.progress.finished` and ``latest_run`` do (the latest
run has the newest ``config.json``). The third lists what a pack of a sweep may leave behind: a finished
run's policy export (which its portable state is written beside) is all that evaluation reads, and a
state is what makes a variant's pack 7 MB instead of 1. The fourth turns what a device call brought back
into a folder of the repository: the sweep's ``sweep.json`` / ``sweep.md`` and one directory per variant
(config, sessions, policy export, evaluation results, the metrics gzipped, and an unfinished variant's
portable state), without the evaluation's per-chunk rollouts; ``experiments.sweep --summarize DEST`` then
points the summary at its new place. The fifth picks, among the variants of a sweep directory that hold
a Grid-9^3 score (``evaluation/results.json``), the lowest: what a warm GPU machine evaluates next on the
fine grid (``experiments/jobs/sweep_fine.sh``) without a person choosing in between. The module imports no
MJX, so a question costs about a second.
"""

from __future__ import annotations

import argparse
import gzip
import io
import json
import shutil
import sys
import tarfile
import tempfile
from pathlib import Path, PurePosixPath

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


def best_variant(sweep_dir: Path) -> Path:
    """The run directory in ``sweep_dir`` whose ``evaluation/results.json`` holds the lowest Grid-9^3 mean
    (``grid9.mean``); ties go to the first in name order. Refuses a folder without evaluated variants."""
    scored = []
    for results in sorted(sweep_dir.glob("*/evaluation/results.json")):
        try:
            mean = json.loads(results.read_text())["grid9"]["mean"]
        except (json.JSONDecodeError, KeyError, TypeError):
            continue  # a variant not (yet) scored on Grid-9^3 is not a candidate
        scored.append((float(mean), results.parent.parent.name, results.parent.parent))
    if not scored:
        raise SystemExit(
            f"best: no variant in {sweep_dir} holds a Grid-9^3 score (*/evaluation/results.json, field "
            "grid9.mean); evaluate them first (experiments.sweep --continue --evaluate grid9)"
        )
    return min(scored)[2]


SKIPPED_IN_UNPACK = ("evaluation/chunks",)  # per-chunk grid rollouts: results.json holds their scores


def unpack_sweep(dest: Path, parts: list[Path]) -> Path:
    """Unpack the gzipped tar split into ``parts`` (in order) and write the one sweep it holds (the folder
    with ``sweep.json``) to ``dest``, flat: ``dest/sweep.json``, ``dest/VARIANT/...``, ``metrics.jsonl``
    gzipped. Refuses an existing ``dest``; written in a temporary folder beside it, then renamed."""
    if dest.exists():
        raise SystemExit(f"unpack-sweep: {dest} exists; give a new folder (nothing was written)")
    missing = [str(p) for p in parts if not p.is_file()]
    if missing:
        raise SystemExit(f"unpack-sweep: no such part(s): {', '.join(missing)}")
    data = b"".join(p.read_bytes() for p in parts)
    try:
        archive = tarfile.open(fileobj=io.BytesIO(data), mode="r:gz")
        members = archive.getmembers()
    except (tarfile.TarError, EOFError, OSError) as err:
        where = ", ".join(map(str, parts))
        raise SystemExit(f"unpack-sweep: {where}: not a gzipped tar in order ({err})") from err
    roots = sorted(str(PurePosixPath(m.name).parent) for m in members if m.name.endswith("/sweep.json"))
    if len(roots) != 1:
        raise SystemExit(
            f"unpack-sweep: {', '.join(map(str, parts))}: expected one sweep (a folder with sweep.json), "
            f"found {len(roots)}: {roots}"
        )
    root = PurePosixPath(roots[0])
    dest.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    try:
        for member in members:
            path = PurePosixPath(member.name)
            if not member.isfile() or root not in path.parents:
                continue
            inner = path.relative_to(root)
            if any(part in str(inner) for part in SKIPPED_IN_UNPACK):
                continue
            content = archive.extractfile(member).read()
            target = staging / inner
            if inner.name == "metrics.jsonl":
                target, content = target.with_name("metrics.jsonl.gz"), gzip.compress(content, mtime=0)
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(content)
        staging.rename(dest)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return dest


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
    ask_unpack = questions.add_parser("unpack-sweep", help="unpack a sweep pack into a new folder, flat")
    ask_unpack.add_argument("dest", type=Path, help="the new folder to write")
    ask_unpack.add_argument("parts", type=Path, nargs="+", help="OUT/sweep_NAME.tgz.part00 ..., in order")
    ask_best = questions.add_parser("best", help="print the variant with the lowest Grid-9^3")
    ask_best.add_argument("sweep_dir", type=Path, help="a sweep's directory (RUNS/sweeps/NAME/STAMP)")
    args = parser.parse_args(argv)
    if args.question == "best":
        print(best_variant(args.sweep_dir))
        return 0
    if args.question == "unpack-sweep":
        dest = unpack_sweep(args.dest, args.parts)
        variants = sorted(p.parent.name for p in dest.glob("*/config.json"))
        print(f"{dest}: {len(variants)} variant(s): {', '.join(variants)}")
        print(f"then: python -m experiments.sweep --summarize {dest}")
        return 0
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
