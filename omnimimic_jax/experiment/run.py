"""Assembling and running experiments: the env and trainer of an :class:`ExperimentConfig`, its policy
export, and the run loop every entry point shares (``experiments.train``, ``experiments.sweep``, the
benchmarks and the job scripts).

A run directory holds ``config.json`` (written once the run can start), ``metrics.jsonl`` (one line per
iteration), TensorBoard events under ``tb/``, Orbax checkpoints under ``checkpoints/``, the latest
checkpoint's actor as an export under ``policy/`` (and, with ``policy_history_every``, the actor every N
iterations under ``policy_history/iteration_NNNNN/``), ``portable.npz`` (the learner's state without env
states, to continue on another machine) and ``sessions.jsonl`` (commit, device and iterations of every
invocation). :func:`train_together` trains one or several such runs as one program: runs that differ
only in numeric settings or tables are vmapped (:class:`~omnimimic_jax.learn.stacked.StackedTrainer`),
advance in lockstep and stop with a checkpoint before a time limit or on SIGTERM / SIGINT.
"""

from __future__ import annotations

import dataclasses
import datetime
import gzip
import json
import signal
import time
from pathlib import Path

import jax
import numpy as np

from omnimimic_jax.core import provenance, robot
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.core.errors import InputError
from omnimimic_jax.env.go2 import Go2Env
from omnimimic_jax.env.reference import build_reference_tables, stride_periods
from omnimimic_jax.experiment.config import (
    HISTORY_DIR,
    ExperimentConfig,
    check_settings,
    config_differences,
    from_dict,
    to_dict,
)
from omnimimic_jax.labels import io as label_io
from omnimimic_jax.learn import gait_metrics
from omnimimic_jax.learn.checkpoint import (
    PORTABLE_FILE,
    RunCheckpoints,
    learner_is_finite,
    read_portable,
    write_portable,
)
from omnimimic_jax.learn.stacked import StackedTrainer
from omnimimic_jax.learn.trainer import Trainer
from omnimimic_jax.motion.sources import REPO_ROOT, load_motion_set
from omnimimic_jax.policy import export_format


class RunError(InputError):
    """Runs that cannot be trained as asked (other settings, iterations or labels would do)."""


TERM_ABBREVIATIONS = {
    "joint_imitation": "q",
    "feet_imitation": "feet",
    "orientation_imitation": "ori",
    "physics": "phy",
    "lin_vel_tracking": "v",
    "ang_vel_tracking": "w",
    "height": "h",
    "ang_vel_xy": "wxy",
    "torques": "tau",
    "joint_acceleration": "qdd",
    "action_rate": "da",
    "feet_slip": "slip",
    "impact_reduction": "imp",
}


_TRAINERS: dict[str, Trainer] = {}


def build_trainer(cfg: ExperimentConfig) -> Trainer:
    """The trainer for ``cfg``; one per distinct env/learner/batch setting per process, so a resumed run
    in the same process reuses the compiled iteration."""
    key = json.dumps([to_dict(cfg.env), to_dict(cfg.learner), cfg.num_envs, cfg.bank_dir, cfg.motion_set])
    if key not in _TRAINERS:
        _TRAINERS[key] = _new_trainer(cfg)
    return _TRAINERS[key]


_STACKS: dict[tuple[int, ...], StackedTrainer] = {}


def stacked_trainer(trainers: list[Trainer]) -> StackedTrainer:
    """One program of ``trainers`` (cached like :func:`build_trainer`'s, so a continued sweep or stack in the
    same process reuses its compiled iteration)."""
    key = tuple(id(t) for t in trainers)
    if key not in _STACKS:
        _STACKS[key] = StackedTrainer(trainers)
    return _STACKS[key]


