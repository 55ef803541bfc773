import mujoco
import numpy as np
import pytest

from omnimimic_jax.core import frames, robot


def _random_quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def test_quaternion_order_round_trip_and_values():
    q_wxyz = np.array([0.1, 0.2, 0.3, 0.9])
    q_xyzw = frames.wxyz_to_xyzw(q_wxyz)
    np.testing.assert_array_equal(q_xyzw, [0.2, 0.3, 0.9, 0.1])
    np.testing.assert_array_equal(frames.xyzw_to_wxyz(q_xyzw), q_wxyz)


def test_rotation_matrix_matches_mujoco_for_non_trivial_rotations():
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = _random_quat(rng)
        expected = np.zeros(9)
        mujoco.mju_quat2Mat(expected, q)
        np.testing.assert_allclose(frames.quat_to_matrix(q), expected.reshape(3, 3), atol=1e-14)


def test_yaw_and_heading_frame():
    # 30 deg yaw, then 20 deg pitch about the body y axis: yaw stays 30 deg.
    yaw, pitch = np.deg2rad(30), np.deg2rad(20)
    q_yaw = np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])
    q_pitch = np.array([np.cos(pitch / 2), 0, np.sin(pitch / 2), 0])
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, q_yaw, q_pitch)
    assert frames.quat_yaw(q) == pytest.approx(yaw, abs=1e-12)
    # A world vector along the heading direction is (1, 0, 0) in the heading frame.
    v_world = np.array([np.cos(yaw), np.sin(yaw), 0.5])
    np.testing.assert_allclose(frames.world_to_heading(v_world, yaw), [1, 0, 0.5], atol=1e-14)
    np.testing.assert_allclose(frames.heading_to_world([1, 0, 0.5], yaw), v_world, atol=1e-14)


def test_canonical_hemisphere_keeps_rotations():
    rng = np.random.default_rng(2)
    q = np.stack([_random_quat(rng) for _ in range(10)])
    q[3] *= -1
    out = frames.canonical_hemisphere(q)
    assert np.all(np.sum(out[1:] * out[:-1], axis=1) >= 0)
    np.testing.assert_allclose(frames.quat_to_matrix(out), frames.quat_to_matrix(q), atol=1e-14)


def test_free_joint_velocity_frames_against_mujoco():
    """Pinocchio's body-frame linear velocity equals MuJoCo's mj_objectVelocity in the body frame."""
    m = mujoco.MjModel.from_xml_path(str(robot.ROBOT_XML))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    for _ in range(5):
        d.qpos[:3] = rng.normal(size=3)
        d.qpos[3:7] = _random_quat(rng)
        d.qpos[7:] = robot.DEFAULT_JOINT_POS
        d.qvel[:] = rng.normal(size=18)
        mujoco.mj_forward(m, d)
        v6 = np.zeros(6)  # (angular, linear) in the body frame, at its origin (XBODY, not the inertial frame)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, m.body("base").id, v6, 1)
        v_pin = frames.qvel_mj_to_pin(d.qpos, d.qvel)
        np.testing.assert_allclose(v_pin[:3], v6[3:], atol=1e-12)
        np.testing.assert_allclose(v_pin[3:6], v6[:3], atol=1e-12)
        np.testing.assert_allclose(frames.qvel_pin_to_mj(d.qpos, v_pin), d.qvel, atol=1e-12)
        q_pin = frames.qpos_mj_to_pin(d.qpos)
        np.testing.assert_array_equal(q_pin[3:7], frames.wxyz_to_xyzw(d.qpos[3:7]))
        np.testing.assert_array_equal(frames.qpos_pin_to_mj(q_pin), d.qpos)


def test_acceleration_offset_is_the_derivative_of_body_velocity():
    """a_pin = T a_mj + c: check by finite differences of v_pin(t) along a free-flight trajectory."""
    m = mujoco.MjModel.from_xml_path(str(robot.ROBOT_XML))
    m.opt.gravity[:] = 0
    d = mujoco.MjData(m)
    d.qpos[3:7] = [0.9, 0.1, -0.3, 0.2]
    d.qpos[3:7] /= np.linalg.norm(d.qpos[3:7])
    d.qpos[7:] = robot.DEFAULT_JOINT_POS  # inside the joint limits: no constraint forces
    d.qvel[:6] = [1.0, -0.5, 0.3, 2.0, -1.0, 0.7]
    mujoco.mj_forward(m, d)
    qpos0, qvel0, qacc0 = d.qpos.copy(), d.qvel.copy(), d.qacc.copy()
    a_pin = frames.qacc_mj_to_pin(qpos0, qvel0, qacc0)
    h = 1e-6
    m.opt.timestep = h
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    mujoco.mj_step(m, d)
    v1 = frames.qvel_mj_to_pin(d.qpos, d.qvel)
    v0 = frames.qvel_mj_to_pin(qpos0, qvel0)
    np.testing.assert_allclose((v1 - v0) / h, a_pin, atol=2e-5)


def test_orientation_helpers_agree_on_numpy_and_jax():
    import jax.numpy as jnp

    rng = np.random.default_rng(4)
    q = np.stack([_random_quat(rng) for _ in range(6)])
    for fn in (frames.quat_to_matrix, frames.quat_yaw, frames.tilt_quat, frames.projected_gravity):
        np.testing.assert_allclose(np.asarray(fn(jnp.asarray(q))), fn(q), atol=1e-6)
    np.testing.assert_allclose(
        np.asarray(frames.quat_mul(jnp.asarray(q[:3]), jnp.asarray(q[3:]))),
        frames.quat_mul(q[:3], q[3:]),
        atol=1e-6,
    )


def test_tilt_yaw_decomposition_and_projected_gravity():
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = _random_quat(rng)
        tilt = frames.tilt_quat(q)
        assert abs(frames.quat_yaw(tilt)) < 1e-12 and tilt[0] >= 0
        recomposed = frames.quat_mul(frames.yaw_quat(frames.quat_yaw(q)), tilt)
        np.testing.assert_allclose(frames.quat_to_matrix(recomposed), frames.quat_to_matrix(q), atol=1e-12)
        expected = np.zeros(3)
        mujoco.mju_rotVecQuat(expected, np.array([0.0, 0.0, -1.0]), np.array([q[0], -q[1], -q[2], -q[3]]))
        np.testing.assert_allclose(frames.projected_gravity(q), expected, atol=1e-12)
