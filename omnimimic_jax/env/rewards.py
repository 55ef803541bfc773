"""Reward terms as named free functions of one env. Each returns an unscaled value; the environment
multiplies it by its scale and the control dt (APEX's convention) and logs every term separately.

Style group (APEX imitation terms + the event-aware physics reward of Eq. 4) and task group (velocity
tracking + APEX's regularizers). Shapes are for one env; feet are ordered FL, FR, RL, RR.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
from flax import struct


def scaled(raw, scales, dt: float):
    """Named terms ``raw`` (a :class:`~omnimimic_jax.env.state.StyleTerms` or ``TaskTerms`` of unscaled
    values) each multiplied by the field of the same name in ``scales`` (a
    :class:`~omnimimic_jax.env.config.RewardScales`) and the control ``dt`` (s): adding a term touches the
    terms' struct and the scales' struct, by name, nowhere else."""
    return type(raw)(
        **{f.name: getattr(scales, f.name) * dt * getattr(raw, f.name) for f in dataclasses.fields(raw)}
    )


# --- style: APEX imitation terms --------------------------------------------------------------------


def joint_imitation(joint_pos, ref_joint_pos, sigma=0.01):
    """exp(-mean_j (q_j - q_ref_j)^2 / sigma); joints [12] (rad)."""
    return jnp.exp(-jnp.mean((joint_pos - ref_joint_pos) ** 2) / sigma)


def feet_imitation(feet_heading, ref_feet_heading, sigma=0.01):
    """exp(-sum over 12 coordinates of the squared error / sigma); base-relative heading-frame feet
    [4, 3] (m)."""
    return jnp.exp(-jnp.sum((feet_heading - ref_feet_heading) ** 2) / sigma)


def orientation_imitation(tilt_quat, ref_tilt_quat, sigma=0.5):
    """exp(-|q - q_ref|^2 / sigma) on yaw-free quaternions [4] (w, x, y, z), sign-canonicalised.

    APEX compares world quaternions, yaw included; with commanded turning the robot's yaw departs from
    the reference's by design, so only roll and pitch (the yaw-free part) are imitated here.
    """
    err = jnp.minimum(jnp.sum((tilt_quat - ref_tilt_quat) ** 2), jnp.sum((tilt_quat + ref_tilt_quat) ** 2))
    return jnp.exp(-err / sigma)


# --- style: the event-aware physics reward (Eq. 4) ---------------------------------------------------


@struct.dataclass
class PhysicsErrors:
    """Normalized mean squared errors e_k of the six terms, in Table I's beta order."""

    contact: jnp.ndarray
    load_share: jnp.ndarray
    total_force: jnp.ndarray
    foot_force: jnp.ndarray
    impulse: jnp.ndarray
    contact_change: jnp.ndarray

    def stack(self):
        return jnp.stack(
            [
                self.contact,
                self.load_share,
                self.total_force,
                self.foot_force,
                self.impulse,
                self.contact_change,
            ]
        )


def contact_error(contact, ref_contact):
    """mean_j (c_j - c_ref_j)^2 for contact indicators [4] in {0, 1}."""
    return jnp.mean((contact.astype(jnp.float32) - ref_contact.astype(jnp.float32)) ** 2)


def load_share_error(load_share, ref_load_share):
    """mean_j (s_j - s_ref_j)^2 for vertical load shares [4] (dimensionless)."""
    return jnp.mean((load_share - ref_load_share) ** 2)


def total_force_error(total_fz, ref_total_fz, force_norm):
    """((F_z - F_z_ref) / F_norm)^2, total vertical forces (N)."""
    return ((total_fz - ref_total_fz) / force_norm) ** 2


def foot_force_error(force_heading, ref_force_heading, stance, force_norm):
    """mean over reference stance feet of |f_j - f_ref_j|^2 / F_norm^2; forces [4, 3] (N) in heading
    frames, ``stance`` [4] in {0, 1} (0 when no foot is in stance)."""
    sq = jnp.sum((force_heading - ref_force_heading) ** 2, axis=-1) / force_norm**2
    return jnp.sum(sq * stance) / jnp.maximum(jnp.sum(stance), 1.0)


