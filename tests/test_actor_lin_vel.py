"""The actor's optional base linear velocity (``env.actor_base_lin_vel``, not in the paper: #43): its
place in the observation, its reflection, the env that builds it, and the deployment actor that must be
given it, all against hand-computed values."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from experiments import configs
from omnimimic_jax.core import frames, observation, robot
from omnimimic_jax.learn import networks
from omnimimic_jax.policy import export_format
from omnimimic_jax.policy.deploy import NumpyPolicy


def test_the_base_linear_velocity_is_the_world_velocity_in_the_base_frame():
    yaw90 = np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])  # base turned 90 deg left
    qvel = np.array([1.0, 0.0, 0.5, 9.0, 9.0, 9.0])  # world +x is the base's -y (angular part unused)
    np.testing.assert_allclose(frames.base_linear_velocity(yaw90, qvel), [0.0, -1.0, 0.5], atol=1e-12)
    batch = np.stack([yaw90, [1.0, 0.0, 0.0, 0.0]]), np.stack([qvel, qvel])
    as_jax = frames.base_linear_velocity(jnp.asarray(batch[0]), jnp.asarray(batch[1]))
    np.testing.assert_allclose(as_jax, [[0.0, -1.0, 0.5], [1.0, 0.0, 0.5]], atol=1e-6)


def test_it_sits_before_the_gait_code_which_still_closes_the_observation():
    terms = observation.actor_obs_terms(base_lin_vel=True)
    names = [t.name for t in terms]
    assert names[-2:] == ["base_lin_vel", "gait_one_hot"] and sum(t.size for t in terms) == 52
    assert observation.term_slice("base_lin_vel", terms) == slice(45, 48)
    assert observation.actor_obs_terms() == observation.ACTOR_OBS_TERMS  # the paper's layout unchanged
    raw = [
        np.full(3, 0.4),
        [1.0, 0.0, 0.0, 0.0],
        np.zeros(12),
        np.zeros(12),
        np.zeros(12),
        [1, 1, 1],
        [0, 1, 0, 0],
    ]
    obs = np.concatenate(
        observation.actor_terms(*map(np.asarray, raw), lin_vel_body=np.array([0.5, -0.25, 0.0]))
    )
    np.testing.assert_allclose(obs[42:45], [2.0, 2.0, 0.25])  # the command, scaled as before
    np.testing.assert_allclose(obs[45:48], [1.0, -0.5, 0.0])  # 2 x m/s
    np.testing.assert_array_equal(obs[48:], [0, 1, 0, 0])
    # The mirror image: lateral velocity flips with the lateral command; reflecting twice is the identity.
    mirrored = observation.reflect_observation(obs, terms)
    np.testing.assert_allclose(mirrored[45:48], [1.0, 0.5, 0.0])
    np.testing.assert_allclose(mirrored[42:45], [2.0, -2.0, -0.25])
    np.testing.assert_allclose(observation.reflect_observation(mirrored, terms), obs)


@pytest.fixture(scope="module")
def lin_vel_env(trot_env):
    """The trot env of ``trot_env`` with the actor's base linear velocity, noise off, 4 envs stepped once."""
    cfg = dataclasses.replace(trot_env["config"], actor_base_lin_vel=True)
    env, reset, step = trot_env["with_config"](
        dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise, level=0.0))
    )
    state = reset(trot_env["params"], jax.random.split(jax.random.PRNGKey(3), 4))
    return env, step(trot_env["params"], state, 0.3 * jnp.ones((4, 12)))


def test_the_env_builds_it_from_the_state_and_leaves_the_critic_as_it_was(lin_vel_env):
    env, state = lin_vel_env
    assert env.actor_obs_size == 52 and state.obs.shape == (4, 52)
    assert state.critic_obs.shape[-1] == 81  # the critic's layout does not change
    for i in range(4):
        qpos, qvel = np.asarray(state.data.qpos[i]), np.asarray(state.data.qvel[i])
        obs, critic = np.asarray(state.obs[i]), np.asarray(state.critic_obs[i])
        v_body = frames.base_linear_velocity(qpos[3:7], qvel)
        assert np.abs(v_body).max() > 1e-3  # the robot moves: a real check
        np.testing.assert_allclose(obs[45:48], 2.0 * v_body, atol=1e-5)
        # Noise off: the other entries are the critic's clean actor terms, and its own velocity entry.
        np.testing.assert_allclose(obs[:45], critic[:45], atol=1e-6)
        np.testing.assert_allclose(obs[48:], critic[45:49], atol=1e-6)
        np.testing.assert_allclose(obs[45:48], critic[49:52], atol=1e-6)