def build_env(cfg: ExperimentConfig, env_config=None) -> Go2Env:
    """The experiment's environment on its label bank; ``env_config`` replaces ``cfg.env`` (e.g. its
    :func:`~omnimimic_jax.env.config.evaluation_config`)."""
    bank_dir = Path(cfg.bank_dir)
    if not bank_dir.is_absolute():
        bank_dir = REPO_ROOT / bank_dir
    env_config = env_config or cfg.env
    fingerprint = load_motion_set(cfg.motion_set).fingerprint()
    bank = label_io.load_device_bank(env_config.gaits, bank_dir, robot.model_hash(), fingerprint)
    if bank.variant != cfg.label_variant:
        # Training needs the config's variant; experiments.evaluate always the completed (common) labels.
        raise label_io.LabelBankError(
            f"{bank_dir}: holds label variant {bank.variant}, but experiment '{cfg.name}' needs "
            f"{cfg.label_variant} labels here (training reads its config's variant, experiments.evaluate "
            f"the common {label_io.COMPLETED_VARIANT} labels); name a bank of {cfg.label_variant} labels "
            f"(train: --set bank_dir=DIR, evaluate: --bank DIR) or build one: python -m "
            f"experiments.make_labels --variant {cfg.label_variant} --out DIR"
        )
    tables = build_reference_tables(
        bank,
        phase_bins=env_config.episode.phase_bins,
        touchdown_frames=env_config.guidance.touchdown_frames,
        change_gait=env_config.physics_reward.change_gait,
    )
    return Go2Env(env_config, tables)


def _new_trainer(cfg: ExperimentConfig) -> Trainer:
    return Trainer(build_env(cfg), cfg.learner, cfg.num_envs)


# TensorBoard groups (metrics.jsonl keeps the flat names): the per-term rewards are already style/...,
# task/..., amp/... and by_gait/... (learn/gait_metrics.py); the rest by what they measure.
TENSORBOARD_GROUPS = {
    "style": ("style_reward",),
    "task": ("task_reward", "lin_vel_error", "yaw_rate_error"),
    "episodes": ("episode_ends", "terminations", "nonfinite"),
    "ppo": ("surrogate", "value_loss", "entropy", "mirror_loss", "kl", "learning_rate", "action_std"),
    "schedules": ("curriculum_p", "d_t", "alpha", "rho", "gate"),
    "throughput": ("env_steps", "env_steps_per_s", "iteration_s"),
}
_TAGS = {name: f"{group}/{name}" for group, names in TENSORBOARD_GROUPS.items() for name in names}


def tensorboard_tag(key: str) -> str:
    """The TensorBoard tag of a ``metrics.jsonl`` key: ``kl`` -> ``ppo/kl``, ``d_t`` -> ``schedules/d_t``;
    grouped keys (``style/joint_imitation``) and unknown ones stay as they are."""
    return _TAGS.get(key, key)


def flatten_metrics(metrics, prefix: str = "") -> dict[str, float]:
    out = {}
    for f in dataclasses.fields(metrics):
        value = getattr(metrics, f.name)
        if value is None:  # a part this experiment does not have (e.g. AMP's metrics)
            continue
        if dataclasses.is_dataclass(value):
            out.update(flatten_metrics(value, f"{prefix}{f.name}/"))
        else:
            out[prefix + f.name] = float(np.asarray(value))
    return out


def progress_line(m: dict, total: int, steps_per_s: float, eta_s: float) -> str:
    style = " ".join(
        f"{TERM_ABBREVIATIONS[k.split('/')[1]]} {v:.4f}" for k, v in m.items() if k.startswith("style/")
    )
    task = " ".join(
        f"{TERM_ABBREVIATIONS[k.split('/')[1]]} {v:+.4f}" for k, v in m.items() if k.startswith("task/")
    )
    if "amp/d_reference" in m:
        # AMP rewards the style group with the discriminator; the env's imitation terms are only logged.
        style = f"r^S from D; imitation terms logged, not rewarded: {style}"
    return (
        f"it {int(m['iteration']):5d}/{total} | {steps_per_s:10,.0f} steps/s | "
        f"style {m['style_reward']:.4f} [{style}] | task {m['task_reward']:+.4f} [{task}] | "
        f"|v err| {m['lin_vel_error']:.3f} |w err| {m['yaw_rate_error']:.3f} | "
        f"p {m['curriculum_p']:.3f} d_t {m['d_t']:.3f} alpha {m['alpha']:.3f} rho {m['rho']:.3f} | "
        f"kl {m['kl']:.4f} lr {m['learning_rate']:.1e} std {m['action_std']:.3f} | "
        f"ends {int(m['episode_ends'])} nonfinite {int(m['nonfinite'])} | "
        + (
            f"D ref {m['amp/d_reference']:+.2f} pol {m['amp/d_policy']:+.2f} r^S {m['amp/style_score']:.3f} |"
            " "
            if "amp/d_reference" in m
            else ""
        )
        + f"ETA {datetime.timedelta(seconds=int(eta_s))}"
    )


