"""Train a named experiment.

    python -m experiments.train NAME [NAME ...] [--iterations N] [--num-envs N] [--seed S]
                                [--resume RUN_DIR] [--set key=value ...] [--bank DIR] [--runs-dir DIR]
                                [--continue] [--time-limit SECONDS]

A new run writes ``runs/NAME/<YYYY-mm-dd_HH-MM-SS>/``: ``config.json``, ``metrics.jsonl`` (one line per
iteration), TensorBoard events under ``tb/`` and Orbax checkpoints under ``checkpoints/`` (every
``checkpoint_every`` iterations, on SIGTERM/SIGINT, at ``--time-limit`` and at the end), the latest
checkpoint's actor as a self-describing export under ``policy/`` (see
:mod:`omnimimic_jax.policy.export_format`), and
``sessions.jsonl`` (commit, device and iterations of every invocation). ``--resume RUN_DIR`` restores
the latest checkpoint of that run (parameters, optimizer, normalizers, RNG, env states, schedule
counters) and continues it exactly; ``--iterations`` then sets the new total. ``--time-limit SECONDS``
stops (with a checkpoint) before the next iteration would end past the limit: a run longer than one
GPU command is chained as ``--time-limit 560`` then ``--resume RUN_DIR --time-limit 560`` ..., or with
one command line repeated: ``--continue`` resumes the run of NAME under ``--runs-dir`` trained last (and
starts one when there is none), refusing if the settings asked for differ from that run's. Before the
first iteration it prints where the job's first seconds went ("ready after ... s: run directories, env
and trainer, reset and restore"), which the time limit counts.

Each checkpoint also writes ``portable.npz``: the learner's state without the env states and the AMP
replay buffer (under 16 MB), for runs longer than one machine's lease. Copy ``config.json``,
``metrics.jsonl``, ``sessions.jsonl`` and ``portable.npz`` to the next machine and ``--resume`` the
directory: with no Orbax checkpoint there the run continues from the portable state, with fresh env
states (so not bit for bit).

Several NAMEs that differ only in their clips or label banks or in numeric settings (``tracking_trot
tracking_pace tracking_canter tracking_pronk``; ``data_r1 data_r2 ablation_c``; ``ablation_a ablation_b``)
train together as one vmapped program on one device
(:class:`~omnimimic_jax.learn.stacked.StackedTrainer`), each in its own run directory as above; they
advance in lockstep, so ``--continue`` chains them as one.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from experiments import cli, configs
from omnimimic_jax.experiment.progress import trained_iteration
from omnimimic_jax.experiment.run import (
    KEEPING_ONLY,
    RESUME_MAY_CHANGE,
    check_continued_config,
    new_run_dir,
    train_together,
)
from omnimimic_jax.learn.checkpoint import PORTABLE_FILE, latest_run, saved_iteration


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "names",
        nargs="+",
        metavar="NAME",
        help=f"experiment: {', '.join(sorted(configs.EXPERIMENTS))}; several NAMEs that differ only in "
        "their clips or label banks or in numeric settings (tracking_trot tracking_pace ...; data_r1 data_r2 "
        "ablation_c; ablation_a ablation_b) train together as one program on one device",
    )
    parser.add_argument("--resume", type=Path, help="run directory to continue (one NAME)")
    cli.add_run_options(
        parser,
        "the run",
        "a run goes to RUNS_DIR/NAME/<stamp>/",
        "continue the run of NAME under --runs-dir trained last, else start one: the same command line "
        "then chains a run over several time-limited jobs",
    )
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> dict:
    """The command line (see the module docstring). Returns the last metrics of the run; with several
    NAMEs, a dict of them by name."""
    args = _parse_args(argv)
    if args.continue_latest and args.resume is not None:
        raise SystemExit("--continue picks the run itself: give it or --resume RUN_DIR, not both")
    if len(args.names) > 1 and args.resume is not None:
        raise SystemExit("--resume continues one run: with several NAMEs use --continue")
    if len(set(args.names)) < len(args.names):
        raise SystemExit(f"a NAME is given twice: {' '.join(args.names)}")
    plans = [_plan(name, args) for name in args.names]
    results = {p.cfg.name: p.finished for p in plans if p.finished is not None}
    todo = [p for p in plans if p.finished is None]
    if todo:
        trained = train_together(
            [p.cfg for p in todo], [p.run_dir for p in todo], [p.resume for p in todo], args.time_limit
        )
        results |= {p.cfg.name: metrics for p, metrics in zip(todo, trained, strict=True)}
    return results[args.names[0]] if len(args.names) == 1 else results


@dataclasses.dataclass(frozen=True)
class _Plan:
    cfg: configs.ExperimentConfig
    run_dir: Path
    resume: bool
    finished: dict | None  # the last metrics of a run that has already ended (nothing to train)


def _plan(name: str, args: argparse.Namespace) -> _Plan:
    """What the command line asks of experiment ``name``: a new run, or the continuation of one."""
    updates = {
        "iterations": args.iterations,
        "num_envs": args.num_envs,
        "seed": args.seed,
        "bank_dir": args.bank,
    }
    resume_dir = latest_run(args.runs_dir / name) if args.continue_latest else args.resume
    requested = None
    if resume_dir is None or args.continue_latest:
        requested = configs.requested(name, args.set, **updates)
    if resume_dir is None:
        return _Plan(requested, new_run_dir(args.runs_dir / name), resume=False, finished=None)
    done = trained_iteration(resume_dir)
    # A finished sweep variant comes back with its export but without its state (sweep.sh): enough to
    # know it has ended, not to train it further.
    state_left_behind = done is not None and saved_iteration(resume_dir) is None
    if done is None:
        if not args.continue_latest:
            raise SystemExit(f"--resume {resume_dir}: no checkpoint or {PORTABLE_FILE} there to resume from")
        # Started once but never checkpointed (it failed or was stopped first): it holds nothing to
        # continue, so --continue starts a new run beside it and leaves its files as they are.
        print(f"{resume_dir} has no checkpoint to continue from: starting a new run", flush=True)
        return _Plan(requested, new_run_dir(args.runs_dir / name), resume=False, finished=None)
    saved = json.loads((resume_dir / "config.json").read_text())
    cfg = configs.from_dict(saved)
    if cfg.name != name:
        raise SystemExit(f"{resume_dir} is a run of '{cfg.name}', not '{name}'")
    if requested is not None:
        check_continued_config(resume_dir, saved, requested)
    elif args.set or args.num_envs or args.seed is not None:
        raise SystemExit("--resume continues a run as it was: only --iterations (and --bank) may change")
    changes = {k: updates[k] for k in RESUME_MAY_CHANGE if updates.get(k) is not None}
    if requested is not None:  # --continue: what the run keeps may change with it (policy_history_every)
        changes |= {k: getattr(requested, k) for k in KEEPING_ONLY}
    cfg = dataclasses.replace(cfg, **changes)
    if done >= cfg.iterations:
        # A run that has ended (a job's --continue line repeated): nothing to build or compile.
        print(f"{resume_dir} has finished: iteration {done} of {cfg.iterations} (--iterations to go on)")
        metrics = resume_dir / "metrics.jsonl"
        lines = metrics.read_text().splitlines() if metrics.is_file() else []
        return _Plan(cfg, resume_dir, True, json.loads(lines[-1]) if lines else {"iteration": float(done)})
    if state_left_behind:
        raise SystemExit(
            f"{resume_dir}: its policy export is at iteration {done} of {cfg.iterations}, but neither "
            f"checkpoints/ nor {PORTABLE_FILE} is there to continue from (a finished sweep variant is "
            f"packed without its state): copy its {PORTABLE_FILE} from the machine that trained it"
        )
    return _Plan(cfg, resume_dir, resume=True, finished=None)


if __name__ == "__main__":
    cli.run(main)
