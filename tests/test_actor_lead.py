"""The actor's optional reference lead s_r (``env.actor_reference_lead``, not in the paper: #48): its place
in the observation, its reflection, the env that builds it from the reference condition, and the
deployment actor that takes it (+1 by default), against hand-computed values."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from experiments import configs, model_card
from omnimimic_jax.core import observation, robot
from omnimimic_jax.env.go2 import CONDITION_SIGNS
from omnimimic_jax.learn import networks
from omnimimic_jax.policy import export_format
from omnimimic_jax.policy.deploy import NumpyPolicy

RAW = [np.zeros(3), [1.0, 0.0, 0.0, 0.0], *[np.zeros(12)] * 3, [1.0, 0.5, 0.2], [0, 0, 1, 0]]


def test_it_sits_after_the_clock_before_the_gait_code_and_flips_in_the_mirror():
    terms = observation.actor_obs_terms(clip_clock=True, reference_lead=True)
    assert [t.name for t in terms][-3:] == ["clip_clock", "reference_lead", "gait_one_hot"]
    assert sum(t.size for t in terms) == 52 and observation.term_slice("reference_lead", terms) == slice(
        47, 48
    )
    alone = observation.actor_obs_terms(reference_lead=True)
    assert observation.term_slice("reference_lead", alone) == slice(45, 46)
    obs = np.concatenate(
        observation.actor_terms(*map(np.asarray, RAW), cycle_progress=0.25, reference_lead=-1)
    )
    assert obs.shape == (52,)
    np.testing.assert_allclose(obs[45:47], [1.0, 0.0], atol=1e-12)  # the clock at p = 1/4
    assert obs[47] == -1.0
    np.testing.assert_array_equal(obs[48:], [0, 0, 1, 0])
    # The mirror image of the reflected reference is the clip as recorded: s_r flips with the lateral
    # command (2 x 0.5 -> -1) and the yaw rate (0.25 x 0.2 -> -0.05); the clock stays; twice is the identity.
    mirrored = observation.reflect_observation(obs, terms)
    assert mirrored[47] == 1.0
    np.testing.assert_allclose(mirrored[42:47], [2.0, -1.0, -0.05, 1.0, 0.0], atol=1e-12)
    np.testing.assert_array_equal(observation.reflect_observation(mirrored, terms), obs)
    # JAX arrays (the env) give the same entry, in the gait code's dtype.
    as_jax = observation.actor_terms(*map(jnp.asarray, RAW), reference_lead=jnp.int32(-1))
    assert as_jax[-2].shape == (1,) and as_jax[-2].dtype == as_jax[-1].dtype and float(as_jax[-2][0]) == -1.0


def test_the_env_observes_the_sign_of_each_envs_reference_condition(trot_env):
    """All four conditions sampled (the default mask), noise off: entry 45 is s_r of each env's
    reference condition (+1 forward and reversed, -1 reflected and reversed-reflected)."""
    cfg = dataclasses.replace(trot_env["config"], actor_reference_lead=True)
    env, reset, _ = trot_env["with_config"](
        dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise, level=0.0))
    )
    assert env.actor_obs_size == 50 and [t.name for t in env.actor_obs_terms][-2] == "reference_lead"
    seen = set()
    for seed in range(6):
        state = reset(trot_env["params"], jax.random.split(jax.random.PRNGKey(seed), 4))
        conditions = np.asarray(state.ref.condition)
        leads = np.asarray(state.obs[:, 45])
        np.testing.assert_array_equal(leads, [CONDITION_SIGNS[c][1] for c in conditions])
        np.testing.assert_allclose(np.asarray(state.obs[:, 46:]), np.asarray(state.critic_obs[:, 45:49]))
        seen |= set(leads.tolist())
    assert seen == {1.0, -1.0}


def _lead_export(directory) -> dict:
    """An export of trot_pace_canter_pronk_reference_lead (untrained SMP actor) in ``directory``; its
    description."""
    cfg = configs.get("trot_pace_canter_pronk_reference_lead")
    periods = {"trot": 0.5, "pace": 0.47, "canter": 0.32, "pronk": 0.49}
    desc = export_format.policy_description(configs.to_dict(cfg), 1, "test", periods)
    params = networks.make_actor("smp").init(jax.random.PRNGKey(0), jnp.zeros((1, 52)))
    export_format.write_export(directory, params, np.zeros(52), np.ones(52), np.zeros(12), desc)
    return desc


def test_the_deployment_actor_takes_the_clips_lead_unless_told_the_mirror(tmp_path):
    cfg = configs.get("trot_pace_canter_pronk_reference_lead")
    assert cfg.env.actor_reference_lead and cfg.env.actor_clip_clock  # on the full method's clock
    desc = _lead_export(tmp_path)
    assert desc["observation"]["size"] == 52
    assert desc["observation"]["terms"][-2]["name"] == "reference_lead"
    assert "reference lead s_r" in model_card.observation_contents(desc)
    policy = NumpyPolicy.load(tmp_path)
    sensed = (np.zeros(3), [1.0, 0.0, 0.0, 0.0], policy.default_joint_pos, np.zeros(12), np.zeros(12))
    own = policy.observation(*sensed, [0.5, 0.0, 0.0], "canter", cycle_progress=0.0)
    other = policy.observation(*sensed, [0.5, 0.0, 0.0], "canter", cycle_progress=0.0, reference_lead=-1)
    assert own[47] == 1.0 and other[47] == -1.0
    np.testing.assert_array_equal(np.delete(own, 47), np.delete(other, 47))
    assert policy.act(own).shape == (12,)
    with pytest.raises(ValueError, match=r"reference_lead is 0\.5, expected \+1"):
        policy.observation(*sensed, [0.5, 0.0, 0.0], "canter", cycle_progress=0.0, reference_lead=0.5)


def test_a_policy_without_the_lead_refuses_the_mirror_it_cannot_see():
    """The shipped policy (no ``reference_lead`` term, 51 entries) takes the default +1 and refuses -1
    instead of dropping it, which would play the clip's own lead while the caller asked for its mirror."""
    shipped = NumpyPolicy.load(robot.ASSET_DIR.parent / "policies" / "trot_pace_canter_pronk")
    assert not shipped.sees_lead
    sensed = (np.zeros(3), [1.0, 0.0, 0.0, 0.0], shipped.default_joint_pos, np.zeros(12), np.zeros(12))
    assert shipped.observation(*sensed, [0.5, 0.0, 0.0], "canter", cycle_progress=0.0).shape == (51,)
    with pytest.raises(ValueError, match=r"reference_lead is -1.*no term 'reference_lead'"):
        shipped.observation(*sensed, [0.5, 0.0, 0.0], "canter", cycle_progress=0.0, reference_lead=-1)


def test_native_mujoco_observes_the_lead_it_is_given(tmp_path):
    """sim2sim / play: NativeSim's reference_lead (+1 unless set) is the observation's s_r entry."""
    from omnimimic_jax.policy.native import NativeSim

    _lead_export(tmp_path)
    sim = NativeSim(NumpyPolicy.load(tmp_path))
    assert sim.observation([0.5, 0.0, 0.0], "canter")[47] == 1.0
    sim.reference_lead = -1.0
    assert sim.observation([0.5, 0.0, 0.0], "canter")[47] == -1.0
    assert np.all(np.isfinite(sim.control_step([0.5, 0.0, 0.0], "canter")))
