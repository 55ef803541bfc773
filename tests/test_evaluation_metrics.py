"""Evaluation metrics against hand-computed values, and the reference-aligned record on the env."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from omnimimic_jax.core import frames
from omnimimic_jax.env import batch, go2
from omnimimic_jax.env.state import Reference
from omnimimic_jax.evaluation import metrics
from omnimimic_jax.evaluation.reference_protocol import (
    TrackingRecord,
    evaluate_reference_tracking,
    reference_tracking_config,
    scores,
    start_frames,
    tracking_record,
)
from omnimimic_jax.evaluation.rollout import evaluation_params


def test_alive_mask_ends_at_the_first_done():
    done = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0], [1, 0, 0]])
    np.testing.assert_array_equal(metrics.alive_mask(done), [[1, 1, 0], [0, 1, 0], [0, 0, 0], [0, 0, 0]])


def test_masked_rmse_pools_components():
    sq = np.array([[[1.0, 3.0]], [[5.0, 7.0]]])  # [T=2, B=1, 2 components]
    assert np.isclose(metrics.masked_rmse(sq, np.array([[1.0], [0.0]])), np.sqrt(2.0))
    assert np.isclose(metrics.masked_rmse(sq, np.ones((2, 1))), 2.0)
    assert np.isnan(metrics.masked_rmse(sq, np.zeros((2, 1))))


def test_directions_then_gaits():
    values = {"trot": {"forward": 1.0, "backward": 3.0}, "pace": {"forward": 6.0, "backward": 2.0}}
    assert metrics.mean_directions_then_gaits(values) == 3.0  # (2 + 4) / 2, not (1 + 3 + 6 + 2) / 4 by luck
    values["pace"]["sideways"] = 7.0  # a gait's directions are averaged first: (2 + 5) / 2
    assert metrics.mean_directions_then_gaits(values) == 3.5


def test_agreement_estimated_from_a_sample_of_a_grid():
    c_max = np.array([2.0, 2.0, 1.5])
    # One gait, 2 commands sampled of 4: vx RMSE 1 and 0.5 -> mean 0.75, agreement 100 (1 - 0.75 / 2);
    # std (ddof 1) 0.3536, / sqrt(2) = 0.25, x sqrt(1 - 2 / 4) = 0.1768 m/s -> 100 x 0.1768 / 2 points.
    mse = np.array([[[1.0, 0.0, 0.0], [0.25, 0.0, 0.0]]])
    est = metrics.sampled_agreement(mse, c_max, population=4)
    np.testing.assert_allclose(est["per_gait"], [[62.5, 100.0, 100.0]])
    np.testing.assert_allclose(est["per_gait_se"], [[8.8388, 0.0, 0.0]], atol=1e-4)
    np.testing.assert_allclose(est["all_gaits"], [62.5, 100.0, 100.0])
    # The whole grid as the sample: grid_agreement's numbers, with no error.
    two = np.array([[[0.04, 1.0, 0.0], [0.16, 0.0, 0.25]], [[0.12, 0.0, 1.125], [0.16, 4.0, 0.25]]])
    whole = metrics.sampled_agreement(two, c_max, population=2)
    per_gait, all_gaits = metrics.grid_agreement(two, c_max)
    np.testing.assert_allclose(whole["per_gait"], per_gait)
    np.testing.assert_allclose(whole["all_gaits"], all_gaits)
    assert not whole["all_gaits_se"].any() and not whole["per_gait_se"].any()
    with pytest.raises(ValueError, match="a sample of 2 commands of 1"):
        metrics.sampled_agreement(two, c_max, population=1)


def test_a_sampled_estimate_decides_a_bar_only_outside_its_interval():
    assert metrics.meets_at_least(88.0, 0.5, 86.0) is True  # 87.0 .. 89.0
    assert metrics.meets_at_least(80.4, 0.5, 86.0) is False  # 79.4 .. 81.4
    assert metrics.meets_at_least(86.4, 0.5, 86.0) is None  # 85.4 .. 87.4 holds the bar
    assert (
        metrics.meets_at_least(86.0, 0.0, 86.0) is True and metrics.meets_at_least(85.9, 0.0, 86.0) is False
    )


def test_axis_agreement_and_pooling_over_gaits():
    c_max = np.array([2.0, 2.0, 1.5])
    np.testing.assert_allclose(metrics.axis_agreement([0.2, 2.5, 0.75], c_max), [90.0, 0.0, 50.0])
    # Two gaits x two commands: per-command axis MSEs.
    mse = np.array(
        [
            [[0.04, 1.0, 0.0], [0.16, 0.0, 0.25]],  # trot
            [[0.12, 0.0, 1.125], [0.16, 4.0, 0.25]],  # pace
        ]
    )
    per_gait, all_gaits = metrics.grid_agreement(mse, c_max)
    # trot: axis RMSE per command (0.2, 1, 0), (0.4, 0, 0.5) -> mean (0.3, 0.5, 0.25)
    np.testing.assert_allclose(per_gait[0], 100 * (1 - np.array([0.3, 0.5, 0.25]) / c_max))
    # all gaits: pooled per command (0.08, 0.5, 0.5625), (0.16, 2, 0.25) -> roots averaged over commands
    pooled = (np.sqrt([0.08, 0.5, 0.5625]) + np.sqrt([0.16, 2.0, 0.25])) / 2
    np.testing.assert_allclose(all_gaits, 100 * np.clip(1 - pooled / c_max, 0, 1))


def test_scores_count_only_steps_before_termination():
    t, b = 3, 1
    q = np.stack([np.full((b, 12), 0.01), np.full((b, 12), 0.04), np.full((b, 12), 9.0)])
    support = np.zeros((t, b, 4))
    support[0, 0, :2] = 1.0
    td_window = np.zeros((t, b, 4))
    td_window[1, 0, 3] = 1.0
    # Force and impulse errors along one axis only: the RMSE pools x, y, z as samples, so a foot's
    # squared error 75 N^2 in z (x, y exact) scores sqrt(75 / 3) = 5 N, not its Euclidean sqrt(75).
    force_sq = np.zeros((t, b, 4, 3))
    force_sq[..., 2] = 75.0
    td_sq = np.zeros((t, b, 4, 3))
    td_sq[..., 0] = 0.75
    rec = TrackingRecord(
        q=q,
        h=np.array([[0.0], [0.0004], [1.0]]),
        x_ee=np.full((t, b, 4, 3), 0.0009),
        cmd=np.zeros((t, b, 3)),
        force=force_sq,
        load=np.full((t, b, 4), 0.01),
        support=support,
        td=td_sq,
        td_window=td_window,
        done=np.array([[0.0], [0.0], [1.0]]),
    )
    s = scores(rec)
    assert np.isclose(s["q"], np.sqrt(0.025)) and np.isclose(s["h"], np.sqrt(0.0002))
    assert np.isclose(s["x_ee"], 0.03) and np.isclose(s["force"], 5.0) and np.isclose(s["td"], 0.5)
    assert np.isclose(s["alive_fraction"], 2 / 3)
    assert np.isclose(scores(rec, steps=1)["q"], 0.1)
    np.testing.assert_array_equal(start_frames(400, 4), [0, 100, 200, 300])


def test_tracking_record_is_zero_on_the_reference_state(trot_env):
    env = go2.Go2Env(reference_tracking_config(trot_env["config"]), trot_env["tables"])
    zeros = jnp.zeros(2, jnp.int32)
    refs = Reference(gait=zeros, condition=zeros + jnp.array([0, 1]), frame=zeros + jnp.array([30, 200]))
    keys = jax.random.split(jax.random.PRNGKey(0), 2)
    state = batch.batched_reset_to(env)(evaluation_params(2), keys, refs, None)
    ref_cmd = np.asarray(trot_env["tables"].command)[0, [0, 1], [30, 200]]
    np.testing.assert_allclose(np.asarray(state.command), ref_cmd)  # the reference's own command
    r = tracking_record(env, state, state)
    np.testing.assert_allclose(np.asarray(r.q), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(r.h), 0.0, atol=1e-12)
    # Force reads the step-mean force: equal to the label it scores zero, whatever the step-end sample.
    idx = (zeros, jnp.array([0, 1]), jnp.array([30, 200]))
    yaw = frames.quat_yaw(state.data.qpos[:, 3:7])[:, None]
    label_world = frames.heading_to_world(trot_env["tables"].force_heading[idx], yaw)
    nxt = state.replace(
        foot_force_step_mean=label_world, foot_force=label_world + jnp.array([30.0, 0.0, 50.0])
    )
    np.testing.assert_allclose(np.asarray(tracking_record(env, state, nxt).force), 0.0, atol=1e-6)
    # Without step means the same record reads the step-end force, 30 N off in world x and 50 N in z:
    # per heading-frame axis, x^2 + y^2 = 900 N^2 (a yaw rotation mixes them) and z^2 = 2500 N^2.
    step_end = go2.Go2Env(dataclasses.replace(env.config, step_mean_foot_force=False), trot_env["tables"])
    force_sq = np.asarray(tracking_record(step_end, state, nxt).force)
    assert force_sq.shape == (2, 4, 3)
    np.testing.assert_allclose(force_sq[..., :2].sum(-1), 900.0, rtol=1e-4)
    np.testing.assert_allclose(force_sq[..., 2], 2500.0, rtol=1e-5)
    with pytest.raises(ValueError, match="step-mean foot forces"):
        evaluate_reference_tracking(step_end, None)


def test_marginal_agreement_averages_the_other_axes():
    # One gait, commands on a 2 x 1 x 1 grid: vx in {-1, 1}; per-axis MSEs chosen by hand.
    commands = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    mse = np.array([[[0.04, 0.0, 0.0], [0.16, 0.0, 0.0], [0.36, 1.0, 0.0]]])
    curves = metrics.marginal_agreement(mse, commands, np.array([2.0, 2.0, 1.5]))
    assert curves[0]["values"] == [-1.0, 1.0]
    # vx = 1: RMSEs 0.4 and 0.6 averaged -> 0.5 -> 75 %; vx = -1: 0.2 -> 90 %
    np.testing.assert_allclose(curves[0]["agreement"], [90.0, 75.0])
    np.testing.assert_allclose(curves[1]["agreement"], [100.0, 50.0])  # vy = 0: (0 + 0) / 2; vy = 1: 1
