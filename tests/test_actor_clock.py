"""The actor's optional clip clock (``env.actor_clip_clock``, not in the paper: #43): its place in the
observation, its reflection, the stride period a deployed clock runs at, the env that builds it from the
reference's cycle progress (or, from standing, runs it free at the clip's stride), and the deployment
actor and native loop that keep it, against hand-computed values."""

from __future__ import annotations

import dataclasses
import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from experiments import configs
from omnimimic_jax.core import observation
from omnimimic_jax.env.reference import stride_frames, stride_periods
from omnimimic_jax.learn import networks
from omnimimic_jax.policy import export_format
from omnimimic_jax.policy.deploy import NumpyPolicy

CLOCK = ["env.actor_clip_clock=true"]


def test_it_sits_before_the_gait_code_after_the_base_velocity():
    terms = observation.actor_obs_terms(clip_clock=True)
    assert [t.name for t in terms][-2:] == ["clip_clock", "gait_one_hot"] and sum(t.size for t in terms) == 51
    both = observation.actor_obs_terms(base_lin_vel=True, clip_clock=True)
    assert [t.name for t in both][-3:] == ["base_lin_vel", "clip_clock", "gait_one_hot"]
    assert observation.term_slice("clip_clock", both) == slice(48, 50)
    raw = [np.zeros(3), [1.0, 0.0, 0.0, 0.0], *[np.zeros(12)] * 3, [1.0, 0.0, 0.0], [0, 0, 0, 1]]
    obs = np.concatenate(observation.actor_terms(*map(np.asarray, raw), cycle_progress=0.25))
    assert obs.shape == (51,)
    np.testing.assert_allclose(obs[45:47], [1.0, 0.0], atol=1e-12)  # sin, cos of 2 pi / 4
    np.testing.assert_array_equal(obs[47:], [0, 0, 0, 1])
    np.testing.assert_allclose(observation.clip_clock(np.array([0.0, 0.5])), [[0, 1], [0, -1]], atol=1e-12)
    # A frame's mirror image keeps its cycle progress (motion.augment), so the clock reflects to itself
    # while the lateral command flips; twice is the identity.
    mirrored = observation.reflect_observation(obs, terms)
    np.testing.assert_allclose(mirrored[45:47], obs[45:47])
    np.testing.assert_allclose(observation.reflect_observation(mirrored, terms), obs)


def test_the_stride_period_is_the_frames_over_the_cycles_the_progress_runs_through():
    # Gait 0: 3 cycles over 61 frames, 20 frames each (0.4 s at 20 ms); gait 1: 2.5 cycles in 41 frames
    # (16 frames a cycle, 0.32 s), padded to 61 frames; conditions 1-3 are not read.
    a = np.mod(np.arange(61) / 20.0, 1.0)
    b = np.concatenate([np.mod(np.arange(41) / 16.0, 1.0), np.zeros(20)])
    phase = np.zeros((2, 4, 61))
    phase[0, 0], phase[1, 0] = a, b
    gaits = ("trot", "pronk")
    strides = stride_frames(phase, np.array([61, 41]), gaits)
    np.testing.assert_allclose(strides, [20.0, 16.0])
    tables = types.SimpleNamespace(stride_frames=np.float32(strides), gaits=gaits)  # as the tables keep it
    periods = stride_periods(tables, 0.02)
    assert periods == pytest.approx({"trot": 0.4, "pronk": 0.32})
    with pytest.raises(ValueError, match="gait 'trot' has no cycle"):
        stride_frames(np.zeros((2, 4, 61)), np.array([61, 41]), gaits)


@pytest.fixture(scope="module")
def clock_env(trot_env):
    """The trot env of ``trot_env`` with the clip clock, noise off, 4 envs reset and stepped twice."""
    cfg = dataclasses.replace(trot_env["config"], actor_clip_clock=True)
    env, reset, step = trot_env["with_config"](
        dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise, level=0.0))
    )
    state = reset(trot_env["params"], jax.random.split(jax.random.PRNGKey(5), 4))
    for _ in range(2):
        state = step(trot_env["params"], state, 0.1 * jnp.ones((4, 12)))
    return env, state


def test_the_env_observes_the_reference_frames_cycle_progress(clock_env):
    env, state = clock_env
    assert env.actor_obs_size == 51 and state.obs.shape == (4, 51)
    phase = np.asarray(env.tables.phase)
    frames_seen = set()
    for i in range(4):
        g, c, f = (int(x[i]) for x in (state.ref.gait, state.ref.condition, state.ref.frame))
        frames_seen.add(f)
        p = phase[g, c, f]
        obs, critic = np.asarray(state.obs[i]), np.asarray(state.critic_obs[i])
        np.testing.assert_allclose(obs[45:47], [np.sin(2 * np.pi * p), np.cos(2 * np.pi * p)], atol=1e-5)
        np.testing.assert_allclose(obs[:45], critic[:45], atol=1e-6)  # noise off: the clean terms
        np.testing.assert_allclose(obs[47:], critic[45:49], atol=1e-6)  # the gait code closes it
    assert len(frames_seen) > 1  # sampled starts: not one frame (and one clock value) for all


