"""Sagittal (left-right) reflection of states, velocities, forces and per-foot quantities.

The reflection is the map ``y -> -y`` of the world (and of the body frame). For the Go2:

* legs swap FL <-> FR and RL <-> RR;
* hip-abduction angles (axis x) change sign, thigh and calf angles (axis y) keep theirs;
* positions and linear vectors: ``(x, y, z) -> (x, -y, z)``;
* angular vectors (pseudo-vectors): ``(wx, wy, wz) -> (-wx, wy, -wz)``;
* quaternions (w, x, y, z): ``R -> P R P`` with ``P = diag(1, -1, 1)``, i.e. ``(w, -x, y, -z)``;
* commands (vx, vy, wz): ``(vx, -vy, -wz)``.

On MuJoCo's generalized velocity (world linear, body angular, joints) the map is a signed permutation
``G`` with ``G = G^T = G^-1``; generalized forces and accelerations transform by the same ``G``, the mass
matrix as ``G M G`` and the bias as ``G h``. Works on NumPy and JAX arrays alike (only indexing and
multiplication by constants). Every function is an involution; ``tests/test_reflection.py`` checks it.
"""

from __future__ import annotations

import numpy as np

# Leg permutation FL, FR, RL, RR -> FR, FL, RR, RL.
FOOT_PERMUTATION = np.array([1, 0, 3, 2])
JOINT_PERMUTATION = (FOOT_PERMUTATION[:, None] * 3 + np.arange(3)[None, :]).reshape(-1)
JOINT_SIGN = np.tile([-1.0, 1.0, 1.0], 4)  # hip, thigh, calf
LINEAR_SIGN = np.array([1.0, -1.0, 1.0])
ANGULAR_SIGN = np.array([-1.0, 1.0, -1.0])
QUAT_SIGN = np.array([1.0, -1.0, 1.0, -1.0])  # (w, x, y, z)
COMMAND_SIGN = np.array([1.0, -1.0, -1.0])  # (vx, vy, wz)

# qvel (and qacc, generalized force) index map and signs: new[i] = sign[i] * old[perm[i]].
QVEL_PERMUTATION = np.concatenate([np.arange(6), 6 + JOINT_PERMUTATION])
QVEL_SIGN = np.concatenate([LINEAR_SIGN, ANGULAR_SIGN, JOINT_SIGN])


def reflect_joints(joint_values):
    """Joint-space vectors ``[..., 12]`` (angles, velocities, torques)."""
    return joint_values[..., JOINT_PERMUTATION] * JOINT_SIGN


def reflect_qpos(qpos):
    """MuJoCo ``qpos`` ``[..., 19]``: base position, quaternion (w, x, y, z), joints."""
    pos = qpos[..., 0:3] * LINEAR_SIGN
    quat = qpos[..., 3:7] * QUAT_SIGN
    joints = reflect_joints(qpos[..., 7:19])
    return concat_like(qpos, [pos, quat, joints])


def reflect_qvel(qvel):
    """MuJoCo ``qvel`` / ``qacc`` / generalized force ``[..., 18]`` (world linear, body angular, joints)."""
    return qvel[..., QVEL_PERMUTATION] * QVEL_SIGN


def reflection_matrix() -> np.ndarray:
    """The signed permutation ``G`` [18, 18] with ``reflect_qvel(v) == G @ v``."""
    g = np.zeros((18, 18))
    g[np.arange(18), QVEL_PERMUTATION] = QVEL_SIGN
    return g


def reflect_linear(vec):
    """Linear vectors ``[..., 3]``: positions, velocities, forces."""
    return vec * LINEAR_SIGN


def reflect_angular(vec):
    """Angular vectors ``[..., 3]``: angular velocities, moments."""
    return vec * ANGULAR_SIGN


def reflect_feet_vectors(vec):
    """Per-foot linear vectors ``[..., 4, 3]``: swap legs and negate y."""
    return vec[..., FOOT_PERMUTATION, :] * LINEAR_SIGN


def reflect_feet_scalars(values):
    """Per-foot scalars ``[..., 4]`` (contacts, load shares): swap legs."""
    return values[..., FOOT_PERMUTATION]


def reflect_command(command):
    """Velocity commands ``[..., 3]`` (vx, vy, wz)."""
    return command * COMMAND_SIGN


def reflect_foot_jacobians(jac):
    """Per-foot point Jacobians ``[..., 4, 3, 18]`` in MuJoCo coordinates: ``J' = P J G`` per foot."""
    swapped = jac[..., FOOT_PERMUTATION, :, :] * LINEAR_SIGN[:, None]
    return swapped[..., QVEL_PERMUTATION] * QVEL_SIGN


def concat_like(like, parts):
    """Concatenate ``parts`` on the last axis with NumPy or JAX, as ``like`` is."""
    if isinstance(like, np.ndarray):
        return np.concatenate(parts, axis=-1)
    import jax.numpy as jnp

    return jnp.concatenate(parts, axis=-1)
