"""MuJoCo and Pinocchio, built from the same MJCF, agree; reflected states have reflected dynamics."""

import mujoco
import numpy as np
import pytest

from omnimimic_jax.core import reflection, robot

NUM_STATES = 24
REL_TOL = 1e-8


def _random_state(rng):
    qpos = np.zeros(robot.NQ)
    qpos[:3] = rng.normal(size=3) * [1.0, 1.0, 0.2] + [0, 0, 0.3]
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    qpos[7:] = rng.uniform(robot.JOINT_LOWER, robot.JOINT_UPPER)
    qvel = rng.normal(size=robot.NV) * np.concatenate([[1.0] * 6, [5.0] * 12])
    return qpos, qvel


def _rel(a, b):
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-12))


@pytest.fixture(scope="module")
def mj():
    m = mujoco.MjModel.from_xml_path(str(robot.ROBOT_XML))
    return m, mujoco.MjData(m)


def test_engines_agree_on_mass_bias_feet_and_jacobians(mj, dynamics):
    m, d = mj
    assert dynamics.total_mass == pytest.approx(m.body_mass.sum(), rel=1e-12)
    rng = np.random.default_rng(0)
    worst = dict(M=0.0, bias=0.0, feet=0.0, jac=0.0)
    for _ in range(NUM_STATES):
        qpos, qvel = _random_state(rng)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
        mass_mj = np.zeros((robot.NV, robot.NV))
        mujoco.mj_fullM(m, d, mass_mj)
        mass, bias = dynamics.mass_and_bias(qpos, qvel)
        feet = dynamics.foot_positions(qpos)
        jacs = dynamics.foot_jacobians(qpos)
        worst["M"] = max(worst["M"], _rel(mass, mass_mj))
        worst["bias"] = max(worst["bias"], _rel(bias, d.qfrc_bias))
        for j, site in enumerate(robot.FOOT_SITES):
            sid = m.site(site).id
            jac_mj = np.zeros((3, robot.NV))
            mujoco.mj_jacSite(m, d, jac_mj, None, sid)
            worst["feet"] = max(worst["feet"], _rel(feet[j], d.site_xpos[sid]))
            worst["jac"] = max(worst["jac"], _rel(jacs[j], jac_mj))
        np.testing.assert_allclose(dynamics.passive_force(qvel), d.qfrc_passive, atol=1e-12)
    assert max(worst.values()) < REL_TOL, worst


def test_contact_point_jacobian(mj, dynamics):
    """Jacobian of the sphere's lowest point = MuJoCo's mj_jac at that world point."""
    m, d = mj
    rng = np.random.default_rng(1)
    offset = np.array([0.0, 0.0, -robot.FOOT_RADIUS])
    for _ in range(5):
        qpos, _ = _random_state(rng)
        d.qpos[:] = qpos
        mujoco.mj_forward(m, d)
        jacs = dynamics.foot_jacobians(qpos, offset_world=offset)
        for j, site in enumerate(robot.FOOT_SITES):
            point = d.site_xpos[m.site(site).id] + offset
            jac_mj = np.zeros((3, robot.NV))
            mujoco.mj_jac(m, d, jac_mj, None, point, m.site_bodyid[m.site(site).id])
            assert _rel(jacs[j], jac_mj) < REL_TOL


def test_reflected_state_has_reflected_dynamics(dynamics):
    g = reflection.reflection_matrix()
    rng = np.random.default_rng(2)
    for _ in range(NUM_STATES):
        qpos, qvel = _random_state(rng)
        mass, bias = dynamics.mass_and_bias(qpos, qvel)
        mass_r, bias_r = dynamics.mass_and_bias(reflection.reflect_qpos(qpos), reflection.reflect_qvel(qvel))
        assert _rel(mass_r, g @ mass @ g) < 1e-12
        assert _rel(bias_r, g @ bias) < 1e-12
        np.testing.assert_allclose(
            dynamics.passive_force(reflection.reflect_qvel(qvel)),
            reflection.reflect_qvel(dynamics.passive_force(qvel)),
            atol=1e-14,
        )
        feet_r = dynamics.foot_positions(reflection.reflect_qpos(qpos))
        np.testing.assert_allclose(
            feet_r, reflection.reflect_feet_vectors(dynamics.foot_positions(qpos)), atol=1e-14
        )
        jac_r = dynamics.foot_jacobians(reflection.reflect_qpos(qpos))
        np.testing.assert_allclose(
            jac_r, reflection.reflect_foot_jacobians(dynamics.foot_jacobians(qpos)), atol=1e-13
        )


def test_model_hash_is_stable(dynamics):
    assert dynamics.model_hash() == dynamics.model_hash()
    assert len(dynamics.model_hash()) == 64
