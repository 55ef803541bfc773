"""Physics-guided torque of the paper's Eq. 2-3, and its gate, as pure functions of one env.

    tau_guide = d_t [ tau_kin + alpha(i) g_t clip(dtau_phy, gamma_tau tau_max) ]
    tau_kin   = Kp (q_ref - q)
    dtau_phy  = w_v Kd qdot_ref + b [w_tau c tau_comp + w_s (1 - c) tau_seed]
                + w_f sum_j eta_j J_j^T (f_ref_j - f_actual_j)

Force feedback is computed in heading-aligned coordinates: the reference force in the reference's
heading frame, the measured force and the Jacobian in the robot's (``J^T f`` is frame-invariant once
both sit in one frame). Shapes are for one env; units N m, N, rad.
"""

from __future__ import annotations

import jax.numpy as jnp

from omnimimic_jax.core import robot
from omnimimic_jax.env.config import GuidanceConfig


def command_compatibility(command, reference_command, tolerance):
    """g_cmd = exp(-mean_k ((c_k - c_ref_k) / tol_k)^2) for commands [3] and tolerances [3]."""
    return jnp.exp(-jnp.mean(((command - reference_command) / tolerance) ** 2))


def command_weight(g_cmd, strength):
    """1 - k (1 - g_cmd): a term weighted by command compatibility with strength k in [0, 1] (k = 0: not
    weighted, the paper; k = 1: scaled by g_cmd itself). A departure from the paper, for the lateral
    diagnostics: the imitation terms (``EnvConfig.imitation_command_gate``) and the whole guidance torque
    (``GuidanceConfig.command_gate``) may be weighted so."""
    return 1.0 - strength * (1.0 - g_cmd)


def guidance_gate(g_cmd, stable_support, near_touchdown, ref_in_contact, stable_weight):
    """g_t = g_cmd * max(w_stable * stable, touchdown * any-reference-contact): zero in reference flight."""
    touchdown = near_touchdown * ref_in_contact
    return g_cmd * jnp.maximum(stable_weight * stable_support * ref_in_contact, touchdown)


def force_feedback(joint_jacobians, force_ref_heading, force_actual_heading, eta):
    """sum_j eta_j J_j^T (f_ref_j - f_act_j) [12].

    ``joint_jacobians`` [4, 3, 12]: foot-point Jacobians w.r.t. the joints, robot heading frame;
    forces [4, 3] (N) in heading frames; ``eta`` [4] in [0, 1].
    """
    diff = (force_ref_heading - force_actual_heading) * eta[:, None]
    return jnp.einsum("jki,jk->i", joint_jacobians, diff)


def physical_residual(
    weights: GuidanceConfig, kd, ref_joint_vel, valid, confidence, tau_comp, tau_seed, feedback
):
    """dtau_phy [12] of Eq. 3 (``valid`` = b_t in {0, 1}, ``confidence`` = c_t); ``weights`` supplies
    (w_v, w_tau, w_s, w_f) of Table I (a :class:`~omnimimic_jax.env.config.GuidanceConfig`)."""
    prior = weights.w_tau * confidence * tau_comp + weights.w_s * (1.0 - confidence) * tau_seed
    return weights.w_v * kd * ref_joint_vel + valid * prior + weights.w_f * feedback


def guidance_torque(weights: GuidanceConfig, d_t, alpha, gate, kp, q_ref, q, dtau_phy):
    """tau_guide [12] of Eq. 2; only the physical residual is clipped, to gamma_tau tau_max (``weights``:
    a :class:`~omnimimic_jax.env.config.GuidanceConfig`)."""
    limit = weights.gamma_tau * jnp.asarray(robot.EFFORT_LIMIT)
    tau_kin = kp * (q_ref - q)
    return d_t * (tau_kin + alpha * gate * jnp.clip(dtau_phy, -limit, limit))
