"""Coordinate conventions between MuJoCo, Pinocchio and the motion files. The one place they live.

Conventions (each is tested in ``tests/test_frames.py``):

* Quaternions. MuJoCo and this project store ``(w, x, y, z)``; Pinocchio's free-flyer ``q`` and the
  APEX CSV files store ``(x, y, z, w)``. Convert only with :func:`wxyz_to_xyzw` / :func:`xyzw_to_wxyz`.
* Free-joint velocity. MuJoCo ``qvel[0:3]`` is the base linear velocity in the WORLD frame and
  ``qvel[3:6]`` the angular velocity in the BODY frame. Pinocchio's free-flyer ``v`` is
  ``[R^T p_dot, w_body]`` (both body frame).
* Generalized quantities. With ``T = blockdiag(R^T, I_3, I_12)`` (so ``v_pin = T v_mj``) and the
  velocity-product term ``c = [-(w_body x R^T p_dot), 0, 0]`` (so ``a_pin = T a_mj + c``):
  ``M_mj = T^T M_pin T``, ``h_mj = T^T (h_pin + M_pin c)`` and ``J_mj = J_pin T`` for a
  ``LOCAL_WORLD_ALIGNED`` point Jacobian. Generalized forces map as ``tau_mj = T^T tau_pin``.
* Heading frame. The yaw-only frame of the base: ``R_yaw(psi)`` with ``psi`` the base yaw.

The orientation helpers (quaternion products, yaw, heading frame, rotation matrices) accept NumPy or
JAX arrays and return the same kind, so the CPU label code and the jitted environment share one
implementation; the MuJoCo <-> Pinocchio conversions are NumPy only (label generation). The module does
not import JAX itself, so NumPy-only code (the deployment actor) can use it without JAX installed.
"""

from __future__ import annotations

import sys

import numpy as np

FREE_JOINT_NQ = 7
FREE_JOINT_NV = 6


def _xp(x):
    """The array namespace of ``x``: jax.numpy for JAX arrays (also under tracing), else NumPy. A JAX
    array can only exist once JAX is imported, so JAX is looked up, not imported."""
    jax = sys.modules.get("jax")
    if jax is not None and isinstance(x, jax.Array):
        return jax.numpy
    return np


def xyzw_to_wxyz(quat_xyzw: np.ndarray) -> np.ndarray:
    """Reorder quaternions ``[..., 4]`` from (x, y, z, w) to (w, x, y, z)."""
    quat_xyzw = np.asarray(quat_xyzw)
    return np.concatenate([quat_xyzw[..., 3:4], quat_xyzw[..., 0:3]], axis=-1)


def wxyz_to_xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """Reorder quaternions ``[..., 4]`` from (w, x, y, z) to (x, y, z, w)."""
    quat_wxyz = np.asarray(quat_wxyz)
    return np.concatenate([quat_wxyz[..., 1:4], quat_wxyz[..., 0:1]], axis=-1)


def quat_to_matrix(quat_wxyz):
    """Rotation matrices ``[..., 3, 3]`` (body to world) of unit quaternions ``[..., 4]`` (w, x, y, z)."""
    xp = _xp(quat_wxyz)
    q = quat_wxyz if xp is not np else np.asarray(quat_wxyz, dtype=np.float64)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    entries = (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )
    if xp is not np:
        return xp.stack([xp.stack(row, axis=-1) for row in entries], axis=-2)
    out = np.empty((*q.shape[:-1], 3, 3))
    for i, row in enumerate(entries):
        for j, value in enumerate(row):
            out[..., i, j] = value
    return out


def quat_mul(a, b):
    """Hamilton product ``a * b`` of quaternions ``[..., 4]`` (w, x, y, z)."""
    xp = _xp(a)
    aw, ax, ay, az = (a[..., i] for i in range(4))
    bw, bx, by, bz = (b[..., i] for i in range(4))
    return xp.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_yaw(quat_wxyz):
    """Yaw angle ``[...]`` (rad, about world z) of quaternions ``[..., 4]`` (w, x, y, z)."""
    xp = _xp(quat_wxyz)
    q = quat_wxyz
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return xp.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def yaw_quat(yaw):
    """Quaternions ``[..., 4]`` of rotations about world z by ``yaw`` (rad)."""
    xp = _xp(yaw)
    half = yaw / 2
    zero = xp.zeros_like(half)
    return xp.stack([xp.cos(half), zero, zero, xp.sin(half)], axis=-1)


def tilt_quat(quat_wxyz):
    """The yaw-free part ``R_yaw^-1 q`` [..., 4] (roll and pitch only), with w >= 0."""
    xp = _xp(quat_wxyz)
    q = quat_mul(yaw_quat(-quat_yaw(quat_wxyz)), quat_wxyz)
    return q * xp.where(q[..., :1] < 0, -1.0, 1.0)