def test_from_standing_the_clock_runs_free_at_the_clips_stride(trot_env):
    """evaluation_config(start="standing"): the clock is episode_step / stride_frames mod 1 whatever the
    reference frame, as the deployed clock's law (p = 0 at the start, + control_dt / period a step);
    start="reference" keeps the reference's cycle progress."""
    from omnimimic_jax.env.config import evaluation_config

    cfg = dataclasses.replace(trot_env["config"], actor_clip_clock=True)
    assert not evaluation_config(cfg, start="reference").clip_clock_free_running
    standing = evaluation_config(cfg, start="standing")
    assert standing.clip_clock_free_running and standing.episode.start == "standing"
    tables = trot_env["tables"]
    stride = float(tables.stride_frames[0])
    period = stride_periods(tables, standing.control_dt)["trot"]
    assert period == pytest.approx(stride * standing.control_dt)
    _, reset, step = trot_env["with_config"](standing)
    state = reset(trot_env["params"], jax.random.split(jax.random.PRNGKey(3), 4))
    np.testing.assert_allclose(np.asarray(state.obs[:, 45:47]), [[0.0, 1.0]] * 4, atol=1e-6)
    for k in (1, 2, 3):
        state = step(trot_env["params"], state, jnp.zeros((4, 12)))
        p = k / stride  # the deployed law's k steps of control_dt / period
        np.testing.assert_allclose(
            np.asarray(state.obs[:, 45:47]), [[np.sin(2 * np.pi * p), np.cos(2 * np.pi * p)]] * 4, atol=1e-5
        )


def _clock_export(tmp_path, seed=0):
    cfg = configs.apply_overrides(configs.get("trot_pace_canter_pronk"), CLOCK)
    periods = {"trot": 0.5, "pace": 0.47, "canter": 0.32, "pronk": 0.49}
    with pytest.raises(ValueError, match="needs the stride periods of gaits"):
        export_format.policy_description(configs.to_dict(cfg), iteration=1, commit="test")
    desc = export_format.policy_description(configs.to_dict(cfg), 1, "test", periods)
    assert desc["observation"]["size"] == 51 and desc["clock"]["stride_period_s"] == periods
    assert "first 47 entries" in desc["network"]["branch_input"]  # the SMP branches: all but the gait code
    params = networks.make_actor("smp").init(jax.random.PRNGKey(seed), jnp.zeros((1, 51)))
    export_format.write_export(tmp_path, params, np.zeros(51), np.ones(51), np.zeros(12), desc)
    return desc


def test_the_deployment_actor_needs_the_clock_and_runs_it_at_the_stride(tmp_path):
    desc = _clock_export(tmp_path)
    policy = NumpyPolicy.load(tmp_path)
    sensed = (np.zeros(3), [1.0, 0.0, 0.0, 0.0], policy.default_joint_pos, np.zeros(12), np.zeros(12))
    with pytest.raises(ValueError, match=r"'clip_clock'.*pass cycle_progress"):
        policy.observation(*sensed, [0.5, 0.0, 0.0], "trot")
    obs = policy.observation(*sensed, [0.5, 0.0, 0.0], "trot", cycle_progress=0.5)
    np.testing.assert_allclose(obs[45:47], [0.0, -1.0], atol=1e-12)
    assert policy.act(obs).shape == (12,)
    # 20 ms steps: trot's 0.5-s stride advances p by 0.04, wrapping at 1.
    assert policy.advance_clock(0.9, "trot") == pytest.approx(0.94)
    assert policy.advance_clock(0.98, "trot") == pytest.approx(0.02)
    with pytest.raises(ValueError, match="gait 'bound'"):
        policy.advance_clock(0.0, "bound")
    # An export that lists the clock without its rates is refused, naming the field.
    del desc["clock"]
    with pytest.raises(export_format.ExportError, match=r"clock\.stride_period_s"):
        NumpyPolicy(desc, dict(np.load(tmp_path / export_format.POLICY_NPZ)), "bad-export")


def test_native_mujoco_keeps_the_clock_from_zero(tmp_path):
    """sim2sim / play: the native loop starts the clock at 0 and advances it each control step."""
    from omnimimic_jax.policy.native import NativeSim

    _clock_export(tmp_path, seed=1)
    sim = NativeSim(NumpyPolicy.load(tmp_path))
    np.testing.assert_allclose(sim.observation([0.5, 0.0, 0.0], "pronk")[45:47], [0.0, 1.0], atol=1e-12)
    for _ in range(3):
        assert np.all(np.isfinite(sim.control_step([0.5, 0.0, 0.0], "pronk")))
    assert sim.cycle_progress == pytest.approx(3 * 0.02 / 0.49)
    sim.reset()
    assert sim.cycle_progress == 0.0


def test_the_full_method_trains_and_exports_with_it(bank_dir, tmp_path):
    """4 envs, one iteration, the mirror loss on: the actor has 51 inputs, the iteration runs finite, and
    the export carries each gait's stride period from the run's own tables."""
    from omnimimic_jax.experiment.run import build_trainer, export_policy

    cfg = configs.requested(
        "trot_pace_canter_pronk", ["learner.ppo.mirror_coef=0.1"], num_envs=4, bank_dir=str(bank_dir)
    )
    trainer = build_trainer(cfg)
    state = trainer.init(jax.random.PRNGKey(0))
    assert state.env_state.obs.shape == (4, 51) and state.actor_stats.mean.shape == (51,)
    state, metrics = trainer.train_iteration(state)
    assert int(state.iteration) == 1 and np.isfinite(float(metrics.mirror_loss))
    export_policy(state, cfg, tmp_path, "test")
    policy = NumpyPolicy.load(tmp_path)
    expected = stride_periods(trainer.env.tables, cfg.env.control_dt)
    assert policy.stride_periods == pytest.approx(expected)
    assert 0.2 < policy.stride_periods["trot"] < 1.0  # a dog's stride, in seconds