def test_the_deployment_actor_needs_it_and_builds_the_envs_observation(lin_vel_env, tmp_path):
    _, state = lin_vel_env
    cfg = configs.apply_overrides(configs.get("paper_literal"), ["env.actor_base_lin_vel=true"])
    desc = export_format.policy_description(configs.to_dict(cfg), iteration=1, commit="test")
    assert desc["observation"]["size"] == 52
    assert [t["name"] for t in desc["observation"]["terms"]][-2:] == ["base_lin_vel", "gait_one_hot"]
    params = networks.make_actor("smp").init(jax.random.PRNGKey(0), jnp.zeros((1, 52)))
    export_format.write_export(tmp_path, params, np.zeros(52), np.ones(52), np.zeros(12), desc)
    policy = NumpyPolicy.load(tmp_path)
    qpos, qvel = np.asarray(state.data.qpos[0]), np.asarray(state.data.qvel[0])
    sensed = (qvel[3:6], qpos[3:7], qpos[7:], qvel[6:], np.asarray(state.last_action[0]))
    command = np.asarray(state.command[0])
    with pytest.raises(ValueError, match=r"'base_lin_vel'.*pass lin_vel_body"):
        policy.observation(*sensed, command, "trot")
    obs = policy.observation(*sensed, command, "trot", frames.base_linear_velocity(qpos[3:7], qvel))
    np.testing.assert_allclose(obs, np.asarray(state.obs[0]), atol=1e-5)
    assert policy.act(obs).shape == (12,)
    # The shipped policy (the full method): no velocity asked for; the paper's 49 entries and the clip
    # clock's sin / cos (one of PAPER_DEPARTURES), 51.
    shipped = NumpyPolicy.load(robot.ASSET_DIR.parent / "policies" / "trot_pace_canter_pronk")
    assert not shipped.sees_lin_vel
    with pytest.raises(ValueError, match=r"'clip_clock'.*pass cycle_progress"):
        shipped.observation(*sensed, command, "trot")
    assert shipped.observation(*sensed, command, "trot", cycle_progress=0.25).shape == (51,)


def test_the_named_experiment_trains_with_it_and_its_mirror_loss(bank_dir):
    """``trot_pace_canter_pronk_lin_vel_obs`` (4 envs, one iteration, with the mirror loss, which reflects
    the observation): the full method's 51 entries (the clip clock is one of its departures) and the 3 of
    the velocity, so the actor is built for 54 inputs, and the iteration runs finite."""
    from omnimimic_jax.experiment.run import build_trainer

    cfg = configs.requested(
        "trot_pace_canter_pronk_lin_vel_obs",
        ["learner.ppo.mirror_coef=0.1"],
        num_envs=4,
        bank_dir=str(bank_dir),
    )
    trainer = build_trainer(cfg)
    state = trainer.init(jax.random.PRNGKey(0))
    assert cfg.env.actor_clip_clock
    assert state.env_state.obs.shape == (4, 54) and state.actor_stats.mean.shape == (54,)
    state, metrics = trainer.train_iteration(state)
    assert int(state.iteration) == 1 and np.isfinite(float(metrics.mirror_loss))
    assert float(metrics.mirror_loss) > 0.0  # the reflected observations reach the actor


def test_native_mujoco_gives_a_velocity_observing_policy_its_velocity(tmp_path):
    """sim2sim / play: the native loop observes the base velocity in the base frame for such a policy."""
    from omnimimic_jax.policy.native import NativeSim

    cfg = configs.apply_overrides(configs.get("paper_literal"), ["env.actor_base_lin_vel=true"])
    desc = export_format.policy_description(configs.to_dict(cfg), iteration=1, commit="test")
    params = networks.make_actor("smp").init(jax.random.PRNGKey(1), jnp.zeros((1, 52)))
    export_format.write_export(tmp_path, params, np.zeros(52), np.ones(52), np.zeros(12), desc)
    sim = NativeSim(NumpyPolicy.load(tmp_path))
    sim.data.qvel[:3] = [0.3, -0.2, 0.0]  # world frame; the standing start faces +x, so base = world
    obs = sim.observation([0.5, 0.0, 0.0], "trot")
    assert obs.shape == (52,)
    np.testing.assert_allclose(obs[45:48], [0.6, -0.4, 0.0], atol=1e-9)  # 2 x m/s
    np.testing.assert_allclose(sim.base_velocity()[:2], [0.3, -0.2], atol=1e-9)
    action = sim.control_step([0.5, 0.0, 0.0], "trot")
    assert action.shape == (12,) and np.all(np.isfinite(action))
