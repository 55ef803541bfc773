"""Behaviours of the env and the learner that no other test pins down (#49): the three failures, each
alone; a time-out's bootstrap value; observation noise and pushes in their configured ranges and
independent across envs; domain randomization reaching the MJX model; PPO's shuffle keeping every
sample's fields together. Hand-computed where a number is asserted; CPU, 4 envs."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from omnimimic_jax.core import frames, robot, settings
from omnimimic_jax.core.observation import ACTOR_OBS_TERMS
from omnimimic_jax.env import batch, config, go2
from omnimimic_jax.env.state import DomainParams, EnvParams
from omnimimic_jax.learn import ppo
from omnimimic_jax.learn.trainer import shuffle_minibatches

EPISODE = config.EpisodeConfig()  # base 0.005 m, hips 0.05 m, tilt cos -0.5


def _rot_x(angle: float) -> jnp.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return jnp.asarray([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@pytest.mark.parametrize(
    "base_z, rot, hips, expected",
    [
        (0.30, _rot_x(0.0), [0.30] * 4, (False, False, False)),  # standing
        # Base origin 0.06 m up, level: its lowest corner at 0.06 - 0.057 = 0.003 m < 0.005 m.
        (0.06, _rot_x(0.0), [0.30] * 4, (True, False, False)),
        (0.063, _rot_x(0.0), [0.30] * 4, (False, False, False)),  # 0.006 m: above the threshold
        (0.30, _rot_x(0.0), [0.30, 0.30, 0.30, 0.04], (False, True, False)),  # one hip at 4 cm
        # Rolled 70 deg: projected gravity z = -cos 70 = -0.342 > -0.5; high up, so no corner is low.
        (1.00, _rot_x(np.deg2rad(70)), [1.0] * 4, (False, False, True)),
        (1.00, _rot_x(np.deg2rad(55)), [1.0] * 4, (False, False, False)),  # -cos 55 = -0.574
    ],
)
def test_each_failure_alone(base_z, rot, hips, expected):
    flags = go2.failure_flags(jnp.asarray(base_z), rot, jnp.asarray(hips), EPISODE)
    assert tuple(bool(f) for f in flags) == expected
    # The same function on NumPy arrays (native MuJoCo's loop), at EpisodeConfig's default thresholds.
    flags = robot.failure_flags(np.float64(base_z), np.asarray(rot), np.asarray(hips))
    assert tuple(bool(f) for f in flags) == expected and isinstance(flags[0], np.bool_)


def test_a_deep_crouch_that_clears_the_floor_is_not_a_fall():
    # The shipped canter's launch from standing (native MuJoCo, command (1, 0, 0)): base origin 0.101 m,
    # level, hips at 0.074 m: lowest corner 0.101 - 0.057 = 0.044 m > 0.005, hips > 0.05: no failure
    # (native MuJoCo's old check, base origin below 0.12 m, counted it as a fall).
    flags = robot.failure_flags(np.float64(0.101), np.eye(3), np.full(4, 0.074))
    assert not any(flags)
    assert EPISODE.base_height_min == robot.BASE_CONTACT_HEIGHT and EPISODE.tilt_cos_max == robot.TILT_COS_MAX


def test_failure_corners_follow_the_rotation():
    # Rolled 90 deg the box's half width (0.04675 m) points down: 0.05 m up leaves 0.0033 m below it.
    flags = go2.failure_flags(jnp.asarray(0.05), _rot_x(np.pi / 2), jnp.asarray([0.3] * 4), EPISODE)
    assert bool(flags[0]) and bool(flags[2])
    flags = go2.failure_flags(jnp.asarray(0.06), _rot_x(np.pi / 2), jnp.asarray([0.3] * 4), EPISODE)
    assert not bool(flags[0])


@pytest.fixture(scope="module")
def traced_env(trot_env):
    """The trot env's batched reset and step jitted with the settings as a traced argument, so one
    compile serves every setting these tests change (max_steps, pushes, noise)."""
    env = trot_env["env"]
    reset = jax.jit(batch.batched_reset(env))
    step = jax.jit(batch.batched_step(env))

    def params(**changes):
        cfg = env.config
        for path, value in changes.items():
            section, field = path.split(".")
            cfg = dataclasses.replace(
                cfg, **{section: dataclasses.replace(getattr(cfg, section), **{field: value})}
            )
        return trot_env["params"].replace(settings=settings.as_arrays(cfg), tables=env.tables)

    return env, reset, step, params


def test_a_time_out_keeps_the_cut_off_states_critic_observation(traced_env):
    """At a time-out the env resets, and ``terminal_critic_obs`` is the critic observation of the state
    the episode was cut in, which the rollout hands to GAE as V(s_T): the same observation a run without
    the time-out reaches (same keys, same physics)."""
    _, reset, step, params = traced_env
    short, long = params(**{"episode.max_steps": 3}), params()
    state = reset(short, jax.random.split(jax.random.PRNGKey(3), 4))
    actions = jnp.zeros((4, 12))
    a = b = state
    for _ in range(3):
        a, b = step(short, a, actions), step(long, b, actions)
    np.testing.assert_array_equal(np.asarray(a.truncated), 1.0)
    np.testing.assert_array_equal(np.asarray(b.done), 0.0)
    np.testing.assert_allclose(np.asarray(a.terminal_critic_obs), np.asarray(b.critic_obs), atol=1e-5)
    assert not np.allclose(np.asarray(a.critic_obs), np.asarray(b.critic_obs), atol=1e-3)  # it reset
    np.testing.assert_array_equal(np.asarray(a.episode_step), 0)


def test_pushes_set_the_base_velocity_within_their_ranges(traced_env):
    _, reset, step, params = traced_env
    p = params(**{"domain.push_lin_vel": 0.3, "domain.push_ang_vel": 0.2, "domain.push_interval": 5})
    keys = jax.random.split(jax.random.PRNGKey(4), 4)
    state = reset(p, keys).replace(episode_step=jnp.full(4, 4, dtype=jnp.int32))  # step 5: a push
    pushed = step(p, state, jnp.zeros((4, 12)))
    quiet = step(params(**{"domain.push_interval": 0}), state, jnp.zeros((4, 12)))
    v = np.asarray(pushed.data.qvel)
    assert np.abs(v[:, :2]).max() <= 0.3 and np.abs(v[:, 3:6]).max() <= 0.2
    assert len({round(float(x), 6) for x in v[:, 0]}) == 4  # each env its own draw
    assert not np.allclose(v, np.asarray(quiet.data.qvel))


def test_observation_noise_is_uniform_within_its_scales_and_independent(traced_env):
    env, reset, _, params = traced_env
    noisy, clean = params(), params(**{"noise.level": 0.0})
    state = reset(clean, jax.random.split(jax.random.PRNGKey(5), 4))
    keys = jax.random.split(jax.random.PRNGKey(6), 2000)

    def observe(p, key):
        obs, critic = env._observe(p.settings, p.tables, jax.tree.map(lambda x: x[0], state), key)
        return obs, critic

    obs = jax.jit(jax.vmap(observe, in_axes=(None, 0)))(noisy, keys)[0]
    base, critic = jax.jit(observe)(clean, keys[0])
    delta = np.asarray(obs) - np.asarray(base)
    n = env.config.noise
    start = 0
    for term, level in zip(
        ACTOR_OBS_TERMS[:4], [n.ang_vel, n.gravity, n.joint_pos, n.joint_vel], strict=True
    ):
        bound = level * np.asarray(term.scale, dtype=np.float64) * np.ones(term.size)
        d = delta[:, start : start + term.size]
        assert np.all(np.abs(d) <= bound * (1 + 1e-5)), term.name
        assert np.abs(d).max(axis=0) == pytest.approx(bound, rel=0.02), term.name  # uniform up to the bound
        start += term.size
    np.testing.assert_allclose(delta[:, start:], 0.0, atol=1e-6)  # last action, command, gait: exact
    corr = np.corrcoef(delta[:, :start].T)
    assert np.abs(corr[~np.eye(start, dtype=bool)]).max() < 0.1  # independent entries
    # The critic sees no noise.
    _, critic_noisy = jax.jit(observe)(noisy, keys[0])
    np.testing.assert_array_equal(np.asarray(critic_noisy), np.asarray(critic))


def test_domain_randomization_reaches_the_model(trot_env):
    env = trot_env["env"]
    domain = DomainParams(
        friction=jnp.asarray(0.4),
        added_mass=jnp.asarray(1.5),
        com_offset=jnp.asarray([0.02, -0.01, 0.005]),
        kp_factor=jnp.asarray(1.0),
        kd_factor=jnp.asarray(1.0),
        motor_offset=jnp.zeros(12),
    )
    model = env._domain_model(domain)
    np.testing.assert_allclose(np.asarray(model.geom_friction[env.foot_geoms, 0]), 0.4)
    assert float(model.geom_friction[env.floor_geom, 0]) == pytest.approx(0.4)
    nominal = env.model
    assert float(model.body_mass[env.base_body]) == pytest.approx(
        float(nominal.body_mass[env.base_body]) + 1.5
    )
    np.testing.assert_allclose(
        np.asarray(model.body_ipos[env.base_body]),
        np.asarray(nominal.body_ipos[env.base_body]) + np.array([0.02, -0.01, 0.005]),
        atol=1e-7,
    )
    others = np.array([b for b in range(env.mj_model.nbody) if b != env.base_body])
    np.testing.assert_array_equal(np.asarray(model.body_mass[others]), np.asarray(nominal.body_mass[others]))


def test_the_shuffle_keeps_each_samples_fields_together():
    n, minibatches = 24, 4
    i = jnp.arange(n, dtype=jnp.float32)
    data = ppo.Minibatch(
        obs=jnp.tile(i[:, None], (1, 49)),
        critic_obs=jnp.tile(i[:, None] + 0.5, (1, 81)),
        action=jnp.tile(i[:, None] * 2, (1, 12)),
        log_prob=i * 3,
        mean=jnp.tile(i[:, None] * 4, (1, 12)),
        advantage=i * 5,
        values=jnp.stack([i * 6, i * 7]),
        returns=jnp.stack([i * 8, i * 9]),
    )
    perm = jax.random.permutation(jax.random.PRNGKey(0), n)
    mb = shuffle_minibatches(data, perm, minibatches, n // minibatches)
    idx = np.asarray(mb.obs[..., 0])  # [M, size]: the original index of every sample
    assert sorted(idx.ravel().tolist()) == list(range(n))
    np.testing.assert_array_equal(np.asarray(mb.critic_obs[..., 3]), idx + 0.5)
    np.testing.assert_array_equal(np.asarray(mb.action[..., 7]), idx * 2)
    np.testing.assert_array_equal(np.asarray(mb.log_prob), idx * 3)
    np.testing.assert_array_equal(np.asarray(mb.mean[..., 0]), idx * 4)
    np.testing.assert_array_equal(np.asarray(mb.advantage), idx * 5)
    assert mb.values.shape == (minibatches, 2, n // minibatches)
    np.testing.assert_array_equal(np.asarray(mb.values[:, 0]), idx * 6)
    np.testing.assert_array_equal(np.asarray(mb.values[:, 1]), idx * 7)
    np.testing.assert_array_equal(np.asarray(mb.returns[:, 0]), idx * 8)
    np.testing.assert_array_equal(np.asarray(mb.returns[:, 1]), idx * 9)


def test_projected_gravity_is_what_the_tilt_failure_reads():
    rot = _rot_x(np.deg2rad(70))
    quat = jnp.asarray([np.cos(np.deg2rad(35)), np.sin(np.deg2rad(35)), 0.0, 0.0])  # w, x, y, z
    assert float(frames.projected_gravity(quat)[2]) == pytest.approx(-float(rot[2, 2]), abs=1e-6)
    assert isinstance(EnvParams(domain=None, progress=None).settings, type(None))


def test_the_mirror_loss_alone_moves_the_actor_toward_symmetry(trot_env):
    """A zero-advantage update leaves the actor untouched without the mirror loss (the surrogate has no
    gradient) and, with it, lowers (mu(M_o o) - M_a mu(o))^2 on the batch (the update reflects and
    normalizes each minibatch's observations itself; unit statistics here, so normalized = observed)."""
    from omnimimic_jax.core.observation import reflect_observation
    from omnimimic_jax.learn import normalizer
    from omnimimic_jax.learn.trainer import LearnerConfig, Trainer

    n = 96
    key = jax.random.PRNGKey(3)
    obs = jax.random.normal(key, (n, 49)).at[:, 45:].set(jax.nn.one_hot(jnp.arange(n) % 4, 4))
    mirrored_obs = reflect_observation(obs)
    results = {}
    for coef in (0.0, 1.0):
        # A fixed learning rate, so that the KL schedule does not decide how far the step goes.
        cfg = ppo.PPOConfig(mirror_coef=coef, learning_rate=1e-4, lr_min=1e-4, lr_max=1e-4)
        trainer = Trainer(trot_env["env"], LearnerConfig(ppo=cfg), num_envs=4)
        params = trainer.init_params(*jax.random.split(jax.random.PRNGKey(0), 3))
        mean = trainer.actor.apply(params.actor, obs)
        data = ppo.Minibatch(
            obs=obs,
            critic_obs=jnp.zeros((n, 81)),
            action=mean,
            log_prob=jnp.zeros(n),
            mean=mean,
            advantage=jnp.zeros(n),
            values=jnp.zeros((2, n)),
            returns=jnp.zeros((2, n)),
        )
        stats = normalizer.init_stats(49)
        opt = trainer.optimizer.init(params)
        new, _, _, parts, _ = trainer.update(params, opt, jnp.float32(1e-4), data, params.log_std, key, stats)

        def loss(p, actor=trainer.actor):
            return float(ppo.mirror_loss(actor.apply(p.actor, mirrored_obs), actor.apply(p.actor, obs)))

        results[coef] = (params, new, loss(params), loss(new), float(parts.mirror))
    params, new, before, _, reported = results[0.0]
    for old_leaf, new_leaf in zip(jax.tree.leaves(params.actor), jax.tree.leaves(new.actor), strict=True):
        np.testing.assert_array_equal(np.asarray(old_leaf), np.asarray(new_leaf))
    assert reported == 0.0 and before > 1e-5  # a fresh actor is not symmetric (its outputs are small)
    _, _, before_1, after_1, reported_1 = results[1.0]
    assert before_1 == pytest.approx(before)
    assert after_1 < 0.5 * before_1
    assert after_1 < reported_1 < before_1 * 1.0001  # the mean over the update's steps, as it fell
