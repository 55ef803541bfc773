"""PPO pieces and the actors against hand-computed numbers."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from omnimimic_jax.core.observation import GAITS
from omnimimic_jax.env.go2 import condition_signs
from omnimimic_jax.learn import gait_metrics, networks, normalizer, ppo


def test_gae_with_a_time_out_and_a_termination():
    # One env, 4 steps; gamma 0.5, lambda 0.5 (easy arithmetic).
    r = jnp.array([[1.0], [1.0], [1.0], [1.0]])
    v = jnp.array([[1.0], [2.0], [3.0], [4.0]])
    # next values: V(s1), V(terminal of step 1, a time-out) = 10, (after termination: ignored), V(s4)=5
    nv = jnp.array([[2.0], [10.0], [99.0], [5.0]])
    done = jnp.array([[0.0], [1.0], [1.0], [0.0]])
    trunc = jnp.array([[0.0], [1.0], [0.0], [0.0]])
    adv, ret = ppo.gae(r, v, nv, done, trunc, gamma=0.5, lam=0.5)
    # deltas: t0: 1 + 0.5*2 - 1 = 1; t1 (time-out, bootstrap 10): 1 + 5 - 2 = 4;
    #         t2 (termination): 1 - 3 = -2; t3: 1 + 2.5 - 4 = -0.5
    # A3 = -0.5; A2 = -2 (done cuts); A1 = 4 (done cuts); A0 = 1 + 0.25 * 4 = 2
    np.testing.assert_allclose(np.asarray(adv[:, 0]), [2.0, 4.0, -2.0, -0.5])
    np.testing.assert_allclose(np.asarray(ret[:, 0]), [3.0, 6.0, 1.0, 3.5])


def test_advantage_normalization_and_weighting():
    a = jnp.array([1.0, 2.0, 3.0, 4.0])
    b = jnp.array([10.0, 10.0, 30.0, 30.0])
    na = ppo.normalize_advantages(a)
    np.testing.assert_allclose(float(na.mean()), 0.0, atol=1e-7)
    np.testing.assert_allclose(float(na.std()), 1.0, rtol=1e-6)
    combined = ppo.combine_advantages([a, b], (0.5, 0.5))
    expected = 0.5 * (a - 2.5) / np.std([1, 2, 3, 4]) + 0.5 * (b - 20.0) / 10.0
    np.testing.assert_allclose(np.asarray(combined), np.asarray(expected), rtol=1e-5)


def test_ppo_loss_on_a_hand_built_batch():
    cfg = ppo.PPOConfig()
    log_std = jnp.zeros(12)
    action = jnp.zeros((2, 12))
    old_mean = jnp.zeros((2, 12))
    old_lp = networks.gaussian_log_prob(old_mean, log_std, action)
    batch = ppo.Minibatch(
        obs=jnp.zeros((2, 49)),
        critic_obs=jnp.zeros((2, 81)),
        action=action,
        log_prob=old_lp + jnp.log(1.5),
        mean=old_mean,
        advantage=jnp.array([1.0, -1.0]),
        values=jnp.zeros((2, 2)),
        returns=jnp.array([[1.0, 1.0], [0.5, 0.5]]),
    )
    # New policy = rollout policy but the stored log-prob was log 1.5 higher: ratio 1/1.5 = 0.667.
    # Sample 0 (A=+1): min(0.667, clip 0.8) = 0.667; sample 1 (A=-1): min(-0.667, -0.8) = -0.8.
    new_values = jnp.array([[0.5, 2.0], [0.5, 0.5]])
    total, parts = ppo.ppo_loss(old_mean, log_std, new_values, batch, cfg)
    assert float(parts.surrogate) == pytest.approx(-(2 / 3 - 0.8) / 2, rel=1e-5)
    # Values: head 0: V=0.5 (old 0, clipped 0.2): max(0.25, 0.64)=0.64; V=2: max(1, 0.64)=1 -> 0.82;
    # head 1: V=0.5, R=0.5: max(0, 0.09) = 0.09 twice -> 0.09; mean over heads 0.455.
    assert float(parts.value) == pytest.approx(0.455, rel=1e-5)
    entropy = 12 * 0.5 * np.log(2 * np.pi * np.e)
    assert float(parts.entropy) == pytest.approx(entropy, rel=1e-6)
    assert float(total) == pytest.approx(float(parts.surrogate) + 0.455 - 0.01 * entropy, rel=1e-5)
    assert float(parts.mirror) == 0.0  # no mirror loss given: no mirror term

    # The mirror loss: sample 0's mean has FL hip +0.24, its mirror image FR hip -0.24; the mirrored
    # observation's mean says FR hip 0 and FL thigh 0.12 (mirror target 0): (0.24^2 + 0.12^2) / (2 x 12).
    mean = jnp.zeros((2, 12)).at[0, 0].set(0.24)
    mirrored = jnp.zeros((2, 12)).at[0, 1].set(0.12)
    expected = (0.24**2 + 0.12**2) / 24
    assert float(ppo.mirror_loss(mirrored, mean)) == pytest.approx(expected, rel=1e-6)
    mirrored_target = jnp.zeros((2, 12)).at[0, 3].set(-0.24)
    assert float(ppo.mirror_loss(mirrored_target, mean)) == 0.0
    cfg = ppo.PPOConfig(mirror_coef=0.1)
    total_m, parts_m = ppo.ppo_loss(mean, log_std, new_values, batch, cfg, ppo.mirror_loss(mirrored, mean))
    base, _ = ppo.ppo_loss(mean, log_std, new_values, batch, cfg)
    assert float(parts_m.mirror) == pytest.approx(expected, rel=1e-6)
    assert float(total_m - base) == pytest.approx(0.1 * expected, rel=1e-4)


def test_adaptive_learning_rate_and_kl():
    cfg = ppo.PPOConfig()
    assert float(ppo.adapt_learning_rate(1e-3, 0.05, cfg)) == pytest.approx(1e-3 / 1.5)
    assert float(ppo.adapt_learning_rate(1e-3, 0.001, cfg)) == pytest.approx(1.5e-3)
    assert float(ppo.adapt_learning_rate(1e-3, 0.01, cfg)) == pytest.approx(1e-3)
    assert float(ppo.adapt_learning_rate(1e-5, 0.5, cfg)) == pytest.approx(1e-5)  # floor
    assert float(ppo.adapt_learning_rate(1e-3, 0.0, cfg)) == pytest.approx(1.5e-3)  # not moved yet
    kl = ppo.gaussian_kl(jnp.zeros((1, 12)), jnp.zeros(12), jnp.full((1, 12), 0.1), jnp.zeros(12))
    assert float(kl) == pytest.approx(12 * 0.01 / 2, rel=1e-6)
    # sigma 1 -> e^0.1 and the mean moved by 0.3 in one dimension, 2 samples alike:
    # log(e^0.1) + (1 + 0.09) / (2 e^0.2) - 1/2 + 11 x (0.1 + 1 / (2 e^0.2) - 1/2) = 0.149227...
    mean_old = jnp.zeros((2, 12))
    kl = ppo.gaussian_kl(mean_old, jnp.zeros(12), mean_old.at[:, 0].set(0.3), jnp.full(12, 0.1))
    expected = 0.1 + 1.09 / (2 * np.exp(0.2)) - 0.5 + 11 * (0.1 + 0.5 / np.exp(0.2) - 0.5)
    assert float(kl) == pytest.approx(expected)
    # An unchanged policy: exactly 0, where the textbook form leaves float32 noise of either sign.
    # (The textbook form gives -3e-8, -3e-8, -1.2e-7 for seeds 1-3: a sign that flipped the first step.)
    for seed in range(4):
        rng = np.random.default_rng(seed)
        log_std = jnp.asarray(rng.normal(-0.5, 0.3, 12), jnp.float32)
        means = jnp.asarray(rng.normal(0.0, 1.0, (64, 12)), jnp.float32)
        assert float(jax.jit(ppo.gaussian_kl)(means, log_std, means, log_std)) == 0.0


def test_parameter_counts_match_the_paper():
    for kind in ("dense", "smp"):
        actor = networks.make_actor(kind)
        params = actor.init(jax.random.PRNGKey(0), jnp.zeros((1, 49)))
        assert networks.count_params(params) == 191_372
    # 49*512+512 + 512*256+256 + 256*128+128 + 128*12+12
    assert 49 * 512 + 512 + 512 * 256 + 256 + 256 * 128 + 128 + 128 * 12 + 12 == 191_372


def test_smp_gate_and_residual_bounds():
    actor = networks.SMPActor()
    obs = jax.random.normal(jax.random.PRNGKey(1), (6, 49)) * 3.0
    params = actor.init(jax.random.PRNGKey(0), obs)
    codes = jnp.eye(4)
    w = actor.apply(params, codes, method=networks.SMPActor.gate_weights)
    np.testing.assert_allclose(np.asarray(w.sum(-1)), 1.0, rtol=1e-6)
    assert np.all(np.argmax(np.asarray(w), axis=-1) == np.arange(4))  # gait k starts on branch k
    assert float(w[0, 0]) == pytest.approx(np.exp(2) / (np.exp(2) + 3), rel=1e-5)
    # Push the residual branches hard: the mixture stays within gamma_r of the shared action.
    big = {
        "params": {
            k: (jax.tree.map(lambda x: x * 50.0, v) if k.startswith("residuals") else v)
            for k, v in params["params"].items()
        }
    }
    r = actor.apply(big, obs[:, :45], method=networks.SMPActor.residual_outputs)
    assert float(jnp.abs(r).max()) <= 1.0
    full = actor.apply(big, obs)
    shared = actor.apply(big, obs, method=lambda m, x: m.shared(x))
    assert float(jnp.abs(full - shared).max()) <= 0.2 + 1e-6


def test_running_normalizer():
    stats = normalizer.init_stats(2)
    rng = np.random.default_rng(0)
    a, b = rng.normal(3.0, 2.0, (500, 2)), rng.normal(3.0, 2.0, (700, 2))
    stats = normalizer.update_stats(normalizer.update_stats(stats, jnp.asarray(a)), jnp.asarray(b))
    both = np.concatenate([a, b])
    np.testing.assert_allclose(np.asarray(stats.mean), both.mean(0), rtol=1e-4)
    np.testing.assert_allclose(np.asarray(stats.var), both.var(0), rtol=1e-3)
    assert float(normalizer.normalize(stats, jnp.full(2, 1e6)).max()) == normalizer.CLIP


def test_per_gait_training_metrics_on_hand_built_rollouts():
    # T = 2 steps of B = 3 envs: envs 0 and 1 trot, env 2 pronk; no env canters or paces.
    code = np.zeros((2, 3, 4), np.float32)
    code[:, :2, 0] = 1.0
    code[:, 2, 3] = 1.0
    c_y = np.array([[1.0, -0.5, 0.0], [0.5, 1.0, 0.0]])
    v_y = np.array([[0.5, -0.5, 0.3], [0.5, 0.0, -0.1]])
    # trot: sum(c v) = 0.5 + 0.25 + 0.25 + 0 = 1.0, sum(c^2) = 1 + 0.25 + 0.25 + 1 = 2.5 -> 0.4;
    # pronk got no lateral command (0, not 0/0); pace and canter have no transitions at all.
    gain = gait_metrics.lateral_gain(jnp.asarray(c_y), jnp.asarray(v_y), jnp.asarray(code))
    np.testing.assert_allclose(np.asarray(gain), [0.4, 0.0, 0.0, 0.0], atol=1e-7)
    err = np.array([[0.2, 0.4, 1.0], [0.6, 0.8, 3.0]])
    np.testing.assert_allclose(
        np.asarray(gait_metrics.gait_means(jnp.asarray(err), jnp.asarray(code))),
        [0.5, 0.0, 0.0, 2.0],
        rtol=1e-6,
    )
    # s_x of the four conditions (forward, reversed, reflected, reversed-reflected), as the trainer reads it.
    np.testing.assert_array_equal(np.asarray(condition_signs(jnp.arange(4)))[:, 0], [1, -1, 1, -1])
    # Env 0 follows a forward clip, env 1 a time-reversed one (step 0) then a reflected forward one.
    s_x = np.array([[1.0, -1.0, 1.0], [1.0, 1.0, -1.0]])
    # Env 2 (pronk) fails at step 1: 1 of its 2 steps; the trot envs never.
    failed = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    # Longitudinal: every env commanded c_x = 1; trot's forward transitions (env 0 twice, env 1 at step 1)
    # move at v_x 1, 0.5, 0.5, its reversed one (env 1, step 0) at 1.
    c_x = np.ones((2, 3))
    v_x = np.array([[1.0, 1.0, 0.0], [0.5, 0.5, 0.0]])
    expansion_p = np.arange(8, dtype=np.float32).reshape(4, 2) / 10
    m = gait_metrics.gait_metrics(
        jnp.stack([c_y, v_y], axis=-1),
        jnp.stack([c_x, v_x], axis=-1),
        jnp.asarray(s_x),
        jnp.asarray(err),
        jnp.asarray(err),
        jnp.asarray(failed),
        jnp.asarray(code),
        jnp.asarray(expansion_p),
    )
    assert float(m.failures_per_1000.pronk) == pytest.approx(500.0) and float(m.failures_per_1000.trot) == 0.0
    assert float(m.lateral_gain.trot) == pytest.approx(0.4) and float(m.lin_vel_error.pronk) == pytest.approx(
        2.0
    )
    # trot forward: (0.5 + 0.25 + 0) / (1 + 0.25 + 1) = 1/3; reversed: only env 1 at step 0, 0.25 / 0.25.
    assert float(m.lateral_gain_forward.trot) == pytest.approx(0.75 / 2.25)
    assert float(m.lateral_gain_reversed.trot) == pytest.approx(1.0)
    assert float(m.lateral_gain_forward.pronk) == 0.0 and float(m.lateral_gain_reversed.pace) == 0.0
    # Planar gain sum(c . v) / sum(|c|^2), trot forward: x 1 + 0.5 + 0.5 = 2 over 3, y 0.75 over 2.25, so
    # 2.75 / 5.25; reversed: (1 + 0.25) / (1 + 0.25) = 1. Pronk: x 0 (it stands), y 0 (no c_y) -> 0 / 2.
    assert float(m.planar_gain_forward.trot) == pytest.approx(2.75 / 5.25)
    assert float(m.planar_gain_reversed.trot) == pytest.approx(1.0)
    assert float(m.planar_gain_forward.pronk) == 0.0 and float(m.planar_gain_reversed.canter) == 0.0
    # The p each gait and direction drew at, passed through; as_array inverts PerGait.of.
    np.testing.assert_allclose(np.asarray(m.expansion_p_forward.as_array()), expansion_p[:, 0])
    np.testing.assert_allclose(np.asarray(m.expansion_p_reversed.as_array()), expansion_p[:, 1])
    # A run's logged row keeps only the gaits it trains (metrics.jsonl has no column for the others).
    row = {"kl": 0.01, "by_gait/lateral_gain/trot": 0.4, "by_gait/lateral_gain/pace": 0.0}
    assert gait_metrics.keep_gaits(row, ("trot", "pronk")) == {"kl": 0.01, "by_gait/lateral_gain/trot": 0.4}
    # One field a gait, in the gait code's order.
    assert tuple(f.name for f in dataclasses.fields(gait_metrics.PerGait)) == GAITS
