"""End-to-end training throughput of our PPO loop: env steps per second of ``train_iteration``
(collection and update together), with per-phase times (rollout, advantage, update).

    python -m benchmarks.train_throughput [--envs 4096 8192] [--iterations 5] [--brax-iterations 30]
                                          [--experiment NAME] [--bank DIR] [--out FILE]
                                          [--set key=value ...]

Each size: one compile call, then ``--iterations`` timed iterations of the named experiment's config
(default the full method; ``--set`` overrides it as in ``experiments.train``). Per-phase times come
from the same computations jitted separately on the same state. Then, in the same process and at the
same batch, networks and unroll, Brax's own PPO trainer on a thin Brax ``Env`` adapter over this env
(:mod:`benchmarks.brax_ppo`; it installs a ``jax.device_put_replicated`` shim, which Brax 0.14.2 needs
on JAX >= 0.10); ``--brax-iterations 0`` skips it.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks import brax_ppo
from experiments import configs
from experiments.train import build_trainer
from omnimimic_jax import provenance
from omnimimic_jax.env.state import Progress
from omnimimic_jax.learn import ppo


def time_call(fn, *args, repeats=3):
    jax.block_until_ready(fn(*args))
    t0 = time.perf_counter()
    for _ in range(repeats):
        out = fn(*args)
    jax.block_until_ready(out)
    return (time.perf_counter() - t0) / repeats


def measure(
    num_envs: int, iterations: int, bank: str | None, overrides=(), experiment: str = "trot_pace_canter_pronk"
) -> dict:
    cfg = configs.requested(experiment, overrides, num_envs=num_envs, bank_dir=bank)
    trainer = build_trainer(cfg)
    state = trainer.init(jax.random.PRNGKey(0))
    t0 = time.perf_counter()
    state, m = trainer.train_iteration(state)
    jax.block_until_ready(m)
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(iterations):
        state, m = trainer.train_iteration(state)
    jax.block_until_ready(m)
    per_iter = (time.perf_counter() - t0) / iterations
    steps = num_envs * cfg.learner.ppo.steps_per_env

    env_params = state.env_params.replace(progress=Progress.at(state.iteration, state.control_steps))
    rollout = jax.jit(lambda s: trainer._rollout(s, env_params)[2])
    t_rollout = time_call(rollout, state)
    traj = rollout(state)
    p = cfg.learner.ppo

    @jax.jit
    def advantage(s, tr):
        v = jax.vmap(lambda c: trainer._values(s.params, s.critic_stats, c))(tr.critic_obs)
        nv = jax.vmap(lambda c: trainer._values(s.params, s.critic_stats, c))(tr.next_critic_obs)
        advs = [
            ppo.gae(tr.reward[..., g], v[:, g], nv[:, g], tr.done, tr.truncated, p.gamma, p.lam)[0]
            for g in range(2)
        ]
        return ppo.combine_advantages(advs, p.group_weights)

    t_adv = time_call(advantage, state, traj)
    n = steps
    mb = ppo.Minibatch(
        obs=traj.obs.reshape(n, -1),
        critic_obs=traj.critic_obs.reshape(n, -1),
        action=traj.action.reshape(n, -1),
        log_prob=traj.log_prob.reshape(n),
        mean=traj.mean.reshape(n, -1),
        advantage=jnp.zeros(n),
        values=jnp.zeros((2, n)),
        returns=jnp.zeros((2, n)),
    )
    update = jax.jit(
        lambda s, b: trainer._update(
            s.params, s.opt_state, s.learning_rate, b, s.params.log_std, jax.random.PRNGKey(1)
        )[0]
    )
    t_update = time_call(update, state, mb)
    return {
        "envs": num_envs,
        "env_steps_per_s": steps / per_iter,
        "iteration_s": per_iter,
        "compile_s": compile_s,
        "rollout_s": t_rollout,
        "advantage_s": t_adv,
        "update_s": t_update,
        "budget_iterations": cfg.iterations,  # the experiment's own (2400 for the full method)
        "budget_min": cfg.iterations * per_iter / 60.0,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, nargs="+", default=[4096, 8192])
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--experiment", default="trot_pace_canter_pronk", choices=sorted(configs.EXPERIMENTS))
    parser.add_argument("--bank", default=None)
    parser.add_argument("--brax-iterations", type=int, default=30)
    parser.add_argument("--out", default=None)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args(argv)
    commit = provenance.commit()
    print(
        f"device {jax.devices()[0].device_kind}, jax {jax.__version__}, commit {commit}, "
        f"experiment {args.experiment}, overrides {args.set}",
        flush=True,
    )
    rows = []
    for n in args.envs:
        r = measure(n, args.iterations, args.bank, args.set, args.experiment)
        rows.append(r)
        print(
            f"{n:6d} envs: {r['env_steps_per_s']:11,.0f} env steps/s end to end | "
            f"iteration {r['iteration_s']:.3f} s "
            f"(rollout {r['rollout_s']:.3f}, advantage {r['advantage_s']:.4f}, update {r['update_s']:.3f}) | "
            f"{r['budget_iterations']} iterations: {r['budget_min']:.1f} min | "
            f"compile {r['compile_s']:.0f} s",
            flush=True,
        )
        if args.brax_iterations > 0:
            b = brax_ppo.measure(n, args.brax_iterations, args.bank, args.set, args.experiment)
            r.update(b)
            r["ours_over_brax"] = r["env_steps_per_s"] / b["brax_env_steps_per_s"]
            print(
                f"{n:6d} envs: Brax PPO {b['brax_env_steps_per_s']:11,.0f} env steps/s on the same env "
                f"(shim {b['shim']}) | ours / Brax {r['ours_over_brax']:.2f}",
                flush=True,
            )
        if args.out:  # after every size, so a cut-off run keeps what it measured
            with open(args.out, "w") as fh:
                json.dump(
                    {
                        "device": jax.devices()[0].device_kind,
                        "commit": commit,
                        "experiment": args.experiment,
                        "overrides": args.set,
                        "rows": rows,
                    },
                    fh,
                    indent=1,
                )
    return rows


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