class _StopOnSignal:
    """SIGTERM / SIGINT set ``stop``: the loop saves a checkpoint and ends after the iteration."""

    def __init__(self):
        self.stop = False
        self._previous = {}

    def __enter__(self):
        for sig in (signal.SIGTERM, signal.SIGINT):
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)

    def _handle(self, signum, frame):
        del frame
        print(f"signal {signum}: saving a checkpoint and stopping after this iteration", flush=True)
        self.stop = True


def export_policy(state, cfg: ExperimentConfig, out_dir: Path, commit: str | None = None) -> Path:
    """Write the actor of ``state`` (with its observation normalizer) as an export into ``out_dir``;
    ``commit`` is the code that trained it (default: the working tree's now)."""
    params, stats = jax.device_get((state.params, state.actor_stats))
    periods = None
    if cfg.env.actor_clip_clock:  # the deployed clock's rate, from the run's own reference tables
        env = build_trainer(cfg).env  # the training's own (cached), or built once for an export
        periods = stride_periods(env.tables, cfg.env.control_dt)
    description = export_format.policy_description(to_dict(cfg), int(state.iteration), commit, periods)
    return export_format.write_export(
        out_dir, params.actor, stats.mean, stats.var, params.log_std, description
    )


def session_commit(run_dir: Path, iteration: int) -> str | None:
    """The commit of the training session that reached ``iteration`` in ``run_dir``: the last session in
    ``sessions.jsonl`` that started before it (None for a run without a session log)."""
    log = Path(run_dir) / "sessions.jsonl"
    if not log.is_file():
        return None
    sessions = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    before = [s for s in sessions if s["start_iteration"] < iteration]
    return before[-1]["commit"] if before else None


class _Run:
    """One run directory's files (see the module docstring): config, checkpoints, policy export, portable
    state and the session, metrics and TensorBoard logs."""

    def __init__(self, cfg: ExperimentConfig, run_dir: Path):
        run_dir.mkdir(parents=True, exist_ok=True)
        self.cfg = cfg
        self.dir = run_dir
        self.config_dict = to_dict(cfg)
        self.checkpoints = RunCheckpoints(run_dir / "checkpoints", cfg.keep_checkpoints, cfg.checkpoint_every)
        self.portable = run_dir / PORTABLE_FILE
        self.session: dict = {}
        self._log = None
        self._writer = None

    def restore(self, trainer: Trainer, fresh):
        """``fresh`` (a new state) continued from the latest checkpoint, else (a run carried from another
        machine) from the portable state."""
        if not self.checkpoints.manager.all_steps() and self.portable.is_file():
            state = trainer.shard(read_portable(self.portable, fresh))
            print(
                f"resumed {self.dir} at iteration {int(state.iteration)} from {PORTABLE_FILE}: parameters, "
                "optimizer, normalizers and schedules continue; env states (and an AMP replay buffer) start "
                "fresh, so this continues the run but not bit for bit",
                flush=True,
            )
            return state
        state, _, _ = self.checkpoints.restore_readable(fresh)
        print(f"resumed {self.dir} at iteration {int(state.iteration)}", flush=True)
        return state

    def open(self, device: str, start: int) -> None:
        """The run can start: write its ``config.json`` (so a run that failed before this point is never
        taken for one to continue), log this invocation in ``sessions.jsonl`` and open the metrics and
        TensorBoard logs."""
        from tensorboardX import SummaryWriter

        write_atomic(
            self.dir / "config.json", lambda fh: fh.write(json.dumps(self.config_dict, indent=1).encode())
        )
        self.session = {
            "commit": provenance.commit(),
            "device": device,
            "start_iteration": start,
            "target_iterations": self.cfg.iterations,
            "started": datetime.datetime.now().isoformat(timespec="seconds"),
        }
        with open(self.dir / "sessions.jsonl", "a") as fh:
            fh.write(json.dumps(self.session) + "\n")
        self._writer = SummaryWriter(str(self.dir / "tb"))
        self._log = open(self.dir / "metrics.jsonl", "a")  # closed by close()

    def record(self, iteration: int, row: dict[str, float]) -> None:
        self._log.write(json.dumps(row) + "\n")
        self._log.flush()
        for key, value in row.items():
            self._writer.add_scalar(tensorboard_tag(key), value, iteration)

    def save(self, iteration: int, state, force: bool) -> None:
        """A checkpoint at ``iteration`` (on the interval, or with ``force``), then the policy export (with
        the session's commit: the tree may be committed to while a long run trains) and the portable
        state."""
        if self.checkpoints.save(iteration, state, self.config_dict, force=force):
            self.checkpoints.wait()
            export_policy(state, self.cfg, self.dir / "policy", self.session["commit"])
            write_portable(self.portable, state)

    def history_due(self, iteration: int) -> bool:
        every = self.cfg.policy_history_every
        return every > 0 and iteration % every == 0

    def keep_history(self, iteration: int, state) -> None:
        """A copy of the policy export at ``iteration`` under ``policy_history/`` (the run's own export,
        ``policy/``, holds the latest checkpoint's)."""
        where = self.dir / HISTORY_DIR / f"iteration_{iteration:05d}"
        export_policy(state, self.cfg, where, self.session["commit"])

    def close(self) -> None:
        self.checkpoints.close()  # a save still in flight completes
        if self._writer is not None:
            self._writer.close()
            self._log.close()


