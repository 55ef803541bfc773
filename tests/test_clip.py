"""Clip derivation: differencing scheme, stance schedule, cycle progress, and the real clips."""

import jax
import mujoco
import numpy as np
import pytest

from omnimimic_jax.core import frames, robot
from omnimimic_jax.motion import clip as clip_lib
from omnimimic_jax.motion import csv_format

DT = 0.02


def _analytic_qpos(n=60, omega_body=(0.3, -0.2, 0.8), v_world=(1.0, 0.2, 0.0), amp=0.2, freq=2.0):
    """Base: constant world velocity and constant body angular velocity; joints: sinusoids."""
    t = np.arange(n) * DT
    qpos = np.zeros((n, robot.NQ))
    qpos[:, :3] = np.array([0.0, 0.0, 0.3]) + np.outer(t, v_world)
    q0 = np.array([0.96, 0.1, 0.2, 0.15])
    q0 /= np.linalg.norm(q0)
    w = np.asarray(omega_body)
    for i, ti in enumerate(t):
        dq = np.zeros(4)
        mujoco.mju_axisAngle2Quat(dq, w / np.linalg.norm(w), np.linalg.norm(w) * ti)
        mujoco.mju_mulQuat(qpos[i, 3:7], q0, dq)  # body-frame rotation: q0 * exp(w t)
    qpos[:, 7:] = robot.DEFAULT_JOINT_POS + amp * np.sin(2 * np.pi * freq * t)[:, None]
    return qpos, w, np.asarray(v_world), amp, freq, t


def test_differencing_scheme_on_analytic_motion():
    qpos, w, v, amp, freq, t = _analytic_qpos()
    qvel, qacc = clip_lib.differentiate(qpos, DT)
    np.testing.assert_allclose(qvel[:, :3], np.broadcast_to(v, (len(t), 3)), atol=1e-12)
    np.testing.assert_allclose(qvel[:, 3:6], np.broadcast_to(w, (len(t), 3)), atol=1e-10)
    np.testing.assert_allclose(qacc[:, :6], 0.0, atol=1e-8)
    om = 2 * np.pi * freq
    joint_vel = amp * om * np.cos(om * t)
    joint_acc = -amp * om**2 * np.sin(om * t)
    # Interior: central differences, relative error (om dt)^2 / 6 ~ 1.1 % at 2 Hz.
    np.testing.assert_allclose(qvel[1:-1, 6], joint_vel[1:-1], atol=0.012 * amp * om)
    np.testing.assert_allclose(qacc[1:-1, 6], joint_acc[1:-1], atol=0.01 * amp * om**2)
    # Ends: second-order one-sided, looser.
    assert abs(qvel[0, 6] - joint_vel[0]) < 0.05 * amp * om


def test_stance_schedule_thresholds():
    n = 30
    feet = np.zeros((n, 4, 3))
    feet[..., 2] = robot.FOOT_RADIUS + 0.005  # lowest point 5 mm up: stance height
    feet[:, 1, 2] = robot.FOOT_RADIUS + 0.05  # FR 5 cm up: swing
    feet[:, 2, 0] = np.arange(n) * DT * 1.0  # RL slides at 1 m/s: swing
    feet[:, 3, 0] = np.arange(n) * DT * 0.3  # RR slides at 0.3 m/s: stance (canter feet slide)
    feet[10, 0, 2] = robot.FOOT_RADIUS + 0.05  # one-frame FL lift: flicker, merged back
    contact = clip_lib.stance_schedule(feet, DT)
    assert contact[:, 0].all() and not contact[:, 1].any()
    assert not contact[:, 2].any() and contact[:, 3].all()


def test_cycle_progress_and_stride():
    n = 50
    contact = np.zeros((n, 4), dtype=bool)
    for start in (5, 15, 25, 35, 45):
        contact[start : start + 5, 0] = True
    assert clip_lib.stride_frames(contact) == 10.0
    phase = clip_lib.cycle_progress(contact)
    np.testing.assert_allclose(phase, np.mod((np.arange(n) - 5) / 10.0, 1.0), atol=1e-12)
    with pytest.raises(ValueError, match="fewer than two touchdowns"):
        clip_lib.stride_frames(np.zeros((n, 4), dtype=bool))


