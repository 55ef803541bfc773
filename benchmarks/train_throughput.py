"""End-to-end training throughput of our PPO loop: env steps per second of ``train_iteration``
(collection and update together), with per-phase times (rollout, advantage, update).

    python -m benchmarks.train_throughput [--envs 4096 8192] [--iterations 5] [--brax-iterations 30]
                                          [--experiment NAME | --stack NAME NAME ...] [--sweep K ...]
                                          [--bank DIR] [--out FILE] [--set key=value ...]

Each size: one compile call, then ``--iterations`` timed iterations of the named experiment's config
(default the full method; ``--set`` overrides it as in ``experiments.train``). Per-phase times come
from the same computations jitted separately on the same state. Then, in the same process and at the
same batch, networks and unroll, Brax's own PPO trainer on a thin Brax ``Env`` adapter over this env
(:mod:`benchmarks.brax_ppo`; it installs a ``jax.device_put_replicated`` shim, which Brax 0.14.2 needs
on JAX >= 0.10); ``--brax-iterations 0`` skips it.

``--stack`` times several experiments that differ only in their clips or labels (``tracking_<gait>``)
trained as one vmapped program (:class:`~omnimimic_jax.learn.stacked.StackedTrainer`, as
``experiments.train NAME NAME ...`` does), ``--envs`` each: compile and iteration time only.

``--sweep K [K ...]`` times, after the single run at each size, K variants of ``--experiment`` that
differ in a numeric setting (``env.guidance.decay_base`` spread below its value, as
``experiments.sweep`` trains them), ``--envs`` each, as one vmapped program; each row gives its
iteration time over the single run's (``over_one``) measured in the same process, and, unless
``--no-phases``, the sweep's rollout, advantage, update and the update's shuffles mapped over its
variants and timed alone (where a variant's cost over a solo run goes).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import numpy as np

from benchmarks import brax_ppo, compile_guard
from experiments import cli, configs
from omnimimic_jax.core import provenance
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.experiment.run import build_trainer
from omnimimic_jax.learn.stacked import StackedTrainer
from omnimimic_jax.learn.trainer import shuffle_minibatches


def time_call(fn, *args, repeats=3):
    jax.block_until_ready(fn(*args))
    t0 = time.perf_counter()
    for _ in range(repeats):
        out = fn(*args)
    jax.block_until_ready(out)
    return (time.perf_counter() - t0) / repeats


def _time_iterations(program, state, iterations: int):
    """``(state, compile s, s per iteration)``: the first call of ``program.train_iteration`` (its
    compile and one iteration), then the mean of ``iterations`` more, a window that must hold no
    compile (:mod:`benchmarks.compile_guard`); ``state`` is donated."""
    t0 = time.perf_counter()
    state, m = program.train_iteration(state)
    jax.block_until_ready(m)
    compile_s = time.perf_counter() - t0
    with compile_guard.no_compiles(f"{iterations} timed iterations of {type(program).__name__}"):
        t0 = time.perf_counter()
        for _ in range(iterations):
            state, m = program.train_iteration(state)
        jax.block_until_ready(m)
        per_iteration = (time.perf_counter() - t0) / iterations
    return state, compile_s, per_iteration


def timing_row(
    num_envs: int, steps: int, per_iter: float, compile_s: float, budget_iterations: int, **extra
) -> dict:
    """One JSON row: ``steps`` env steps per iteration of ``per_iter`` s, and the time of the config's
    ``budget_iterations`` at that rate; ``extra`` (per-phase times, policy or device count) follows
    ``envs``. The row of this benchmark and of :mod:`benchmarks.scaling`."""
    return {
        "envs": num_envs,
        **extra,
        "env_steps_per_s": steps / per_iter,
        "iteration_s": per_iter,
        "compile_s": compile_s,
        "budget_iterations": budget_iterations,
        "budget_min": budget_iterations * per_iter / 60.0,
    }


def stacked_program(cfgs: list, share_common: bool = True) -> tuple[StackedTrainer, object]:
    """The runs ``cfgs`` as one program (:class:`StackedTrainer`) and its stacked initial state, each run
    from its own seed."""
    trainers = [build_trainer(cfg) for cfg in cfgs]
    program = StackedTrainer(trainers, share_common_settings=share_common)
    state = program.stack([t.init(jax.random.PRNGKey(c.seed)) for t, c in zip(trainers, cfgs, strict=True)])
    return program, state


def measure_stacked(names, num_envs: int, iterations: int, bank: str | None, overrides=()) -> dict:
    """Time one iteration of ``names`` (``num_envs`` envs each) trained together."""
    cfgs = [configs.requested(name, overrides, num_envs=num_envs, bank_dir=bank) for name in names]
    program, state = stacked_program(cfgs)
    _, compile_s, per_iter = _time_iterations(program, state, iterations)
    steps = len(names) * num_envs * cfgs[0].learner.ppo.steps_per_env  # all policies together
    return timing_row(
        num_envs,
        steps,
        per_iter,
        compile_s,
        cfgs[0].iterations,
        policies=len(names),
        total_envs=len(names) * num_envs,
    )


def sweep_configs(experiment: str, k: int, num_envs: int, bank: str | None, overrides=()) -> list:
    """``k`` variants of ``experiment`` that differ in their prior decay only (0.998, 0.997, ...)."""
    base = configs.requested(experiment, overrides, num_envs=num_envs, bank_dir=bank)
    decay = base.env.guidance.decay_base
    return [
        configs.requested(
            experiment,
            [*overrides, f"env.guidance.decay_base={decay - 0.001 * i}"],
            num_envs=num_envs,
            bank_dir=bank,
        )
        for i in range(k)
    ]


def measure_sweep(cfgs: list, iterations: int, phases: bool = False, share_common: bool = True) -> dict:
    """Time one iteration of the variants ``cfgs`` trained as one program (StackedTrainer); with
    ``phases``, also their rollout, advantage and update, each mapped over the variants and timed alone.
    ``share_common=False`` batches every setting, also those all variants share (how sweeps ran up to
    commit 1f80ef6: a ``lax.cond`` on a shared setting then runs both branches)."""
    program, state = stacked_program(cfgs, share_common)
    state, compile_s, per_iter = _time_iterations(program, state, iterations)
    k, num_envs = len(cfgs), cfgs[0].num_envs
    steps = k * num_envs * cfgs[0].learner.ppo.steps_per_env
    extra = phase_times(program.base, state, program.run_params, program) if phases else {}
    return timing_row(
        num_envs,
        steps,
        per_iter,
        compile_s,
        cfgs[0].iterations,
        variants=k,
        total_envs=k * num_envs,
        **({} if share_common else {"settings": "all batched"}),
        **extra,
    )


def phase_functions(trainer) -> dict:
    """The iteration's phases as functions of one policy, as :meth:`Trainer.iteration` calls them:
    ``rollout(state, run) -> traj``, ``advantage(state, traj, run) -> samples`` (values, GAE of both
    groups, their combination, normalization), ``update(state, samples, run) -> params`` (the PPO update)
    and ``shuffles(samples, run)`` (the update's ``epochs`` shuffles alone: a permutation and a gather
    of every sample field each)."""

    def rollout(s, r):
        return trainer.rollout(s, trainer.rollout_params(s, r))[2]

    def advantage(s, traj, r):
        return trainer.minibatch_source(s, traj, r.learner.ppo)

    def update(s, mb, r):
        key = jax.random.PRNGKey(1)
        return trainer.update(
            s.params, s.opt_state, s.learning_rate, mb, s.params.log_std, key, s.actor_stats, r.learner.ppo
        )[0]

    def shuffles(mb, r):
        cfg = r.learner.ppo
        n = mb.action.shape[0]

        def one(key):
            perm = jax.random.permutation(key, n)
            return shuffle_minibatches(mb, perm, cfg.minibatches, n // cfg.minibatches)

        return jax.lax.map(one, jax.random.split(jax.random.PRNGKey(1), cfg.epochs))

    return {"rollout": rollout, "advantage": advantage, "update": update, "shuffles": shuffles}


# How many leading arguments of each of phase_functions' phases carry a stacked program's policy axis
# (the rest is the run parameters: StackedTrainer.over_policies's batched_args).
PHASE_BATCHED_ARGS = {"rollout": 1, "advantage": 2, "update": 2, "shuffles": 1}


def phase_times(trainer, state, run, program: StackedTrainer | None = None) -> dict:
    """:func:`phase_functions` each jitted and timed alone on ``state`` with the run parameters ``run``
    (four more compiles); with a stacked ``program``, each is mapped over the policy axis of a stacked
    state as :meth:`StackedTrainer.over_policies` maps the iteration."""
    f = phase_functions(trainer)
    if program is not None:
        f = {name: program.over_policies(fn, PHASE_BATCHED_ARGS[name]) for name, fn in f.items()}
    phases = ("rollout", "advantage", "update", "shuffles")
    rollout, advantage, update, shuffles = (jax.jit(f[name]) for name in phases)
    t_rollout = time_call(rollout, state, run)
    traj = rollout(state, run)
    t_adv = time_call(advantage, state, traj, run)
    mb = advantage(state, traj, run)
    t_update = time_call(update, state, mb, run)
    t_shuffle = time_call(shuffles, mb, run)
    return {"rollout_s": t_rollout, "advantage_s": t_adv, "update_s": t_update, "shuffle_s": t_shuffle}


def measure(
    num_envs: int,
    iterations: int,
    bank: str | None,
    overrides=(),
    experiment: str = "trot_pace_canter_pronk",
    phases: bool = True,
) -> dict:
    """One run's end-to-end iteration time; with ``phases``, also its rollout, advantage and update
    jitted and timed alone (three more compiles)."""
    cfg = configs.requested(experiment, overrides, num_envs=num_envs, bank_dir=bank)
    trainer = build_trainer(cfg)
    state = trainer.init(jax.random.PRNGKey(0))
    state, compile_s, per_iter = _time_iterations(trainer, state, iterations)
    steps = num_envs * cfg.learner.ppo.steps_per_env
    extra = phase_times(trainer, state, trainer.run_params()) if phases else {}
    # the experiment's own budget (2400 iterations for the full method)
    return timing_row(num_envs, steps, per_iter, compile_s, cfg.iterations, **extra)


def _phases_text(row: dict) -> str:
    if "rollout_s" not in row:
        return ""
    return (
        f" (rollout {row['rollout_s']:.3f}, advantage {row['advantage_s']:.4f}, update {row['update_s']:.3f}"
        + (f", of it shuffles {row['shuffle_s']:.3f}" if "shuffle_s" in row else "")
        + ")"
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, nargs="+", default=[4096, 8192], help="env counts to time")
    parser.add_argument("--iterations", type=int, default=5, help="timed iterations after the compile call")
    parser.add_argument(
        "--experiment",
        default="trot_pace_canter_pronk",
        choices=sorted(configs.EXPERIMENTS),
        help="named experiment to time",
    )
    parser.add_argument(
        "--stack",
        nargs="+",
        default=None,
        choices=sorted(configs.EXPERIMENTS),
        metavar="NAME",
        help="time these experiments trained together (--envs each) instead of --experiment",
    )
    parser.add_argument(
        "--sweep",
        type=int,
        nargs="+",
        default=[],
        metavar="K",
        help="after the single run, time K variants of --experiment as one program (--envs each)",
    )
    parser.add_argument(
        "--sweep-all-batched",
        action="store_true",
        help="after each --sweep K row, time it again with every setting batched, also the shared ones",
    )
    parser.add_argument(
        "--no-phases",
        action="store_true",
        help="skip timing rollout, advantage, update and its shuffles alone (4 compiles)",
    )
    parser.add_argument(
        "--brax-iterations", type=int, default=30, help="Brax PPO iterations on the same env (0: skip Brax)"
    )
    parser.add_argument("--out", default=None, help="write the rows as JSON here")
    cli.add_config_options(parser, "the timed runs")
    args = parser.parse_args(argv)
    if args.stack is not None and len(args.stack) < 2:
        parser.error(f"--stack: expected two or more experiment names, got {args.stack}")
    commit = provenance.commit()
    experiment = " + ".join(args.stack) if args.stack else args.experiment
    print(
        f"device {jax.devices()[0].device_kind}, jax {jax.__version__}, commit {commit}, "
        f"experiment {experiment}, overrides {args.set}",
        flush=True,
    )
    rows = []

    def save():  # after every row, so a cut-off run keeps what it measured
        if args.out:
            payload = {"device": jax.devices()[0].device_kind, "commit": commit, "experiment": experiment}
            payload |= {"overrides": args.set, "rows": rows}
            write_atomic(Path(args.out), lambda fh: fh.write(json.dumps(payload, indent=1).encode()))

    for n in args.envs:
        if args.stack:
            r = measure_stacked(args.stack, n, args.iterations, args.bank, args.set)
            head = (
                f"{r['policies']} x {n} envs: {r['env_steps_per_s']:11,.0f} env steps/s end to end "
                f"(all policies) | iteration {r['iteration_s']:.3f} s"
            )
        else:
            r = measure(n, args.iterations, args.bank, args.set, args.experiment, phases=not args.no_phases)
            head = f"{n:6d} envs: {r['env_steps_per_s']:11,.0f} env steps/s end to end | "
            head += f"iteration {r['iteration_s']:.3f} s{_phases_text(r)}"
        print(
            f"{head} | {r['budget_iterations']} iterations: {r['budget_min']:.1f} min | "
            f"compile {r['compile_s']:.0f} s",
            flush=True,
        )
        rows.append(r)
        save()
        for k in args.sweep if not args.stack else ():
            variants = sweep_configs(args.experiment, k, n, args.bank, args.set)
            for share in (True, False) if args.sweep_all_batched else (True,):
                s = measure_sweep(variants, args.iterations, not args.no_phases, share_common=share)
                s["over_one"] = s["iteration_s"] / r["iteration_s"]
                print(
                    f"sweep {k} x {n} envs{'' if share else ' (all settings batched)'}: "
                    f"{s['env_steps_per_s']:11,.0f} env steps/s (all variants) | iteration "
                    f"{s['iteration_s']:.3f} s = {s['over_one']:.2f} x one run{_phases_text(s)} | "
                    f"compile {s['compile_s']:.0f} s",
                    flush=True,
                )
                rows.append(s)
                save()
        if args.brax_iterations > 0 and not args.stack:
            b = brax_ppo.measure(n, args.brax_iterations, args.bank, args.set, args.experiment)
            r.update(b)
            r["ours_over_brax"] = r["env_steps_per_s"] / b["brax_env_steps_per_s"]
            # Brax trains a dense actor and one critic: like for like only with --set learner.actor=dense.
            actor = configs.requested(args.experiment, args.set).learner.actor
            r["like_for_like"] = actor == "dense"
            print(
                f"{n:6d} envs: Brax PPO {b['brax_env_steps_per_s']:11,.0f} env steps/s on the same env "
                f"(median of {b['brax_steady_epochs']} steady epochs; shim {b['shim']}) | ours / Brax "
                f"{r['ours_over_brax']:.2f}"
                + ("" if r["like_for_like"] else f" (ours with the {actor} actor: not like for like)"),
                flush=True,
            )
        save()
    return rows


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