def train(
    cfg: ExperimentConfig, run_dir: Path, resume: bool = False, time_limit: float | None = None
) -> dict[str, float]:
    """Run (or continue) ``cfg`` in ``run_dir``; returns the last iteration's metrics. With
    ``time_limit`` (s, counted from the call), stop with a checkpoint before the next iteration would end
    past it."""
    (last,) = train_together([cfg], [run_dir], [resume], time_limit)
    return last


def train_together(
    cfgs: list[ExperimentConfig],
    run_dirs: list[Path],
    resume: list[bool],
    time_limit: float | None = None,
) -> list[dict[str, float]]:
    """:func:`train` for several experiments that differ only in their clips, label banks or numeric
    settings (the ``tracking_<gait>`` runs; ``data_r1``, ``data_r2`` and ``ablation_c``), as one vmapped
    program on one device
    (:class:`~omnimimic_jax.learn.stacked.StackedTrainer`): each keeps its own run directory and follows
    the run it would make alone. They advance in lockstep, so a continued set must stand at one
    iteration. Returns each run's last metrics."""
    started = time.perf_counter()
    for cfg, run_dir in zip(cfgs, run_dirs, strict=True):
        check_settings(cfg, f"the settings of {run_dir}")
    runs = [_Run(cfg, run_dir) for cfg, run_dir in zip(cfgs, run_dirs, strict=True)]
    try:
        return _train_runs(runs, resume, started, time_limit)
    finally:
        for run in runs:
            run.close()


