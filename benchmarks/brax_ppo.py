"""Brax's own PPO trainer (``brax.training.agents.ppo.train``) on a thin Brax ``Env`` adapter over our
environment, for a side-by-side throughput comparison with our loop at the same batch, networks and
unroll.

    python -m benchmarks.brax_ppo [--envs 4096] [--iterations 30] [--bank DIR]

The adapter wraps one env (``Go2Env.reset/step``, nominal domain parameters, fixed progress); Brax
applies its own vmap, episode and auto-reset wrappers (our env resets itself; its episodes are shorter
than the 1000-step episode_length given to Brax). Observations go in as a dict, Brax's asymmetric
actor-critic: ``state`` is the actor's (49, plus the reference features where the experiment has
them) and ``privileged_state`` the critic's 81. The reward is the 0.5 / 0.5 sum of the two groups
(Brax has one critic). Brax 0.14.2 still calls ``jax.device_put_replicated``, which JAX >= 0.10
removed: this script installs a shim (stack on a leading device axis, then ``device_put`` with a
sharding over the local devices), the only change to Brax's code path.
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

    from omnimimic_jax import robot
    from omnimimic_jax.env.go2 import CRITIC_OBS_SIZE
    from omnimimic_jax.env.randomize import nominal_domain
    from omnimimic_jax.env.state import EnvParams, Progress

    params = EnvParams(domain=nominal_domain(), progress=Progress.at(100.0, 2400.0))

    def brax_state(s, reward, metrics=None, info=None):
        obs = {"state": s.obs, "privileged_state": s.critic_obs}
        return State(
            pipeline_state=s, obs=obs, reward=reward, done=s.done, metrics=metrics or {}, info=info or {}
        )

    class Go2BraxAdapter(Env):
        def reset(self, rng):
            return brax_state(go2_env.reset(params, rng), jnp.zeros(()))

        def step(self, state, action):
            s = go2_env.step(params, state.pipeline_state, action)
            return brax_state(s, 0.5 * s.reward[0] + 0.5 * s.reward[1], state.metrics, state.info)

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


def measure(
    num_envs: int, iterations: int, bank: str | None, overrides=(), experiment: str = "trot_pace_canter_pronk"
) -> dict:
    from brax.training.agents.ppo import networks as ppo_networks
    from brax.training.agents.ppo import train as ppo

    from experiments import configs
    from experiments.train import build_trainer
    from omnimimic_jax.learn import networks

    shimmed = install_device_put_replicated_shim()
    cfg = configs.requested(experiment, overrides, num_envs=num_envs, bank_dir=bank)
    env = make_brax_env(build_trainer(cfg).env)
    ppo_config = cfg.learner.ppo  # Brax gets our batch, unroll, epochs and PPO coefficients
    steps_per_iteration = num_envs * ppo_config.steps_per_env
    times, last_metrics = [], {}

    def progress(step, metrics):
        times.append((step, time.perf_counter()))
        last_metrics.update(metrics)

    network = functools.partial(
        ppo_networks.make_ppo_networks,
        policy_hidden_layer_sizes=networks.DENSE_WIDTHS,
        value_hidden_layer_sizes=networks.CRITIC_WIDTHS,
        policy_obs_key="state",
        value_obs_key="privileged_state",
    )
    ppo.train(
        environment=env,
        num_timesteps=steps_per_iteration * iterations,
        num_envs=num_envs,
        episode_length=1000,
        unroll_length=ppo_config.steps_per_env,
        batch_size=num_envs // ppo_config.minibatches,  # in trajectories of unroll_length: one minibatch
        num_minibatches=ppo_config.minibatches,
        num_updates_per_batch=ppo_config.epochs,
        learning_rate=ppo_config.learning_rate,
        entropy_cost=ppo_config.entropy_coef,
        discounting=ppo_config.gamma,
        gae_lambda=ppo_config.lam,
        clipping_epsilon=ppo_config.clip,
        max_grad_norm=ppo_config.max_grad_norm,
        normalize_observations=True,
        network_factory=network,
        num_evals=3,
        run_evals=False,
        progress_fn=progress,
        seed=0,
    )
    (s1, t1), (s2, t2) = times[-2], times[-1]
    training = {k: float(v) for k, v in last_metrics.items() if k.startswith("training/")}
    return {
        "envs": num_envs,
        "brax_env_steps_per_s": (s2 - s1) / (t2 - t1),
        "shim": shimmed,
        "env_steps": int(s2),
        "training_metrics": training,  # Brax's last losses etc. (a check that its update ran)
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, nargs="+", default=[4096], help="env counts to time")
    parser.add_argument("--iterations", type=int, default=30, help="Brax PPO iterations per size")
    parser.add_argument("--bank", default=None, help="label-bank directory (default: the config's)")
    args = parser.parse_args(argv)
    for n in args.envs:
        r = measure(n, args.iterations, args.bank)
        print(
            f"{n:6d} envs: Brax PPO {r['brax_env_steps_per_s']:11,.0f} env steps/s "
            f"(steady, between its last two progress calls; device_put_replicated shim: {r['shim']})",
            flush=True,
        )


if __name__ == "__main__":
    main()
