"""Deterministic rollouts of an exported actor in the MJX environment (one jitted ``lax.scan``).

The environment should be built with :func:`omnimimic_jax.env.config.evaluation_config` (guidance,
domain randomization, noise and start perturbations off; commands fixed per episode). Each env starts
with :meth:`Go2Env.reset_to` at a given reference (gait, condition, frame) and command.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from omnimimic_jax.env import batch
from omnimimic_jax.env.go2 import Go2Env
from omnimimic_jax.env.randomize import nominal_domain
from omnimimic_jax.env.state import EnvParams, EnvState, Progress, Reference
from omnimimic_jax.learn import networks, normalizer
from omnimimic_jax.policy import export_format


@struct.dataclass
class RolloutRecord:
    """Time-major [T, B, ...] records of a rollout; step t holds the state after the t-th action."""

    base_velocity: jnp.ndarray  # [T, B, 3]: vx, vy (m/s, base frame), wz (rad/s)
    command: jnp.ndarray  # [T, B, 3] the command in force during step t
    foot_force_z: jnp.ndarray  # [T, B, 4] vertical contact force per foot (N)
    ref_contact: jnp.ndarray  # [T, B, 4] the reference's contact schedule at the frame of step t
    frame: jnp.ndarray  # [T, B] reference frame of step t
    done: jnp.ndarray  # [T, B] 1 where the episode ended at step t (the env then auto-resets)
    terminated: jnp.ndarray  # [T, B] 1 for a failure (not a time-out)


def export_actor(description: dict, arrays) -> Callable:
    """``obs [B, 49] -> action [B, 12]``: the exported actor's deterministic (mean) action, in JAX."""
    net = description["network"]
    actor = networks.make_actor(net["kind"], net.get("gamma_r", 0.2))
    params = jax.tree.map(jnp.asarray, export_format.actor_params(arrays))
    stats = normalizer.RunningStats(
        mean=jnp.asarray(arrays["obs_mean"]), var=jnp.asarray(arrays["obs_var"]), count=jnp.asarray(1.0)
    )
    return lambda obs: actor.apply(params, normalizer.normalize(stats, obs))


def evaluation_params(num_envs: int, iteration: float = 1e9) -> EnvParams:
    """Nominal domain for every env; progress far past every schedule's end."""
    domain = jax.tree.map(lambda x: jnp.broadcast_to(x, (num_envs, *x.shape)), nominal_domain())
    return EnvParams(domain=domain, progress=Progress.at(iteration, 1e9))


def basic_record(env: Go2Env, state: EnvState, nxt: EnvState) -> RolloutRecord:
    """What one step leaves in a :class:`RolloutRecord` (batched states before and after the step)."""
    ref = state.ref
    return RolloutRecord(
        base_velocity=nxt.base_velocity,
        command=state.command,
        foot_force_z=nxt.foot_force[..., 2],
        ref_contact=env.tables.contact[ref.gait, ref.condition, ref.frame],
        frame=ref.frame,
        done=nxt.done,
        terminated=nxt.terminated,
    )


_RUNNERS: dict = {}


def _runner(env: Go2Env, actor: Callable, record: Callable, steps: int, seed: int):
    """One jitted rollout per (env, actor, record, steps, seed), kept so chunked evaluations compile once
    (the cache holds env and actor, so their ids stay unique)."""
    key = (id(env), id(actor), record, steps, seed)
    if key not in _RUNNERS:
        reset_to, step = batch.batched_reset_to(env), batch.batched_step(env)

        @jax.jit
        def run(params, refs, commands):
            keys = jax.random.split(jax.random.PRNGKey(seed), commands.shape[0])
            state0 = reset_to(params, keys, refs, commands)

            def one(state, _):
                nxt = step(params, state, actor(state.obs))
                return nxt, record(env, state, nxt)

            return jax.lax.scan(one, state0, None, length=steps)[1]

        _RUNNERS[key] = (run, env, actor)
    return _RUNNERS[key][0]


def rollout(
    env: Go2Env,
    actor: Callable,
    refs: Reference,
    commands: jnp.ndarray,
    steps: int,
    seed: int = 0,
    record: Callable = basic_record,
):
    """Run ``steps`` control steps from ``reset_to(refs[b], commands[b])`` for every env b; returns
    ``record(env, state, next_state)`` stacked over time (default: a :class:`RolloutRecord`)."""
    commands = jnp.asarray(commands, jnp.float32)
    run = _runner(env, actor, record, steps, seed)
    return run(evaluation_params(commands.shape[0]), refs, commands)


def first_done(done: jnp.ndarray):
    """Index of each env's first episode end [B] (T where it never ended), from ``done`` [T, B]."""
    done = np.asarray(done) > 0
    return np.where(done.any(axis=0), done.argmax(axis=0), done.shape[0])


def pose_record(env: Go2Env, state: EnvState, nxt: EnvState):
    """A :func:`basic_record` plus the base and joint positions qpos [B, 19] after each step."""
    return basic_record(env, state, nxt), nxt.data.qpos


def velocity_record(env: Go2Env, state: EnvState, nxt: EnvState):
    return nxt.base_velocity, nxt.done


def grid_velocities(env: Go2Env, actor: Callable, gait_index, commands, steps: int):
    """Command-grid rollouts from the reference's first frame (condition 0): base-frame velocities
    [T, B, 3] and each env's end [B] for :func:`omnimimic_jax.evaluation.grid.hold_after_end`. The done
    step's velocity is the ended episode's terminal velocity (the env keeps it), so it is scored: the end
    is one past the first done."""
    zeros = jnp.zeros(len(commands), jnp.int32)
    refs = Reference(gait=jnp.asarray(gait_index, jnp.int32) + zeros, condition=zeros, frame=zeros)
    velocity, done = rollout(env, actor, refs, commands, steps, record=velocity_record)
    return np.asarray(velocity), np.minimum(first_done(done) + 1, steps)
