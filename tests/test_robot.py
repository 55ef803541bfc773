"""The constants of omnimimic_jax.core.robot match the MJCF, and the MJCF is what the issue asks for."""

import mujoco
import numpy as np
import pytest

from omnimimic_jax.core import reflection, robot


@pytest.fixture(scope="module")
def scene():
    return mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))


def _joint_ids(m):
    return [m.joint(name).id for name in robot.JOINT_NAMES]


def test_joint_order_limits_and_actuators(scene):
    m = scene
    assert m.nq == robot.NQ and m.nv == robot.NV and m.nu == robot.NUM_JOINTS
    # Joint i of robot.JOINT_NAMES is qpos[7 + i] and qvel[6 + i].
    for i, jid in enumerate(_joint_ids(m)):
        assert m.jnt_qposadr[jid] == 7 + i
        assert m.jnt_dofadr[jid] == 6 + i
    ranges = np.array([m.jnt_range[j] for j in _joint_ids(m)])
    np.testing.assert_allclose(ranges[:, 0], robot.JOINT_LOWER)
    np.testing.assert_allclose(ranges[:, 1], robot.JOINT_UPPER)
    # Plain torque motors, in joint order, gear 1, force-limited by the effort limits.
    for i, name in enumerate(robot.JOINT_NAMES):
        assert m.actuator_trnid[i, 0] == m.joint(name).id
        assert m.actuator_gainprm[i, 0] == 1.0 and m.actuator_biastype[i] == 0
        assert m.actuator_ctrlrange[i, 1] == pytest.approx(robot.EFFORT_LIMIT[i])
    assert robot.mean_effort_limit() == pytest.approx((23.7 + 23.7 + 35.55) / 3)


def test_timing_and_defaults(scene):
    assert scene.opt.timestep == robot.PHYSICS_DT == 0.005
    assert robot.SUBSTEPS * robot.PHYSICS_DT == pytest.approx(robot.CONTROL_DT)
    assert robot.KP == 20.0 and robot.KD == 0.5 and robot.ACTION_SCALE == 0.25
    # Default pose within limits and mirror-symmetric.
    assert np.all(robot.DEFAULT_JOINT_POS > robot.JOINT_LOWER)
    assert np.all(robot.DEFAULT_JOINT_POS < robot.JOINT_UPPER)
    np.testing.assert_array_equal(reflection.reflect_joints(robot.DEFAULT_JOINT_POS), robot.DEFAULT_JOINT_POS)
    home = scene.key("home").qpos
    np.testing.assert_allclose(home[7:], robot.DEFAULT_JOINT_POS)
    assert home[2] == pytest.approx(robot.DEFAULT_BASE_HEIGHT)
    assert robot.mean_effort_limit() > 0


def test_only_foot_spheres_collide_with_the_floor(scene):
    m = scene
    floor = m.geom("floor").id
    feet = {m.geom(name).id for name in robot.FOOT_SITES}
    for leg in robot.FOOT_SITES:
        g = m.geom(leg)
        assert g.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE and g.size[0] == robot.FOOT_RADIUS

    def collides(a, b):
        return bool(m.geom_contype[a] & m.geom_conaffinity[b]) or bool(
            m.geom_contype[b] & m.geom_conaffinity[a]
        )

    pairs = {(a, b) for a in range(m.ngeom) for b in range(a + 1, m.ngeom) if collides(a, b)}
    assert pairs == {tuple(sorted((floor, f))) for f in feet}
    # Sites for the feet (at the sphere centres) and the IMU exist.
    for leg in robot.FOOT_SITES:
        np.testing.assert_allclose(m.site(leg).pos, m.geom(leg).pos)
    assert m.site(robot.IMU_SITE).id >= 0


def test_failure_geometry_is_the_models(scene):
    """The base box of robot.BASE_HALF_EXTENTS is the base body's box geom, and each hip body exists: the
    failure check (robot.failure_flags) measures these, since only the feet collide with the floor."""
    m = scene
    base = m.body(robot.BASE_BODY).id
    boxes = [
        g for g in range(m.ngeom) if m.geom_bodyid[g] == base and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
    ]
    assert len(boxes) == 1
    np.testing.assert_allclose(m.geom_size[boxes[0]], robot.BASE_HALF_EXTENTS)
    np.testing.assert_allclose(m.geom_pos[boxes[0]], 0.0)
    assert [m.body(name).name for name in robot.HIP_BODIES] == ["FL_hip", "FR_hip", "RL_hip", "RR_hip"]


def test_model_is_exactly_mirror_symmetric(scene):
    m = scene
    base = m.body(robot.BASE_BODY)
    assert base.ipos[1] == 0.0
    # Full inertia of the base in its body frame: I_xy = I_yz = 0.
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, base.iquat)
    rot = rot.reshape(3, 3)
    inertia = rot @ np.diag(base.inertia) @ rot.T
    assert abs(inertia[0, 1]) < 1e-15 and abs(inertia[1, 2]) < 1e-15
    mirror = np.diag([1.0, -1.0, 1.0])
    for front in ("F", "R"):
        for part in ("hip", "thigh", "calf", "foot"):
            left, right = m.body(f"{front}L_{part}"), m.body(f"{front}R_{part}")
            assert left.mass[0] == right.mass[0]
            np.testing.assert_array_equal(left.pos * [1, -1, 1], right.pos)
            np.testing.assert_array_equal(left.ipos * [1, -1, 1], right.ipos)
            i_left, i_right = (_body_inertia(b) for b in (left, right))
            np.testing.assert_allclose(mirror @ i_left @ mirror, i_right, atol=1e-15)
    for i, j in enumerate(reflection.JOINT_PERMUTATION):
        a, b = 6 + i, 6 + j
        assert m.dof_armature[a] == m.dof_armature[b]
        assert m.dof_damping[a] == m.dof_damping[b]
        assert m.dof_frictionloss[a] == m.dof_frictionloss[b] == 0.0


def _body_inertia(body):
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, body.iquat)
    rot = rot.reshape(3, 3)
    return rot @ np.diag(body.inertia) @ rot.T


def test_total_mass_matches_the_urdf(scene):
    # base 6.921 + 4 x (hip 0.678 + thigh 1.152 + calf 0.154 + foot 0.04) kg
    assert scene.body_mass.sum() == pytest.approx(6.921 + 4 * (0.678 + 1.152 + 0.154 + 0.04), abs=1e-12)
