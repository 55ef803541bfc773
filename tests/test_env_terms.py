"""Reward terms, guidance torque, DOCE and schedules against hand-computed numbers (no simulation)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from omnimimic_jax.env import config, doce, guidance, rewards, schedules
from omnimimic_jax.env.state import Progress


def test_style_terms():
    q_ref = jnp.zeros(12)
    assert rewards.joint_imitation(q_ref + 0.1, q_ref) == pytest.approx(np.exp(-1.0), rel=1e-6)
    feet = jnp.zeros((4, 3))
    # 12 coordinates off by 0.02 m: sum of squares 12 x 4e-4 = 4.8e-3 -> exp(-0.48).
    assert rewards.feet_imitation(feet + 0.02, feet) == pytest.approx(np.exp(-0.48), rel=1e-6)
    q = jnp.array([1.0, 0.0, 0.0, 0.0])
    assert rewards.orientation_imitation(q, -q) == pytest.approx(1.0)  # q and -q: the same rotation
    tilted = jnp.array([np.cos(0.1), np.sin(0.1), 0.0, 0.0])
    err = (1 - np.cos(0.1)) ** 2 + np.sin(0.1) ** 2
    assert rewards.orientation_imitation(tilted, q) == pytest.approx(np.exp(-err / 0.5), rel=1e-6)


def test_physics_error_terms():
    c = jnp.array([1, 1, 0, 0])
    assert rewards.contact_error(c, jnp.array([1, 0, 0, 1])) == pytest.approx(0.5)
    share = jnp.array([0.5, 0.5, 0.0, 0.0])
    assert rewards.load_share_error(share, jnp.array([0.25, 0.25, 0.25, 0.25])) == pytest.approx(0.0625)
    assert rewards.total_force_error(160.0, 150.0, 100.0) == pytest.approx(0.01)
    f = jnp.zeros((4, 3)).at[0, 2].set(10.0)
    stance = jnp.array([1.0, 1.0, 0.0, 0.0])
    # Foot 0 off by 10 N (0.1 of F_norm 100 N): 0.01 over 2 stance feet -> 0.005.
    assert rewards.foot_force_error(f, jnp.zeros((4, 3)), stance, 100.0) == pytest.approx(0.005)
    assert rewards.foot_force_error(f, jnp.zeros((4, 3)), jnp.zeros(4), 100.0) == 0.0
    imp = jnp.zeros((4, 3)).at[1].set([0.0, 0.0, 2.0])
    assert rewards.impulse_error(imp, jnp.zeros((4, 3)), jnp.array([0.0, 1.0, 0, 0]), 4.0) == pytest.approx(
        0.25
    )
    assert rewards.contact_change_error(jnp.array([1, 0, 0, -1]), jnp.array([1, 0, 0, 0])) == pytest.approx(
        0.25
    )


def test_physics_reward_equation_4():
    errors = rewards.PhysicsErrors(*[jnp.asarray(v) for v in (0.25, 0.05, 0.0, 0.1, 0.0, 0.0)])
    sigma = jnp.array([0.25, 0.05, 0.1, 0.1, 0.25, 0.5])
    beta = jnp.array([0.55, 0.08, 0.04, 0.08, 0.25, 0.02])
    masks = jnp.array([1.0, 1.0, 1.0, 1.0, 0.0, 0.0])  # no touchdown window, no contact change
    value, r = rewards.physics_reward(errors, masks, beta, sigma, lam=0.2925, rho=0.5, g_cmd=0.8, chi=0.9)
    np.testing.assert_allclose(r, np.exp(-np.array([1.0, 1.0, 0.0, 1.0, 0.0, 0.0])), rtol=1e-6)
    mixed = (0.55 * np.exp(-1) + 0.08 * np.exp(-1) + 0.04 * 1.0 + 0.08 * np.exp(-1)) / (
        0.55 + 0.08 + 0.04 + 0.08
    )
    assert value == pytest.approx(0.2925 * 0.5 * 0.8 * 0.9 * mixed, rel=1e-6)
    zero, _ = rewards.physics_reward(errors, jnp.zeros(6), beta, sigma, 0.2925, 1.0, 1.0, 1.0)
    assert zero == 0.0  # all masks off: epsilon guard, no division by zero


def test_task_terms():
    assert rewards.lin_vel_tracking(jnp.array([1.0, 0.0]), jnp.array([0.5, 0.0])) == pytest.approx(
        np.exp(-1.0)
    )
    # Two-scale kernel, sigma 0.25 and 1.0 at a 1 m/s error: (e^-4 + e^-1) / 2; 1 on the command; and the
    # paper's single kernel exactly when the wide one is off.
    c, v = jnp.array([0.5, 1.0]), jnp.array([0.5, 0.0])
    assert float(rewards.lin_vel_tracking(c, v, 0.25, 1.0)) == pytest.approx((np.exp(-4) + np.exp(-1)) / 2)
    assert float(rewards.lin_vel_tracking(c, c, 0.25, 1.0)) == 1.0
    assert float(rewards.lin_vel_tracking(c, v, 0.25, 0.0)) == float(rewards.lin_vel_tracking(c, v, 0.25))
    slope = jax.grad(lambda vy, w: rewards.lin_vel_tracking(c, jnp.array([0.5, vy]), 0.25, w))
    # d/dvy at a 1 m/s error: 8 e^-4 = 0.147 (sharp); (8 e^-4 + 2 e^-1) / 2 = 0.441 (two-scale)
    assert float(slope(0.0, 0.0)) == pytest.approx(8 * np.exp(-4), rel=1e-5)
    assert float(slope(0.0, 1.0)) == pytest.approx((8 * np.exp(-4) + 2 * np.exp(-1)) / 2, rel=1e-5)
    assert rewards.ang_vel_tracking(1.0, 0.5) == pytest.approx(np.exp(-1.0))
    assert rewards.height_error(0.3, 0.25) == pytest.approx(0.0025)
    assert rewards.ang_vel_xy(jnp.array([1.0, 2.0, 5.0])) == pytest.approx(5.0)
    assert rewards.torque_magnitude(jnp.full(12, 2.0)) == pytest.approx(48.0)
    assert rewards.joint_acceleration(jnp.ones(12), jnp.zeros(12), 0.02) == pytest.approx(12 * 2500.0)
    assert rewards.action_rate(jnp.ones(12), jnp.zeros(12)) == pytest.approx(12.0)
    vel = jnp.array([[1.0, 0.0], [0.0, 2.0], [3.0, 0.0], [0.0, 0.0]])
    slip = rewards.feet_slip(jnp.array([1, 0, 0, 0], bool), jnp.array([0, 1, 0, 0], bool), vel)
    assert slip == pytest.approx(1.0 + 4.0)  # foot 2 (3 m/s) is in swing now and before
    assert rewards.impact_reduction(jnp.array([1.0, 2.0, 0, 0]), jnp.zeros(4)) == pytest.approx(-(1.0 + 2.0))


def test_guidance_torque_equations_2_and_3():
    w = config.GuidanceConfig()  # Table I's weights
    kd = 0.5
    qdot_ref = jnp.full(12, 2.0)
    tau_comp, tau_seed = jnp.full(12, 10.0), jnp.full(12, 20.0)
    feedback = jnp.full(12, 5.0)
    dtau = guidance.physical_residual(w, kd, qdot_ref, 1.0, 0.75, tau_comp, tau_seed, feedback)
    # 0.12 * 0.5 * 2 + [0.016 * 0.75 * 10 + 0.004 * 0.25 * 20] + 0.03 * 5 = 0.12 + 0.14 + 0.15
    np.testing.assert_allclose(dtau, 0.41, rtol=1e-6)
    masked = guidance.physical_residual(w, kd, qdot_ref, 0.0, 0.75, tau_comp, tau_seed, feedback)
    np.testing.assert_allclose(masked, 0.27, rtol=1e-6)  # b_t = 0 drops the label prior
    q, q_ref = jnp.zeros(12), jnp.full(12, 0.1)
    tau = guidance.guidance_torque(w, d_t=0.5, alpha=0.8, gate=0.5, kp=20.0, q_ref=q_ref, q=q, dtau_phy=dtau)
    np.testing.assert_allclose(tau, 0.5 * (20 * 0.1 + 0.8 * 0.5 * 0.41), rtol=1e-6)
    # Only the residual is clipped, to 5 % of the effort limits (1.185 N m hip, 1.7775 N m calf).
    big = guidance.guidance_torque(w, 1.0, 1.0, 1.0, 20.0, q_ref, q, jnp.full(12, 100.0))
    np.testing.assert_allclose(big[:3], [2.0 + 1.185, 2.0 + 1.185, 2.0 + 1.7775], rtol=1e-6)


def test_force_feedback_and_gate():
    jac = jnp.zeros((4, 3, 12)).at[0, 2, 2].set(0.2)  # FL calf moves the FL contact point in z
    f_ref = jnp.zeros((4, 3)).at[0, 2].set(50.0)
    eta = jnp.array([1.0, 1.0, 1.0, 1.0])
    fb = guidance.force_feedback(jac, f_ref, jnp.zeros((4, 3)), eta)
    np.testing.assert_allclose(fb, np.eye(12)[2] * 10.0)  # J^T (f_ref - f) = 0.2 x 50
    assert (
        float(jnp.abs(guidance.force_feedback(jac, f_ref, f_ref, eta)).max()) == 0.0
    )  # vanishes when matched
    g_cmd = guidance.command_compatibility(jnp.array([1.0, 0, 0]), jnp.array([0.5, 0, 0]), jnp.full(3, 0.5))
    assert g_cmd == pytest.approx(np.exp(-1.0 / 3.0))
    assert (
        guidance.guidance_gate(
            1.0, stable_support=1.0, near_touchdown=1.0, ref_in_contact=0.0, stable_weight=1.0
        )
        == 0.0
    )
    assert guidance.guidance_gate(0.5, 0.0, 1.0, 1.0, 1.0) == pytest.approx(0.5)
    assert guidance.guidance_gate(0.5, 1.0, 0.0, 1.0, 0.6) == pytest.approx(0.3)


def test_command_weight():
    # 1 - k (1 - g): k = 0 leaves a term as it is (the paper), k = 1 scales it by g, k = 0.5 halfway.
    assert float(guidance.command_weight(0.2, 0.0)) == 1.0
    assert float(guidance.command_weight(0.2, 1.0)) == pytest.approx(0.2)
    assert float(guidance.command_weight(0.2, 0.5)) == pytest.approx(0.6)
    # Sideways 1 m/s from a reference at (0.8, 0, 0), tolerances 0.5: g_cmd = exp(-(2^2) / 3) = 0.264.
    g_cmd = guidance.command_compatibility(jnp.array([0.8, 1.0, 0]), jnp.array([0.8, 0, 0]), jnp.full(3, 0.5))
    assert float(guidance.command_weight(g_cmd, 1.0)) == pytest.approx(np.exp(-4.0 / 3.0), rel=1e-6)


def test_doce_at_p0_is_the_reference_command():
    ref = jnp.array([0.8, 0.13, -0.05])
    out = doce.doce_command(jax.random.PRNGKey(0), ref, 1, 1, 0.0)
    np.testing.assert_array_equal(np.asarray(out), np.asarray(ref))
    rev = doce.doce_command(jax.random.PRNGKey(1), -ref, -1, 1, 0.0)
    np.testing.assert_array_equal(np.asarray(rev), np.asarray(-ref))


def test_doce_at_p1_covers_the_box_with_independent_signs():
    keys = jax.random.split(jax.random.PRNGKey(2), 40_000)
    ref = jnp.array([0.8, 0.1, 0.0])
    for s_x, s_r in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
        draw = jax.vmap(doce.doce_command, in_axes=(0, None, None, None, None))
        c = np.asarray(draw(keys, ref * jnp.array([s_x, s_r, s_r]), s_x, s_r, 1.0))
        vx, vy, wz = c.T
        assert np.all(s_x * vx >= 0) and np.abs(vx).max() <= 2.0  # v_x <- s_x |v_x|
        assert np.mean(np.abs(vx)) == pytest.approx(1.0, abs=0.02)  # |U(-2, 2)| has mean 1
        assert vy.min() < -1.95 and vy.max() > 1.95 and np.abs(wz).max() <= 1.5 and wz.min() < -1.45
        for sy in (-1, 1):
            for sw in (-1, 1):
                share = np.mean((np.sign(vy) == sy) & (np.sign(wz) == sw))
                assert share == pytest.approx(0.25, abs=0.01)  # lateral and yaw signs independent
        assert np.corrcoef(vy, wz)[0, 1] == pytest.approx(0.0, abs=0.02)
    half = np.asarray(jax.vmap(lambda k: doce.doce_command(k, ref, 1, 1, 0.5))(keys))
    assert half[:, 1].mean() == pytest.approx(0.05, abs=0.01)  # (1 - p) c^E + p E[S c_max xi]


def test_uniform_sampler_shares_the_signature():
    keys = jax.random.split(jax.random.PRNGKey(3), 20_000)
    c = np.asarray(jax.vmap(lambda k: doce.uniform_command(k, jnp.zeros(3), 1, 1, 0.0))(keys))
    np.testing.assert_allclose(c.mean(axis=0), 0.0, atol=0.03)
    np.testing.assert_allclose(c.std(axis=0), np.array([2.0, 2.0, 1.5]) / np.sqrt(3), rtol=0.02)


def test_gated_expansion_advances_only_the_clips_that_keep_up():
    counts = jnp.array([[10.0, 10.0], [4.0, 7.0], [0.0, 0.0], [3.0, 3.0]])
    gains = jnp.array([[0.9, 0.69], [0.7, 0.2], [-0.1, 0.0], [1.2, 0.5]])
    # tau 0.7: trot forward (0.9) and pace forward (0.7, on the gate) and pronk forward (1.2) advance.
    np.testing.assert_array_equal(
        np.asarray(doce.gated_expansion(counts, gains, 0.7)),
        [[11.0, 10.0], [5.0, 7.0], [0.0, 0.0], [4.0, 3.0]],
    )
    # tau 0 (the paper): every count advances, whatever the gain, so each stays the iteration count.
    np.testing.assert_array_equal(
        np.asarray(doce.gated_expansion(counts, gains, 0.0)), np.asarray(counts) + 1
    )
    # p = min(e / I_c, 1) per gait and direction; by default e is the iteration for all of them.
    progress = Progress.at(1500.0, 36_000.0)
    np.testing.assert_array_equal(np.asarray(progress.expansion), np.full((4, 2), 1500.0, np.float32))
    env_config = config.EnvConfig()
    sched = jax.jit(schedules.at, static_argnums=0)(env_config, progress)  # both in one compiled program
    np.testing.assert_array_equal(np.asarray(sched.expansion_p), np.full((4, 2), float(sched.curriculum_p)))
    gated = schedules.at(env_config, Progress.at(1500.0, 36_000.0, jnp.array([[500.0, 3000.0]] * 4)))
    np.testing.assert_allclose(np.asarray(gated.expansion_p), [[0.25, 1.0]] * 4)
    assert float(gated.curriculum_p) == pytest.approx(0.75)  # the logged p stays the iteration's


def test_schedules():
    assert schedules.half_cosine_decay(0.0, 0.0, 2000.0) == 1.0
    assert schedules.half_cosine_decay(1000.0, 0.0, 2000.0) == pytest.approx(0.5)
    assert schedules.half_cosine_decay(2500.0, 0.0, 2000.0) == 0.0
    assert schedules.half_cosine_ramp(500.0, 700.0, 2000.0) == 0.0
    assert schedules.half_cosine_ramp(1350.0, 700.0, 2000.0) == pytest.approx(0.5)
    assert schedules.half_cosine_ramp(2100.0, 700.0, 2000.0) == 1.0
    assert schedules.exponential_decay(100.0 * 200.0) == pytest.approx(0.998**200, rel=1e-5)
    # a floor of 0.3 under a 0.99 decay: 0.3 + 0.7 x 0.99^240 at 24,000 control steps; 1 at the start
    assert schedules.exponential_decay(24_000.0, 0.99, 100.0, 0.3) == pytest.approx(
        0.3 + 0.7 * 0.99**240, rel=1e-5
    )
    assert schedules.exponential_decay(0.0, 0.99, 100.0, 0.3) == pytest.approx(1.0)
    assert schedules.exponential_decay(1e7, 0.99, 100.0, 0.3) == pytest.approx(0.3)
    assert schedules.linear_progress(3000.0, 2000.0) == 1.0


def test_domain_randomization_ranges_and_nominal():
    from omnimimic_jax.env import config, randomize

    cfg = config.DomainRandomizationConfig()
    d = jax.vmap(lambda k: randomize.sample_domain(k, cfg))(jax.random.split(jax.random.PRNGKey(0), 4000))
    f = np.asarray(d.friction)
    assert f.min() >= 0.3 and f.max() <= 1.25 and f.mean() == pytest.approx(0.775, abs=0.02)
    m = np.asarray(d.added_mass)
    assert m.min() >= -1.0 and m.max() <= 2.0 and m.mean() == pytest.approx(0.5, abs=0.05)
    assert np.abs(np.asarray(d.com_offset)).max(axis=0) == pytest.approx([0.05, 0.03, 0.03], abs=1e-3)
    assert np.asarray(d.kp_factor).min() >= 0.9 and np.asarray(d.kd_factor).max() <= 1.1
    assert np.abs(np.asarray(d.motor_offset)).max() <= 0.035
    off = randomize.sample_domain(jax.random.PRNGKey(1), config.DomainRandomizationConfig(enabled=False))
    assert (
        float(off.friction) == 1.0
        and float(off.added_mass) == 0.0
        and float(jnp.abs(off.motor_offset).max()) == 0
    )
    ev = config.evaluation_config(config.EnvConfig())
    assert not ev.guidance.enabled and not ev.domain.enabled and ev.noise.level == 0.0


def test_terms_are_scaled_by_name():
    """Each named term times the RewardScales field of the same name and dt, whatever the fields' order."""
    from omnimimic_jax.env.state import StyleTerms, TaskTerms

    scales = config.RewardScales()
    raw = TaskTerms(*[jnp.asarray(float(k + 1)) for k in range(9)])  # 1, 2, ..., 9 in field order
    out = rewards.scaled(raw, scales, 0.02)
    assert float(out.lin_vel_tracking) == pytest.approx(2.0 * 0.02 * 1.0)
    assert float(out.height) == pytest.approx(-10.0 * 0.02 * 3.0)
    assert float(out.impact_reduction) == pytest.approx(2.5e-3 * 0.02 * 9.0)
    style = rewards.scaled(StyleTerms(*[jnp.asarray(1.0)] * 4), scales, 0.02)
    assert float(style.joint_imitation) == pytest.approx(3.5 * 0.02) and float(
        style.physics
    ) == pytest.approx(0.02)


def test_load_shares():
    from omnimimic_jax.env.go2 import load_shares

    fz = jnp.array([100.0, 50.0, 50.0, 0.0])
    np.testing.assert_allclose(load_shares(fz, fz.sum(), 15.0), [0.5, 0.25, 0.25, 0.0])
    light = jnp.array([3.0, 2.0, 0.0, 0.0])  # 5 N < 5 % of 15 kg x 9.81 = 7.4 N: unloaded
    np.testing.assert_array_equal(load_shares(light, light.sum(), 15.0), 0.0)
