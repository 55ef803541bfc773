"""reset_to and the deterministic evaluation rollout on a one-gait bank."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from omnimimic_jax.env import batch, config, go2
from omnimimic_jax.env.randomize import nominal_domain
from omnimimic_jax.env.state import EnvParams, Reference
from omnimimic_jax.evaluation.rollout import evaluation_params, first_done, rollout
from omnimimic_jax.learn import networks


def test_rollout_from_given_references_keeps_commands_fixed_and_loops_the_clip(trot_env):
    """Commands stay as given; the reference frame advances by one per step and, in evaluation, wraps
    to the clip's start instead of timing out (env 2 starts two frames before the end)."""
    ev = config.evaluation_config(trot_env["config"])
    assert ev.command.resample_steps >= 10**6 and ev.episode.joint_noise == 0.0 and not ev.domain.enabled
    env = go2.Go2Env(ev, trot_env["tables"])
    num_frames = int(trot_env["tables"].num_frames[0])
    frames = jnp.array([0, 10, num_frames - 3, 100], jnp.int32)
    refs = Reference(gait=jnp.zeros(4, jnp.int32), condition=jnp.array([0, 1, 0, 3]), frame=frames)
    commands = jnp.array([[0.5, 0.0, 0.0], [-0.5, 0.2, 0.3], [0.0, 0.0, 0.0], [1.0, 1.0, -1.0]])
    actor = networks.make_actor("smp")
    params = actor.init(jax.random.PRNGKey(0), jnp.zeros((1, 49)))
    rec = rollout(env, lambda obs: actor.apply(params, obs), refs, commands, steps=12)
    assert rec.base_velocity.shape == (12, 4, 3) and rec.foot_force_z.shape == (12, 4, 4)
    ends = first_done(rec.done)
    for b in range(4):
        n = int(ends[b])
        assert n >= 1
        expected = np.tile(np.asarray(commands[b]), (n, 1))
        np.testing.assert_array_equal(np.asarray(rec.command[:n, b]), expected)
        np.testing.assert_array_equal(
            np.asarray(rec.frame[:n, b]), (int(frames[b]) + np.arange(n)) % num_frames
        )
    last = num_frames - 1
    np.testing.assert_array_equal(np.asarray(rec.frame[:6, 2]), [last - 2, last - 1, last, 0, 1, 2])
    assert float(np.asarray(rec.done[:, 2]).sum()) == 0.0  # the wrap is no time-out
    table = np.asarray(trot_env["tables"].contact)
    np.testing.assert_array_equal(
        np.asarray(rec.ref_contact[0]), table[0, np.asarray(refs.condition), np.asarray(frames)]
    )
    # A fixed start: the reference state exactly (no joint noise), the same for every seed.
    reset_to = batch.batched_reset_to(env)
    p = evaluation_params(4)
    a = reset_to(p, jax.random.split(jax.random.PRNGKey(1), 4), refs, commands)
    b = reset_to(p, jax.random.split(jax.random.PRNGKey(2), 4), refs, commands)
    np.testing.assert_array_equal(np.asarray(a.data.qpos), np.asarray(b.data.qpos))
    qpos_table = np.asarray(trot_env["tables"].qpos)
    np.testing.assert_allclose(
        np.asarray(a.data.qpos), qpos_table[0, np.asarray(refs.condition), np.asarray(frames)]
    )


def test_first_done():
    done = np.zeros((5, 3))
    done[2, 0] = done[4, 0] = done[0, 2] = 1
    np.testing.assert_array_equal(first_done(done), [2, 5, 0])


def test_standing_start_without_noise_is_the_default_pose(trot_env):
    cfg = config.evaluation_config(trot_env["config"])
    cfg = dataclasses.replace(cfg, episode=dataclasses.replace(cfg.episode, start="standing"))
    env = go2.Go2Env(cfg, trot_env["tables"])
    p = EnvParams(domain=nominal_domain(), progress=evaluation_params(1).progress)
    ref = Reference(gait=jnp.asarray(0), condition=jnp.asarray(0), frame=jnp.asarray(0))
    s = jax.jit(env.reset_to)(p, jax.random.PRNGKey(5), ref, jnp.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(np.asarray(s.data.qpos[7:]), np.asarray(env.default_pose), atol=1e-7)
    np.testing.assert_array_equal(np.asarray(s.data.qvel), 0.0)
    np.testing.assert_allclose(np.asarray(s.command), [1.0, 0.0, 0.0])


def test_training_times_out_at_the_clip_end(trot_env):
    params = trot_env["params"]
    last = int(trot_env["tables"].num_frames[0]) - 1
    # The session's compiled reset and step (no program of its own): a reset state moved to the clip's
    # second-to-last frame; only the frame counter decides a time-out.
    state = trot_env["reset"](params, jax.random.split(jax.random.PRNGKey(0), 4))
    state = state.replace(ref=state.ref.replace(frame=jnp.full(4, last - 1, jnp.int32)))
    state = trot_env["step"](params, state, jnp.zeros((4, 12)))  # to the last frame
    assert float(state.truncated.sum()) == 0.0 and np.all(np.asarray(state.ref.frame) == last)
    state = trot_env["step"](params, state, jnp.zeros((4, 12)))  # past it: time-out, not failure
    np.testing.assert_array_equal(np.asarray(state.truncated), 1.0)
    np.testing.assert_array_equal(np.asarray(state.terminated), 0.0)
