import numpy as np
import pytest

from omnimimic_jax.core import reflection


def test_joint_map_values():
    q = np.arange(12.0) + 1  # FL(1,2,3) FR(4,5,6) RL(7,8,9) RR(10,11,12)
    np.testing.assert_array_equal(reflection.reflect_joints(q), [-4, 5, 6, -1, 2, 3, -10, 11, 12, -7, 8, 9])


def test_qpos_and_qvel_values():
    qpos = np.concatenate([[1.0, 2.0, 0.3], [0.9, 0.1, 0.2, 0.3], np.arange(12.0)])
    out = reflection.reflect_qpos(qpos)
    np.testing.assert_array_equal(out[:7], [1.0, -2.0, 0.3, 0.9, -0.1, 0.2, -0.3])
    qvel = np.concatenate([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], np.zeros(12)])
    np.testing.assert_array_equal(reflection.reflect_qvel(qvel)[:6], [1, -2, 3, -4, 5, -6])
    np.testing.assert_array_equal(reflection.reflect_command(np.array([1.0, 0.5, 0.2])), [1, -0.5, -0.2])


def test_every_map_is_an_involution_and_g_matches():
    rng = np.random.default_rng(0)
    qpos, qvel = rng.normal(size=19), rng.normal(size=18)
    feet, scalars = rng.normal(size=(7, 4, 3)), rng.normal(size=(7, 4))
    jac = rng.normal(size=(4, 3, 18))
    np.testing.assert_array_equal(reflection.reflect_qpos(reflection.reflect_qpos(qpos)), qpos)
    np.testing.assert_array_equal(reflection.reflect_qvel(reflection.reflect_qvel(qvel)), qvel)
    np.testing.assert_array_equal(
        reflection.reflect_feet_vectors(reflection.reflect_feet_vectors(feet)), feet
    )
    np.testing.assert_array_equal(
        reflection.reflect_feet_scalars(reflection.reflect_feet_scalars(scalars)), scalars
    )
    np.testing.assert_array_equal(
        reflection.reflect_foot_jacobians(reflection.reflect_foot_jacobians(jac)), jac
    )
    g = reflection.reflection_matrix()
    np.testing.assert_array_equal(g @ qvel, reflection.reflect_qvel(qvel))
    np.testing.assert_array_equal(g @ g, np.eye(18))
    np.testing.assert_array_equal(g, g.T)


def test_reflection_works_on_jax_arrays():
    import jax.numpy as jnp

    qpos = jnp.arange(19.0)
    out = reflection.reflect_qpos(qpos)
    np.testing.assert_array_equal(np.asarray(out), reflection.reflect_qpos(np.arange(19.0)))


def _random_state(rng):
    quat = rng.normal(size=4)
    qpos = np.concatenate([rng.normal(size=3), quat / np.linalg.norm(quat), rng.normal(size=12)])
    return qpos, rng.normal(size=18)


def test_the_default_pose_is_its_own_mirror_image():
    from omnimimic_jax.core.robot import DEFAULT_JOINT_POS

    np.testing.assert_array_equal(reflection.reflect_joints(DEFAULT_JOINT_POS), DEFAULT_JOINT_POS)


def test_the_observation_of_the_mirrored_state_is_the_mirrored_observation():
    from omnimimic_jax.core import observation as ob
    from omnimimic_jax.core.robot import DEFAULT_JOINT_POS

    rng = np.random.default_rng(1)
    qpos, qvel = _random_state(rng)
    action, command = rng.normal(size=12), rng.normal(size=3)
    gait = np.eye(4)[2]
    feet = rng.normal(size=(4, 3))

    def actor_obs(qpos, qvel, action, command, feet):
        terms = ob.actor_terms(
            qvel[3:6], qpos[3:7], qpos[7:] - DEFAULT_JOINT_POS, qvel[6:], action, command, gait
        )
        reference = [ob.motion_features(qpos, qvel, feet.reshape(-1)), np.array([0.37])]
        return np.concatenate(terms), np.concatenate(terms + reference)

    obs, with_reference = actor_obs(qpos, qvel, action, command, feet)
    mirrored, mirrored_with_reference = actor_obs(
        reflection.reflect_qpos(qpos),
        reflection.reflect_qvel(qvel),
        reflection.reflect_joints(action),
        reflection.reflect_command(command),
        reflection.reflect_feet_vectors(feet),
    )
    np.testing.assert_allclose(ob.reflect_observation(obs), mirrored, atol=1e-12)
    np.testing.assert_allclose(
        ob.reflect_observation(with_reference, ob.actor_obs_terms(True)), mirrored_with_reference, atol=1e-12
    )
    np.testing.assert_array_equal(ob.reflect_observation(ob.reflect_observation(obs)), obs)
    # Hand values: the command (vx, vy, wz) = (1, 0.5, 0.2) scaled by (2, 2, 0.25) mirrors to (2, -1, -0.05).
    obs[ob.term_slice("command")] = [2.0, 1.0, 0.05]
    np.testing.assert_array_equal(ob.reflect_observation(obs)[ob.term_slice("command")], [2.0, -1.0, -0.05])
    with pytest.raises(ValueError, match="observation of size 48, expected 49"):
        ob.reflect_observation(obs[:48])