def yaw_matrix(yaw):
    """Rotations ``[..., 3, 3]`` about world z by ``yaw`` (rad): heading frame to world."""
    xp = _xp(yaw)
    c, s = xp.cos(yaw), xp.sin(yaw)
    zero, one = xp.zeros_like(c), xp.ones_like(c)
    return xp.stack(
        [xp.stack([c, -s, zero], -1), xp.stack([s, c, zero], -1), xp.stack([zero, zero, one], -1)], -2
    )


def world_to_heading(vec_world, yaw):
    """Express world vectors ``[..., 3]`` in the heading frame of yaw ``[...]``: ``R_yaw^T v``."""
    return _xp(vec_world).einsum("...ji,...j->...i", yaw_matrix(yaw), vec_world)


def heading_to_world(vec_heading, yaw):
    """Inverse of :func:`world_to_heading`."""
    return _xp(vec_heading).einsum("...ij,...j->...i", yaw_matrix(yaw), vec_heading)


def base_linear_velocity(quat_wxyz, qvel):
    """The base linear velocity in the BODY frame ``R^T qvel[0:3]`` [..., 3] (m/s) from MuJoCo's free-joint
    ``qvel`` [..., >= 3], whose linear part is in the world frame."""
    return _xp(qvel).einsum("...ji,...j->...i", quat_to_matrix(quat_wxyz), qvel[..., 0:3])


def projected_gravity(quat_wxyz):
    """The unit gravity direction in the body frame ``R^T (0, 0, -1)`` [..., 3]."""
    return -quat_to_matrix(quat_wxyz)[..., 2, :]


def canonical_hemisphere(quat_wxyz: np.ndarray) -> np.ndarray:
    """Flip signs along a sequence ``[N, 4]`` so consecutive quaternions have a positive dot product."""
    q = np.array(quat_wxyz, dtype=np.float64, copy=True)
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return q


# --- MuJoCo <-> Pinocchio generalized coordinates --------------------------------------------------


def qpos_mj_to_pin(qpos: np.ndarray) -> np.ndarray:
    """MuJoCo ``qpos`` [19] (quaternion w, x, y, z) to Pinocchio ``q`` [19] (x, y, z, w)."""
    qpos = np.asarray(qpos, dtype=np.float64)
    return np.concatenate([qpos[..., :3], wxyz_to_xyzw(qpos[..., 3:7]), qpos[..., 7:]], axis=-1)


def qpos_pin_to_mj(q: np.ndarray) -> np.ndarray:
    """Pinocchio ``q`` [19] to MuJoCo ``qpos`` [19]."""
    q = np.asarray(q, dtype=np.float64)
    return np.concatenate([q[..., :3], xyzw_to_wxyz(q[..., 3:7]), q[..., 7:]], axis=-1)


def velocity_map(qpos: np.ndarray) -> np.ndarray:
    """The matrix ``T`` [nv, nv] with ``v_pin = T v_mj`` at MuJoCo configuration ``qpos``."""
    nv = qpos.shape[-1] - 1
    rot = quat_to_matrix(qpos[3:7])
    t = np.eye(nv)
    t[:3, :3] = rot.T
    return t


def qvel_mj_to_pin(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """MuJoCo ``qvel`` [18] to Pinocchio ``v`` [18] (base linear velocity rotated into the body frame)."""
    return velocity_map(qpos) @ qvel


def qvel_pin_to_mj(qpos: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Pinocchio ``v`` [18] to MuJoCo ``qvel`` [18]."""
    return velocity_map(qpos).T @ v


def acceleration_offset(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """The term ``c`` [18] in ``a_pin = T a_mj + c``: ``[-(w_body x v_body), 0, ...]``."""
    v_body = base_linear_velocity(qpos[3:7], qvel)
    w_body = qvel[3:6]
    c = np.zeros_like(qvel, dtype=np.float64)
    c[:3] = -np.cross(w_body, v_body)
    return c


def qacc_mj_to_pin(qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
    """MuJoCo ``qacc`` [18] to Pinocchio ``a`` [18] (the time derivative of the body-frame ``v``)."""
    return velocity_map(qpos) @ qacc + acceleration_offset(qpos, qvel)


def mass_matrix_pin_to_mj(qpos: np.ndarray, mass_pin: np.ndarray) -> np.ndarray:
    """``M_mj = T^T M_pin T`` [18, 18]."""
    t = velocity_map(qpos)
    return t.T @ mass_pin @ t


def bias_pin_to_mj(qpos: np.ndarray, qvel: np.ndarray, mass_pin: np.ndarray, bias_pin: np.ndarray):
    """``h_mj = T^T (h_pin + M_pin c)`` [18]: MuJoCo's ``qfrc_bias`` from Pinocchio's ``C v + g``."""
    t = velocity_map(qpos)
    return t.T @ (bias_pin + mass_pin @ acceleration_offset(qpos, qvel))


def jacobian_pin_to_mj(qpos: np.ndarray, jac_pin: np.ndarray) -> np.ndarray:
    """``J_mj = J_pin T`` [rows, 18] for a LOCAL_WORLD_ALIGNED Pinocchio Jacobian."""
    return jac_pin @ velocity_map(qpos)