def _train_runs(runs: list[_Run], resume: list[bool], started: float, time_limit: float | None):
    """The body of :func:`train_together`, which closes the runs' files however this ends."""
    runs_opened = time.perf_counter()
    cfgs = [run.cfg for run in runs]
    trainers = [build_trainer(cfg) for cfg in cfgs]
    built = time.perf_counter()
    states = []
    for run, trainer, again in zip(runs, trainers, resume, strict=True):
        fresh = trainer.init(jax.random.PRNGKey(run.cfg.seed))
        states.append(run.restore(trainer, fresh) if again else fresh)
    jax.block_until_ready(states)
    ready = time.perf_counter()
    start = _lockstep_start(runs, states)
    total = cfgs[0].iterations
    program, state, split = _one_program(trainers, states, cfgs)
    del states  # the stacked state holds its own copy
    count, kind = len(program.devices), jax.devices()[0].device_kind
    device = f"{count} x {kind}"
    print(
        f"{', '.join(c.name for c in cfgs)}: {cfgs[0].num_envs} envs{' each' if len(runs) > 1 else ''} on "
        f"{count} {kind} device(s), iterations {start} -> {total}, "
        f"run dir{'s' if len(runs) > 1 else ''} {', '.join(str(r.dir) for r in runs)}",
        flush=True,
    )
    # Where a time-limited job's first seconds go (the time limit counts them).
    print(
        f"ready after {ready - started:.1f} s: run directories {runs_opened - started:.1f} s, "
        f"env and trainer {built - runs_opened:.1f} s, reset{' and restore' if any(resume) else ''} "
        f"{ready - built:.1f} s",
        flush=True,
    )
    # Each run's lines are tagged with its experiment, or its directory where names repeat (a sweep).
    tags = [r.cfg.name for r in runs]
    tags = tags if len(set(tags)) == len(tags) else [r.dir.name for r in runs]
    last: list[dict[str, float]] = [{} for _ in runs]
    times = []
    with _StopOnSignal() as stop:
        for run in runs:
            run.open(device, start)
        for it in range(start, total):
            t0 = time.perf_counter()
            state, metrics = program.train_iteration(state)
            last = [
                gait_metrics.keep_gaits(flatten_metrics(m), r.cfg.env.gaits)
                for m, r in zip(split(jax.device_get(metrics)), runs, strict=True)
            ]
            elapsed = time.perf_counter() - t0
            times.append(elapsed)
            steady = np.mean(times[1:]) if len(times) > 1 else elapsed
            for run, tag, row in zip(runs, tags, last, strict=True):
                row["iteration_s"] = elapsed
                row["env_steps_per_s"] = row["env_steps"] / elapsed  # this run's own steps
                line = progress_line(row, total, row["env_steps_per_s"], steady * (total - it - 1))
                print(line if len(runs) == 1 else f"{tag} {line}", flush=True)
                run.record(it + 1, row)
            if not learner_is_finite(state):
                # Stop at once: iterating on NaN parameters only wastes the machine, and nothing is saved.
                raise _diverged(
                    it + 1, [r for r, s in zip(runs, split(state), strict=True) if not learner_is_finite(s)]
                )
            finished = it + 1 == total
            out_of_time = time_limit is not None and (
                time.perf_counter() - started + 1.5 * max(times[-3:]) > time_limit
            )
            if out_of_time and not finished:
                print(f"time limit {time_limit:.0f} s: checkpoint at {it + 1}, stopping", flush=True)
            force = finished or stop.stop or out_of_time
            if force or any(run.checkpoints.due(it + 1) for run in runs):
                for run, single in zip(runs, split(state), strict=True):
                    run.save(it + 1, single, force)
            if any(run.history_due(it + 1) for run in runs):
                for run, single in zip(runs, split(state), strict=True):
                    if run.history_due(it + 1):
                        run.keep_history(it + 1, single)
            if stop.stop or out_of_time:
                break
    return last


def _one_program(trainers: list, states: list, cfgs: list):
    """``(program, state, split)``: the one trainer and its state, or the runs stacked as one program
    (``split`` turns the program's state or metrics back into one per run)."""
    if len(trainers) == 1:
        return trainers[0], states[0], lambda tree: [tree]
    try:
        program = stacked_trainer(trainers)
    except ValueError as err:
        raise RunError(f"{', '.join(c.name for c in cfgs)}: cannot train together: {err}") from None
    return program, program.stack(states), program.unstack


def _diverged(iteration: int, bad: list[_Run]) -> RunError:
    """The error of runs whose learner stopped being finite at ``iteration``."""
    return RunError(
        f"iteration {iteration}: the learner's parameters, optimizer state or normalizers are "
        f"not finite (the run diverged): {', '.join(str(r.dir) for r in bad)}. Nothing was "
        "saved; the latest checkpoint is step "
        f"{bad[0].checkpoints.latest_step()} in {bad[0].dir / 'checkpoints'}. Start again "
        "with other settings (e.g. --set learner.ppo.learning_rate=...), since a resume "
        "repeats the run."
    )


