"""Brax's own PPO trainer (``brax.training.agents.ppo.train``) on a thin Brax ``Env`` adapter over our
environment, for a side-by-side throughput comparison with our loop at the same batch, networks and
unroll.

    python -m benchmarks.brax_ppo [--envs 4096] [--iterations 30] [--bank DIR]

The adapter wraps one env (``Go2Env.reset/step``, nominal domain parameters, fixed progress); Brax
applies only its vmap wrapper: our env resets itself and reports its own done and time-out flags
(``info['truncation']`` and ``info['time_out']``, which Brax masks and bootstraps). Observations go in
as a dict, Brax's asymmetric actor-critic: ``state`` is the actor's (49, plus the reference features
where the experiment has them) and ``privileged_state`` the critic's 81. The reward is the 0.5 / 0.5
sum of the two groups (Brax has one critic). The workload is ours: dense ELU actor of our widths, our
batch, unroll, epochs, minibatches and PPO coefficients, the adaptive-KL learning rate with our bounds,
bootstrap on time-out; compare it with our trainer's ``--set learner.actor=dense`` row. Brax's rate is
the median of its own per-epoch ``training/sps`` after two warm-up epochs, in windows that hold no
compile (:mod:`benchmarks.compile_guard`). Brax 0.14.2 still calls ``jax.device_put_replicated``,
which JAX >= 0.10 removed: this script installs a shim (stack on a leading device axis, then
``device_put`` with a sharding over the local devices), the only change to Brax's code path.
"""

from __future__ import annotations

import argparse
import functools
import time

import jax
import jax.numpy as jnp
import numpy as np


def install_device_put_replicated_shim() -> bool:
    """Give JAX back ``device_put_replicated`` if it lacks it; returns True when the shim was needed."""
    if hasattr(jax, "device_put_replicated"):
        return False
    from jax.sharding import Mesh, NamedSharding
    from jax.sharding import PartitionSpec as P

    def device_put_replicated(x, devices):
        mesh = Mesh(np.array(devices), ("d",))
        sharding = NamedSharding(mesh, P("d"))
        return jax.tree.map(lambda a: jax.device_put(jnp.stack([jnp.asarray(a)] * len(devices)), sharding), x)

    jax.device_put_replicated = device_put_replicated
    return True


def make_brax_env(go2_env):
    from brax.envs.base import Env, State

    from omnimimic_jax.core import robot
    from omnimimic_jax.env.go2 import CRITIC_OBS_SIZE
    from omnimimic_jax.env.randomize import nominal_domain
    from omnimimic_jax.env.state import EnvParams, Progress

    params = EnvParams(domain=nominal_domain(), progress=Progress.at(100.0, 2400.0))

    def brax_state(s, reward, metrics=None):
        obs = {"state": s.obs, "privileged_state": s.critic_obs}
        # Our env resets itself and knows its own time-outs: Brax reads them from ``info`` (its
        # ``truncation`` mask and ``time_out`` bootstrap), so no Brax episode or auto-reset wrapper is used.
        info = {
            "truncation": s.truncated,
            "time_out": s.truncated,
            "episode_done": s.done,
            "episode_metrics": {},
        }
        return State(pipeline_state=s, obs=obs, reward=reward, done=s.done, metrics=metrics or {}, info=info)

    class Go2BraxAdapter(Env):
        def reset(self, rng):
            return brax_state(go2_env.reset(params, rng), jnp.zeros(()))

        def step(self, state, action):
            s = go2_env.step(params, state.pipeline_state, action)
            return brax_state(s, 0.5 * s.reward[0] + 0.5 * s.reward[1], state.metrics)

        @property
        def observation_size(self):
            return {"state": (go2_env.actor_obs_size,), "privileged_state": (CRITIC_OBS_SIZE,)}

        @property
        def action_size(self):
            return robot.NUM_JOINTS

        @property
        def backend(self):
            return "mjx"

    return Go2BraxAdapter()


def wrap_vmap_only(env, episode_length=None, action_repeat=1, randomization_fn=None):
    """Brax's ``wrap_env_fn``: a ``VmapWrapper`` alone (our env auto-resets and reports its time-outs;
    Brax's EpisodeWrapper and AutoResetWrapper would add a second reset copy and a tree-wide ``where``
    per step, and count our time-outs as terminations)."""
    from brax.envs.wrappers.training import VmapWrapper

    del episode_length, action_repeat, randomization_fn
    return VmapWrapper(env)


