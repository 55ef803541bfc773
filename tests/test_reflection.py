import numpy as np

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