def _lockstep_start(runs: list[_Run], states) -> int:
    """The iteration every run continues from; runs trained together must agree on it and on the total."""
    starts = {str(run.dir): int(state.iteration) for run, state in zip(runs, states, strict=True)}
    totals = {str(run.dir): run.cfg.iterations for run in runs}
    if len(set(starts.values())) > 1 or len(set(totals.values())) > 1:
        shown = ", ".join(f"{d} (at {starts[d]} of {totals[d]})" for d in starts)
        raise RunError(
            f"runs trained together advance in lockstep, but these stand at different iterations or "
            f"targets: {shown}. Continue them one at a time (one NAME per command)."
        )
    return next(iter(starts.values()))


def new_run_dir(experiment_dir: Path) -> Path:
    """A fresh ``<YYYY-mm-dd_HH-MM-SS>`` run directory name under ``experiment_dir`` (suffixed if taken)."""
    stamp = datetime.datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    path, n = experiment_dir / stamp, 1
    while path.exists():
        path, n = experiment_dir / f"{stamp}_{n}", n + 1
    return path


# Fields that change what a run keeps, not what it trains (a sweep asked with another value is the same
# sweep), and the fields a resumed or continued run may change: those, the total iterations and where the
# bank is read from. A checkpoint costs a K = 2 sweep about 4.5 s on an H100 (both variants' Orbax state,
# export and portable state; inferred: the pair's first call spent 54 s outside its iterations over 12
# saves), so a time-limited call may ask fewer of them.
KEEPING_ONLY = ("policy_history_every", "checkpoint_every", "keep_checkpoints")
RESUME_MAY_CHANGE = ("iterations", "bank_dir", *KEEPING_ONLY)
# Settings that change what a run keeps or where its bank is read from, not what it trains: two runs that
# differ only in these trained the same experiment (experiments.ship and experiments.compare ask so).
NOT_TRAINED = (*KEEPING_ONLY, "bank_dir")


def check_continued_config(run_dir: Path, saved: dict, requested: ExperimentConfig) -> None:
    """``--continue`` with settings that differ from the run's own (``saved``, its ``config.json``) would
    silently train something else: refuse, naming the fields."""
    # The saved config as loaded (fields added since it was written take their defaults).
    differences = config_differences(from_dict(saved), requested)
    differ = sorted((d for d in differences if d[0] not in RESUME_MAY_CHANGE), key=lambda d: d[0])
    if differ:
        shown = ", ".join(f"{k} (run: {run!r}, asked: {asked!r})" for k, run, asked in differ)
        raise RunError(
            f"--continue: {run_dir / 'config.json'} differs from the settings asked for in {shown}. "
            "Drop --continue to start a new run, or ask for the run's settings."
        )


# --- a run directory's metrics -------------------------------------------------------------------


def read_metrics(run_dir: Path) -> list[dict]:
    """Per-iteration metrics, one row per iteration (a resumed run's rows replace the rows of the
    iterations it repeated)."""
    path = run_dir / "metrics.jsonl"
    opener = open
    if not path.is_file():
        path, opener = run_dir / "metrics.jsonl.gz", gzip.open
    if not path.is_file():
        raise RunError(f"{run_dir}: no metrics.jsonl(.gz); is it a run directory of experiments.train?")
    rows: dict[int, dict] = {}
    with opener(path, "rt") as fh:
        for line in fh:
            row = json.loads(line)
            rows[int(row["iteration"])] = row
    return [rows[i] for i in sorted(rows)]


def final_training_summary(rows: list[dict], last: int = 100) -> dict:
    tail = rows[-last:]
    keys = ["style_reward", "task_reward", "lin_vel_error", "yaw_rate_error", "action_std"]
    keys += sorted(k for k in rows[0] if k.startswith(("style/", "task/")))
    # Per-gait metrics, logged from 5394de2 on: a run continued across that commit has them in part.
    keys += sorted(k for k in rows[-1] if k.startswith(f"{gait_metrics.GROUP}/"))
    return {"iterations": int(rows[-1]["iteration"]), "last": len(tail)} | {
        k: float(np.mean([r[k] for r in tail if k in r])) for k in keys
    }