def measure(
    num_envs: int,
    iterations: int,
    bank: str | None,
    overrides=(),
    experiment: str = "trot_pace_canter_pronk",
    warmup_epochs: int = 2,
    epochs: int = 6,
) -> dict:
    """Brax's PPO on our env with our workload: ``warmup_epochs`` + ``epochs`` training epochs of
    ``iterations // epochs`` iterations each (at least one); the rate is the median of Brax's own
    ``training/sps`` over the last ``epochs`` epochs, none of which may hold a compile
    (:mod:`benchmarks.compile_guard`; the first epochs compile, on this JAX the second too)."""
    import flax.linen as nn
    from brax.training.agents.ppo import networks as ppo_networks
    from brax.training.agents.ppo import optimizer as ppo_optimizer
    from brax.training.agents.ppo import train as ppo

    from benchmarks import compile_guard
    from experiments import configs
    from omnimimic_jax.experiment.run import build_trainer
    from omnimimic_jax.learn import networks

    shimmed = install_device_put_replicated_shim()
    cfg = configs.requested(experiment, overrides, num_envs=num_envs, bank_dir=bank)
    env = make_brax_env(build_trainer(cfg).env)
    p = cfg.learner.ppo  # Brax gets our batch, unroll, epochs, PPO coefficients and LR schedule
    per_epoch = max(1, iterations // epochs)
    total_epochs = warmup_epochs + epochs
    steps_per_iteration = num_envs * p.steps_per_env
    calls: list[tuple[int, float, dict]] = []

    def progress(step, metrics):
        calls.append((int(step), time.perf_counter(), {k: float(v) for k, v in metrics.items()}))

    network = functools.partial(
        ppo_networks.make_ppo_networks,
        policy_hidden_layer_sizes=networks.DENSE_WIDTHS,
        value_hidden_layer_sizes=networks.CRITIC_WIDTHS,
        activation=nn.elu,
        policy_obs_key="state",
        value_obs_key="privileged_state",
    )
    log = compile_guard.CompileLog()
    started = time.perf_counter()
    try:
        ppo.train(
            environment=env,
            num_timesteps=steps_per_iteration * per_epoch * total_epochs,
            num_envs=num_envs,
            episode_length=cfg.env.episode.max_steps,
            wrap_env_fn=wrap_vmap_only,
            unroll_length=p.steps_per_env,
            batch_size=num_envs // p.minibatches,  # in trajectories of unroll_length: one minibatch
            num_minibatches=p.minibatches,
            num_updates_per_batch=p.epochs,
            learning_rate=p.learning_rate,
            learning_rate_schedule=ppo_optimizer.LRSchedule.ADAPTIVE_KL,
            desired_kl=p.desired_kl,
            learning_rate_schedule_min_lr=p.lr_min,
            learning_rate_schedule_max_lr=p.lr_max,
            entropy_cost=p.entropy_coef,
            discounting=p.gamma,
            gae_lambda=p.lam,
            clipping_epsilon=p.clip,
            max_grad_norm=p.max_grad_norm,
            bootstrap_on_timeout=True,
            normalize_observations=True,
            network_factory=network,
            num_evals=total_epochs + 1,
            run_evals=False,
            progress_fn=progress,
            seed=0,
        )
    finally:
        log.close()
    epochs_seen = [(step, t, m) for step, t, m in calls if "training/sps" in m]
    if len(epochs_seen) < total_epochs:
        raise RuntimeError(f"Brax ran {len(epochs_seen)} training epochs, expected {total_epochs}")
    bounds = [started] + [t for _, t, _ in epochs_seen]
    steady = []
    for k in range(warmup_epochs, total_epochs):
        inside = log.between(bounds[k], bounds[k + 1])
        if inside:
            raise compile_guard.CompileInWindow(
                f"Brax epoch {k + 1} of {total_epochs} (a timed one): {compile_guard.describe(inside)}"
            )
        steady.append(epochs_seen[k][2]["training/sps"])
    last = epochs_seen[-1][2]
    return {
        "envs": num_envs,
        "brax_env_steps_per_s": float(np.median(steady)),
        "brax_sps_per_epoch": [m["training/sps"] for _, _, m in epochs_seen],
        "brax_steady_epochs": epochs,
        "brax_iterations_per_epoch": per_epoch,
        "shim": shimmed,
        "env_steps": epochs_seen[-1][0],
        "training_metrics": {k: v for k, v in last.items() if k.startswith("training/")},
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, nargs="+", default=[4096], help="env counts to time")
    parser.add_argument("--iterations", type=int, default=30, help="steady Brax PPO iterations per size")
    parser.add_argument("--bank", default=None, help="label-bank directory (default: the config's)")
    args = parser.parse_args(argv)
    for n in args.envs:
        r = measure(n, args.iterations, args.bank)
        print(
            f"{n:6d} envs: Brax PPO {r['brax_env_steps_per_s']:11,.0f} env steps/s (median of its own "
            f"training/sps over {r['brax_steady_epochs']} steady epochs; shim: {r['shim']})",
            flush=True,
        )


if __name__ == "__main__":
    main()