def impulse_error(impulse, ref_impulse, active, impulse_norm):
    """mean over feet whose touchdown window just ended of |I_j - I_ref_j|^2 / I_norm^2; [4, 3] (N s)."""
    sq = jnp.sum((impulse - ref_impulse) ** 2, axis=-1) / impulse_norm**2
    return jnp.sum(sq * active) / jnp.maximum(jnp.sum(active), 1.0)


def contact_change_error(change, ref_change):
    """mean_j (dc_j - dc_ref_j)^2 for signed contact changes [4] in {-1, 0, 1}."""
    return jnp.mean((change.astype(jnp.float32) - ref_change.astype(jnp.float32)) ** 2)


def physics_reward(errors: PhysicsErrors, masks, beta, sigma, lam, rho, g_cmd, chi, eps=1e-6):
    """Eq. 4: lam rho g_cmd chi sum_k beta_k m_k R_k / max(sum_k beta_k m_k, eps), R_k = exp(-e_k/sigma_k).

    ``masks``, ``beta``, ``sigma`` [6] in Table I's order; ``chi = b_t c_t`` the label reliability.
    Returns (reward, R [6]).
    """
    r = jnp.exp(-errors.stack() / sigma)
    weight = beta * masks
    mixed = jnp.sum(weight * r) / jnp.maximum(jnp.sum(weight), eps)
    return lam * rho * g_cmd * chi * mixed, r


# --- task: velocity tracking and APEX's regularizers -------------------------------------------------


def lin_vel_tracking(command_xy, base_vel_xy, sigma=0.25, wide_sigma=0.0):
    """exp(-e / sigma), e = |c_xy - v_xy|^2, body-frame base velocity [2] (m/s): the paper's term.

    With ``wide_sigma`` > 0 ((m/s)^2), the two-scale kernel (exp(-e / sigma) + exp(-e / wide_sigma)) / 2:
    as sharp near the command, 1 at e = 0 as before, and with a gradient left where the sharp kernel is
    flat (exp(-4) = 0.018 at 1 m/s for sigma 0.25). A departure from the paper, for the lateral study."""
    e = jnp.sum((command_xy - base_vel_xy) ** 2)
    sharp = jnp.exp(-e / sigma)
    wide = jnp.exp(-e / jnp.where(wide_sigma > 0.0, wide_sigma, 1.0))
    return jnp.where(wide_sigma > 0.0, 0.5 * (sharp + wide), sharp)


def ang_vel_tracking(command_wz, base_wz, sigma=0.25):
    """exp(-(c_wz - w_z)^2 / sigma), body-frame yaw rate (rad/s)."""
    return jnp.exp(-((command_wz - base_wz) ** 2) / sigma)


def height_error(base_height, ref_base_height):
    """(h - h_ref)^2 (m^2): APEX's imitation_height_penalty (a task-group term there too)."""
    return (base_height - ref_base_height) ** 2


def ang_vel_xy(base_ang_vel):
    """sum of squared roll and pitch rates [3] -> (rad/s)^2."""
    return jnp.sum(base_ang_vel[:2] ** 2)


def torque_magnitude(torque):
    """sum_j tau_j^2 (N m)^2 of the applied torques [12]."""
    return jnp.sum(torque**2)


def joint_acceleration(joint_vel, last_joint_vel, dt):
    """sum_j ((qdot_prev - qdot) / dt)^2 (rad/s^2)^2."""
    return jnp.sum(((last_joint_vel - joint_vel) / dt) ** 2)


def action_rate(action, last_action):
    """sum_j (a_prev - a)^2."""
    return jnp.sum((last_action - action) ** 2)


def feet_slip(contact, last_contact, foot_vel_xy):
    """sum_j c~_j |v_xy_j|^2 with c~ = c or c_prev; foot velocities [4, 2] (m/s)."""
    c = jnp.logical_or(contact, last_contact).astype(jnp.float32)
    return jnp.sum(c * jnp.sum(foot_vel_xy**2, axis=-1))


def impact_reduction(foot_vz, last_foot_vz, cap=2.0):
    """-sum_j min((v_z - v_z_prev)^2, cap): APEX's Olaf-style term, a penalty with a positive scale."""
    return -jnp.sum(jnp.minimum((foot_vz - last_foot_vz) ** 2, cap))