def test_centred_average():
    x = np.arange(7.0)[:, None]
    out = clip_lib.centred_average(x, 3)
    np.testing.assert_allclose(out[1:-1, 0], x[1:-1, 0])  # linear data: the centred mean is the value
    assert out[0, 0] == 1.0 and out[-1, 0] == 5.0  # shifted windows at the ends
    y = np.array([0.0, 3.0, 0.0, 3.0, 0.0])[:, None]
    # Window 3: frame 0 averages frames 0-2 (shifted inside), frame 4 averages 2-4.
    np.testing.assert_allclose(clip_lib.centred_average(y, 3)[:, 0], [1.0, 1.0, 2.0, 1.0, 1.0])


def test_real_clips_fields_and_units(default_set):
    expected_vx = {"pace": 0.75, "pronk": 0.57, "trot": 0.80, "canter": 2.11}  # motion README
    for gait, clip in default_set.clips.items():
        n = clip.num_frames
        assert clip.qpos.shape == (n, 19) and clip.qvel.shape == (n, 18) and clip.qacc.shape == (n, 18)
        assert clip.foot_pos_world.shape == (n, 4, 3) and clip.contact.shape == (n, 4)
        np.testing.assert_allclose(np.linalg.norm(clip.qpos[:, 3:7], axis=1), 1.0, atol=1e-12)
        assert clip.condition == clip_lib.FORWARD and clip.fps == 50.0
        assert clip.command[:, 0].mean() == pytest.approx(expected_vx[gait], abs=0.05)
        assert np.all((clip.phase >= 0) & (clip.phase < 1))
        # Every foot has both stance and swing; duty factors between 0.3 and 0.7.
        duty = clip.contact.mean(axis=0)
        assert np.all((duty > 0.3) & (duty < 0.7)), (gait, duty)
        # Stance feet are on the ground: lowest points within [-8 mm, 10 mm].
        lowest = clip.foot_pos_world[..., 2] - robot.FOOT_RADIUS
        assert lowest[clip.contact].min() > -0.008 and lowest[clip.contact].max() <= 0.010


def test_gait_contact_patterns(default_set):
    """Trot pairs diagonal feet, pace lateral feet, pronk all four (FL, FR, RL, RR)."""

    def corr(c, a, b):
        return np.corrcoef(c[:, a].astype(float), c[:, b].astype(float))[0, 1]

    trot, pace, pronk = (default_set.clips[g].contact for g in ("trot", "pace", "pronk"))
    assert corr(trot, 0, 3) > 0.7 and corr(trot, 1, 2) > 0.7 and corr(trot, 0, 1) < -0.3
    assert corr(pace, 0, 2) > 0.6 and corr(pace, 1, 3) > 0.6 and corr(pace, 0, 1) < -0.3
    assert min(corr(pronk, 0, j) for j in (1, 2, 3)) > 0.6


def test_file_columns_against_derived_quantities(default_set):
    root = default_set.motion_dir
    for spec in default_set.motion_set.clips:
        rows = csv_format.read_rows(root / spec.file, spec.first_row, spec.last_row)
        clip = default_set.clips[spec.gait]
        err = clip_lib.file_velocity_error(rows, clip)
        assert err["lin_rmse"] < 0.05, (spec.gait, err)
        # The file's angular velocities are not the quaternion derivative: RMSE 0.12-0.23 rad/s.
        assert err["ang_rmse"] < 0.3, (spec.gait, err)
        assert clip_lib.file_foot_error(rows, clip) < 0.05
        # The heading-frame feet use the clip's own base yaw and height (the file's definition).
        yaw = frames.quat_yaw(clip.qpos[:, 3:7])
        back = frames.heading_to_world(clip.foot_pos_heading, yaw[:, None]) + clip.qpos[:, None, :3]
        np.testing.assert_allclose(back, clip.foot_pos_world, atol=1e-12)


def test_clip_is_a_pytree(default_set):
    clip = default_set.clips["trot"]
    leaves = jax.tree.leaves(clip)
    assert len(leaves) == 11
    moved = jax.device_put(clip)
    assert moved.gait == "trot" and moved.qpos.shape == clip.qpos.shape
