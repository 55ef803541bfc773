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
    python -m experiments.runs collect RUN DEST [--log LOG]        copy a finished run into DEST, ready
                                                                   to commit and evaluate

The first two answer as :func:`omnimimic_jax.experiment.progress.finished` and ``latest_run`` do (the latest
run has the newest ``config.json``). The third lists what a pack of a sweep may leave behind: a finished
run's policy export (which its portable state is written beside) is all that evaluation reads, and a
state is what makes a variant's pack 7 MB instead of 1. The fourth turns what a device call brought back
into a folder of the repository: the sweep's ``sweep.json`` / ``sweep.md`` and one directory per variant
(config, sessions, policy export, evaluation results, the metrics gzipped, and an unfinished variant's
portable state), without the evaluation's per-chunk rollouts; ``experiments.sweep --summarize DEST`` then
points the summary at its new place. The fifth picks, among the variants of a sweep directory that hold
a Grid-9^3 score (``evaluation/results.json``), the lowest: what a warm GPU machine evaluates next on the
fine grid (``experiments/jobs/sweep_fine.sh``) without a person choosing in between. The sixth does for one
finished run of ``gpu_queue.sh`` what the fourth does for a sweep: ``config.json``, ``sessions.jsonl``, the
policy export and ``metrics.jsonl`` gzipped, and with ``--log`` the job's log (``RUNS/logs/GROUP.log``)
gzipped as ``train.log.gz`` without the progress lines of the other runs trained in the same program (a
stacked ``A+B`` group logs every run's line each iteration). The module imports no MJX, so a question
costs about a second.
"""

from __future__ import annotations

import argparse
import gzip
import io
import json
import sys
import tarfile
from pathlib import Path, PurePosixPath

from experiments import cli
from omnimimic_jax.core.atomic import write_folder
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
    files = {}
    for member in members:
        path = PurePosixPath(member.name)
        if not member.isfile() or root not in path.parents:
            continue
        inner = path.relative_to(root)
        if any(part in str(inner) for part in SKIPPED_IN_UNPACK):
            continue
        content = archive.extractfile(member).read()
        if inner.name == "metrics.jsonl":
            inner, content = inner.with_name("metrics.jsonl.gz"), gzip.compress(content, mtime=0)
        files[str(inner)] = content
    return write_folder(dest, files)


COLLECTED = ("config.json", "sessions.jsonl", "policy/policy.npz", "policy/policy.json")


def own_log_lines(log_text: str, name: str) -> str:
    """``log_text`` without the progress lines (``OTHER it  N/M | ...``) of runs other than ``name``."""
    kept = []
    for line in log_text.splitlines(keepends=True):
        head, sep, _ = line.partition(" it ")
        if sep and head and " " not in head and head != name:
            continue
        kept.append(line)
    return "".join(kept)


def collect_run(run: Path, dest: Path, log: Path | None = None) -> Path:
    """Copy the finished run directory ``run`` into the new folder ``dest``: :data:`COLLECTED`, the
    metrics as ``metrics.jsonl.gz`` and, with ``log``, :func:`own_log_lines` of it as ``train.log.gz``
    (the run's name is its ``config.json``'s ``name``). Refuses an unfinished run (its export short of the
    config's iterations), a missing file and an existing ``dest``; written in a temporary folder beside
    ``dest``, then renamed, so a failure leaves nothing behind."""
    if dest.exists():
        raise SystemExit(f"collect: {dest} exists; give a new folder (nothing was written)")
    missing = [name for name in (*COLLECTED, "metrics.jsonl") if not (run / name).is_file()]
    if log is not None and not log.is_file():
        missing.append(str(log))
    if missing:
        raise SystemExit(f"collect: {run}: missing {', '.join(missing)} (is it a run directory?)")
    config = json.loads((run / "config.json").read_text())
    done, target = exported_iteration(run) or 0, target_iterations(run)
    if done < target:
        raise SystemExit(
            f"collect: {run}: its export is at iteration {done} of the {target} in config.json's "
            "'iterations'; continue the run first (nothing was written)"
        )
    files: dict[str, Path | bytes] = {name: run / name for name in COLLECTED}
    files["metrics.jsonl.gz"] = gzip.compress((run / "metrics.jsonl").read_bytes(), mtime=0)
    if log is not None:
        text = own_log_lines(log.read_text(errors="replace"), config["name"])
        files["train.log.gz"] = gzip.compress(text.encode(), mtime=0)
    return write_folder(dest, files)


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
    ask_collect = questions.add_parser("collect", help="copy a finished run into a new folder")
    ask_collect.add_argument("run", type=Path, help="the run directory (RUNS/NAME/STAMP)")
    ask_collect.add_argument("dest", type=Path, help="the new folder to write, e.g. artifacts/NAME")
    ask_collect.add_argument("--log", type=Path, help="RUNS/logs/GROUP.log, kept as train.log.gz")
    args = parser.parse_args(argv)
    if args.question == "collect":
        dest = collect_run(args.run, args.dest, args.log)
        written = sorted(str(p.relative_to(dest)) for p in dest.rglob("*") if p.is_file())
        print(f"{dest}: {', '.join(written)}")
        evaluate = f"python -m experiments.evaluate {dest}/policy --out {dest}/evaluation"
        print(f"then: {evaluate} --protocols reference, and {evaluate} --protocols grid9 --chunk 729")
        return 0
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
