"""The AMP discriminator: losses and reward against hand-computed values, the replay buffer, reference
sampling, and the AMP baseline's training iteration on the CPU."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from experiments import configs
from omnimimic_jax.core.observation import MOTION_FEATURE_SIZE, motion_features
from omnimimic_jax.experiment import run as run_lib
from omnimimic_jax.learn import amp
from omnimimic_jax.learn.checkpoint import RunCheckpoints


def test_lsgan_loss_by_hand():
    d_ref, d_pol = jnp.array([1.0, 0.0]), jnp.array([-1.0, 1.0])
    # E_M (D-1)^2 = (0 + 1) / 2 = 0.5; E_pi (D+1)^2 = (0 + 4) / 2 = 2.
    assert float(amp.lsgan_loss(d_ref, d_pol)) == pytest.approx(2.5)
    # A zero weight drops the second policy sample: (0) / 1 = 0.
    assert float(amp.lsgan_loss(d_ref, d_pol, jnp.array([1.0, 0.0]))) == pytest.approx(0.5)


def test_gradient_penalty_of_a_linear_score_is_its_squared_weight_norm():
    w, v = jnp.array([1.0, 2.0, -2.0]), jnp.array([5.0, 0.0, 0.0, 0.0])

    def score(x, z):
        return jnp.dot(w, x) + jnp.dot(v, z)  # the code's weight v is not penalized

    x = jax.random.normal(jax.random.PRNGKey(0), (7, 3))
    z = jnp.tile(jnp.eye(4)[0], (7, 1))
    assert float(amp.gradient_penalty(score, x, z)) == pytest.approx(9.0)  # 1 + 4 + 4
    # A quadratic score s = |x|^2 has gradient 2x: E ||2x||^2 over two samples.
    x2 = jnp.array([[1.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    quad = amp.gradient_penalty(lambda x, z: jnp.sum(x**2), x2, z[:2])
    assert float(quad) == pytest.approx((4.0 + 36.0) / 2)


def test_style_reward_by_hand():
    d = jnp.array([1.0, -1.0, 0.0, 3.0, -3.0, 2.0])
    np.testing.assert_allclose(np.asarray(amp.style_reward(d)), [1.0, 0.0, 0.75, 0.0, 0.0, 0.75])


def test_discriminator_loss_combines_lsgan_and_half_weighted_penalty():
    w = jnp.array([0.5, -1.0, 0.0, 0.0, 0.0, 0.0])  # 2 features + 4 code entries

    def apply(params, x):
        return x @ params["w"]

    e_x, e_z = jnp.array([[2.0, 0.0]]), jnp.array([[1.0, 0.0, 0.0, 0.0]])
    p_x, p_z = jnp.array([[0.0, 1.0]]), jnp.array([[0.0, 1.0, 0.0, 0.0]])
    total, parts = amp.discriminator_loss(apply, {"w": w}, e_x, e_z, p_x, p_z, w_gp=10.0)
    # D_ref = 1.0 -> 0; D_pol = -1.0 -> 0; gp = 0.25 + 1 = 1.25; total = 0 + 5 * 1.25.
    assert float(parts.d_expert) == pytest.approx(1.0) and float(parts.d_policy) == pytest.approx(-1.0)
    assert float(parts.lsgan) == pytest.approx(0.0)
    assert float(parts.gradient_penalty) == pytest.approx(1.25)
    assert float(total) == pytest.approx(6.25)


def test_replay_buffer_wraps_and_samples_only_written_slots():
    buf = amp.empty_buffer(rollouts=2, rollout_size=3)
    ones = jnp.ones((3, MOTION_FEATURE_SIZE))
    buf = amp.insert(buf, 1 * ones, 1 * ones, jnp.zeros((3, 4)), jnp.ones(3))
    s, _, _, valid = amp.sample_buffer(buf, jax.random.PRNGKey(0), 200)
    assert np.all(np.asarray(s) == 1.0) and np.all(np.asarray(valid) == 1.0)  # never an unwritten slot
    buf = amp.insert(buf, 2 * ones, 2 * ones, jnp.zeros((3, 4)), jnp.array([1.0, 0.0, 1.0]))
    buf = amp.insert(buf, 3 * ones, 3 * ones, jnp.zeros((3, 4)), jnp.ones(3))  # overwrites rollout 1
    assert int(buf.rollouts) == 3
    np.testing.assert_array_equal(np.asarray(buf.s[:, 0]), [3, 3, 3, 2, 2, 2])
    np.testing.assert_array_equal(np.asarray(buf.valid), [1, 1, 1, 1, 0, 1])
    s, _, _, _ = amp.sample_buffer(buf, jax.random.PRNGKey(1), 400)
    assert set(np.unique(np.asarray(s[:, 0]))) == {2.0, 3.0}
    with pytest.raises(ValueError, match="does not fit"):
        amp.insert(buf, ones[:2], ones[:2], jnp.zeros((2, 4)), jnp.ones(2))


def test_reference_sampling_stays_in_clip_and_conditions():
    g, c, n, f = 2, 4, 6, MOTION_FEATURE_SIZE
    feats = jnp.arange(g * c * n, dtype=jnp.float32).reshape(g, c, n, 1) * jnp.ones(f)
    ref = amp.ReferenceTransitions(
        features=feats,
        num_frames=jnp.array([6, 4], dtype=jnp.int32),
        gait_code=jnp.array([2, 0], dtype=jnp.int32),
        conditions=jnp.array([0, 1], dtype=jnp.int32),
    )
    s, s_next, code = amp.sample_reference(ref, jax.random.PRNGKey(3), 2000)
    flat = np.asarray(s[:, 0]).astype(int)
    gait, cond, frame = flat // (c * n), (flat // n) % c, flat % n
    assert set(np.unique(cond)) == {0, 1}  # conditions 2, 3 are never drawn
    assert frame[gait == 0].max() == 4 and frame[gait == 1].max() == 2  # up to N - 2
    np.testing.assert_array_equal(np.asarray(s_next[:, 0]), np.asarray(s[:, 0]) + 1)  # the next frame
    np.testing.assert_array_equal(np.argmax(np.asarray(code), -1), np.where(gait == 0, 2, 0))


def test_motion_features_layout_by_hand():
    qpos = np.zeros(19)
    qpos[2], qpos[3] = 0.3, 1.0  # height, identity orientation
    qpos[7:] = np.arange(12) * 0.1
    qvel = np.zeros(18)
    qvel[0:3] = [1.0, -0.5, 0.2]  # world = base frame here
    qvel[3:6] = [0.0, 0.0, 2.0]
    qvel[6:] = 10.0
    feats = motion_features(qpos, qvel, np.full(12, 0.2))
    assert feats.shape == (MOTION_FEATURE_SIZE,) == (46,)
    np.testing.assert_allclose(feats[:12], np.arange(12) * 0.1)
    np.testing.assert_allclose(feats[12:24], 0.5)  # joint velocity x 0.05
    np.testing.assert_allclose(feats[24:27], [1.0, -0.5, 0.2])
    np.testing.assert_allclose(feats[27:30], [0.0, 0.0, 0.5])  # angular velocity x 0.25
    np.testing.assert_allclose(feats[30:34], [0.3, 0.0, 0.0, -1.0])  # height, projected gravity
    # Yawed by 90 degrees: the world velocity (1, 0, 0) is (0, -1, 0) in the base frame.
    qpos[3:7] = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]
    qvel[0:3] = [1.0, 0.0, 0.0]
    np.testing.assert_allclose(motion_features(qpos, qvel, np.zeros(12))[24:27], [0.0, -1.0, 0.0], atol=1e-12)


def test_amp_baseline_iteration_uses_the_discriminator_score(tmp_path, bank_dir):
    cfg = configs.get("amp_baseline")
    assert cfg.learner.style_reward == "amp" and not cfg.env.guidance.enabled and cfg.iterations == 10_000
    cfg = dataclasses.replace(
        cfg,
        num_envs=4,
        bank_dir=str(bank_dir),
        learner=dataclasses.replace(cfg.learner, amp=dataclasses.replace(cfg.learner.amp, hidden=(32, 16))),
    )
    trainer = run_lib.build_trainer(cfg)
    state0 = trainer.init(jax.random.PRNGKey(0))
    d0 = jax.device_get(state0.amp.params)
    state1, metrics = trainer.train_iteration(state0)
    # The style group's reward is the discriminator's reward of this rollout, bounded by scale * dt.
    dt = cfg.env.control_dt
    bound = cfg.learner.amp.reward_scale * dt
    assert 0.0 <= float(metrics.style_reward) <= bound
    assert float(metrics.style_reward) == pytest.approx(bound * float(metrics.amp.style_score), rel=1e-4)
    assert int(state1.amp.buffer.rollouts) == 1 and float(state1.amp.buffer.valid.sum()) == 4 * 24
    moved = [
        np.abs(np.asarray(a) - np.asarray(b)).max()
        for a, b in zip(jax.tree.leaves(d0), jax.tree.leaves(state1.amp.params), strict=True)
    ]
    assert max(moved) > 0  # the discriminator trained
    assert np.isfinite(float(metrics.amp.loss)) and float(metrics.amp.gradient_penalty) >= 0
    # The discriminator (parameters, optimizer, buffer) is checkpointed with the rest of the state.
    ckpt = RunCheckpoints(tmp_path / "ckpt")
    ckpt.save(1, state1, configs.to_dict(cfg), force=True)
    ckpt.wait()
    restored, _ = ckpt.restore(trainer.init(jax.random.PRNGKey(1)))
    for a, b in zip(jax.tree.leaves(state1.amp), jax.tree.leaves(restored.amp), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    ckpt.close()
