"""The actor observation: its layout (names, sizes, scales, frames) and the one function that builds it
from raw quantities. The MJX environment and the NumPy deployment actor both call
:func:`actor_terms`, so training and deployment cannot disagree; it accepts NumPy or JAX arrays and
imports no JAX itself.
"""

from __future__ import annotations

from typing import NamedTuple

from omnimimic_jax.core import frames, reflection

GAITS = ("trot", "pace", "canter", "pronk")  # the order of the one-hot gait code
COMMAND_OBS_SCALE = (2.0, 2.0, 0.25)  # APEX's command scaling
ANG_VEL_OBS_SCALE = 0.25
JOINT_VEL_OBS_SCALE = 0.05
LIN_VEL_OBS_SCALE = 2.0  # legged_gym's; the critic's base linear velocity, and the actor's where it has one


class ObsTerm(NamedTuple):
    name: str
    size: int
    scale: tuple[float, ...] | float  # the raw quantity is multiplied by this
    meaning: str


# The actor observation, in order (an export's policy.json describes it with these entries).
ACTOR_OBS_TERMS = (
    ObsTerm("base_ang_vel", 3, ANG_VEL_OBS_SCALE, "base angular velocity, base frame, rad/s"),
    ObsTerm("projected_gravity", 3, 1.0, "unit gravity direction in the base frame"),
    ObsTerm("joint_pos", 12, 1.0, "q - default_joint_pos, rad, joint order"),
    ObsTerm("joint_vel", 12, JOINT_VEL_OBS_SCALE, "joint velocities, rad/s, joint order"),
    ObsTerm("last_action", 12, 1.0, "the previous policy output a (unscaled)"),
    ObsTerm("command", 3, COMMAND_OBS_SCALE, "commanded vx, vy (m/s, base frame), wz (rad/s)"),
    ObsTerm("gait_one_hot", len(GAITS), 1.0, "one-hot gait code, in the order trot, pace, canter, pronk"),
)
ACTOR_OBS_SIZE = sum(t.size for t in ACTOR_OBS_TERMS)  # 49

# Not in the paper (#43): the actor may also see its base linear velocity, as legged_gym's and MuJoCo
# Playground's joystick policies do (env.actor_base_lin_vel). It goes just before the gait code, which
# closes every actor observation (the SMP actor's gate reads the last four entries).
BASE_LIN_VEL_TERM = ObsTerm("base_lin_vel", 3, LIN_VEL_OBS_SCALE, "base linear velocity, base frame, m/s")

# Not in the paper (#43): the actor may also see a clock, the reference's cycle progress p in [0, 1)
# (env.actor_clip_clock), as (sin 2 pi p, cos 2 pi p), so that its cadence can lock to the clip's instead
# of running free: the paper's actor observes no phase, and a gait trained unguided on far commands
# drifts off the clip's stride (pronk's hop at 0.48 s against 0.50). It goes after the base linear
# velocity (where both are on), before the gait code. At deployment the clock runs at the gait's mean
# stride (policy.json's clock.stride_period_s).
CLIP_CLOCK_TERM = ObsTerm(
    "clip_clock", 2, 1.0, "(sin 2 pi p, cos 2 pi p) of the reference's cycle progress p in [0, 1)"
)

# Not in the paper (#48): the actor may also see the reference's lead, its sagittal-reflection sign s_r of
# Eq. 5 (env.actor_reference_lead): +1 the clip as recorded, -1 its mirror image. The paper's actor sees
# neither the condition nor a clock; with the clip clock anchored at FL's touchdown in every condition, a
# canter and its reflection (the other lead, 0.37 rad RMSE apart) ask for different poses at the same
# observation, and the reflection-trained policies learned their blend
# (artifacts/diagnostics/table3_interim_1988). With s_r the lead is a command; a deployed policy gets +1
# (the clip's own lead) unless asked otherwise. It goes after the clock (where that is on), before the
# gait code.
REFERENCE_LEAD_TERM = ObsTerm(
    "reference_lead", 1, 1.0, "s_r of the reference condition (Eq. 5): +1 the clip's lead, -1 its reflection"
)


def term_slice(name: str, terms=ACTOR_OBS_TERMS) -> slice:
    """Where term ``name`` lies in an observation laid out as ``terms`` (e.g. the gait code,
    ``term_slice("gait_one_hot")`` = ``slice(45, 49)``); every module asks here instead of counting."""
    start = 0
    for term in terms:
        if term.name == name:
            return slice(start, start + term.size)
        start += term.size
    raise KeyError(f"observation term '{name}': not one of {[t.name for t in terms]}")


def actor_terms(
    ang_vel_body,
    quat_wxyz,
    joint_pos_rel,
    joint_vel,
    last_action,
    command,
    gait_one_hot,
    lin_vel_body=None,
    cycle_progress=None,
    reference_lead=None,
):
    """The scaled terms of :data:`ACTOR_OBS_TERMS`, in order (concatenate them for the [49] observation);
    with ``lin_vel_body``, the layout of ``actor_obs_terms(base_lin_vel=True)`` [52]; with
    ``cycle_progress`` (a scalar p in [0, 1)), that of ``actor_obs_terms(clip_clock=True)`` (both: [54]);
    with ``reference_lead`` (s_r, +1 or -1), that of ``actor_obs_terms(..., reference_lead=True)`` (one
    entry more).

    ang_vel_body [3] rad/s (MuJoCo free-joint ``qvel[3:6]``), quat_wxyz [4] base orientation,
    joint_pos_rel [12] q - q_default (rad), joint_vel [12] rad/s, last_action [12], command [3]
    (vx, vy in m/s, base frame; wz rad/s), gait_one_hot [4], lin_vel_body [3] m/s, base frame
    (:func:`frames.base_linear_velocity`).
    """
    xp = frames._xp(quat_wxyz)
    terms = [
        ang_vel_body * ANG_VEL_OBS_SCALE,
        frames.projected_gravity(quat_wxyz),
        joint_pos_rel,
        joint_vel * JOINT_VEL_OBS_SCALE,
        last_action,
        command * xp.asarray(COMMAND_OBS_SCALE),
        gait_one_hot,
    ]
    if lin_vel_body is not None:
        terms = with_base_lin_vel(terms, lin_vel_body)
    if cycle_progress is not None:
        terms = with_clip_clock(terms, cycle_progress)
    return terms if reference_lead is None else with_reference_lead(terms, reference_lead)


def _before_gait_code(items, item) -> list:
    """``items`` laid out as :data:`ACTOR_OBS_TERMS` (terms or their values) with ``item`` inserted before
    the closing gait code: where :data:`BASE_LIN_VEL_TERM` goes, in the layout and in the values alike."""
    return [*items[:-1], item, items[-1]]


def with_base_lin_vel(terms: list, lin_vel_body) -> list:
    """The actor terms ``terms`` (:data:`ACTOR_OBS_TERMS`' layout) with :data:`BASE_LIN_VEL_TERM` from
    ``lin_vel_body`` [3] (m/s, base frame) inserted before the closing gait code."""
    return _before_gait_code(terms, lin_vel_body * LIN_VEL_OBS_SCALE)


def clip_clock(cycle_progress):
    """:data:`CLIP_CLOCK_TERM`'s value [..., 2], (sin 2 pi p, cos 2 pi p), for cycle progress p [...]
    (dimensionless, in [0, 1)); NumPy or JAX."""
    xp = frames._xp(cycle_progress)
    angle = 2.0 * xp.pi * xp.asarray(cycle_progress)
    return xp.stack([xp.sin(angle), xp.cos(angle)], axis=-1)


def with_clip_clock(terms: list, cycle_progress) -> list:
    """The actor terms ``terms`` (with or without :data:`BASE_LIN_VEL_TERM`) with :data:`CLIP_CLOCK_TERM`
    of ``cycle_progress`` p inserted before the closing gait code."""
    return _before_gait_code(terms, clip_clock(cycle_progress))


def with_reference_lead(terms: list, reference_lead) -> list:
    """The actor terms ``terms`` (with or without the base velocity and the clock) with
    :data:`REFERENCE_LEAD_TERM`, s_r [1] (+1 the clip's lead, -1 its sagittal reflection), inserted before
    the closing gait code. ``reference_lead`` is a scalar or a [1] array; NumPy or JAX."""
    xp = frames._xp(terms[-1])
    return _before_gait_code(terms, xp.reshape(xp.asarray(reference_lead, dtype=terms[-1].dtype), (1,)))


# The AMP discriminator's motion features of one state (Escontrela et al. 2022's choice for legged
# robots), in order; the same function serves the robot (MJX state) and the reference frames.
MOTION_FEATURE_TERMS = (
    ObsTerm("joint_pos", 12, 1.0, "joint angles q, rad, joint order"),
    ObsTerm("joint_vel", 12, JOINT_VEL_OBS_SCALE, "joint velocities, rad/s, joint order"),
    ObsTerm("base_lin_vel", 3, 1.0, "base linear velocity, base frame, m/s"),
    ObsTerm("base_ang_vel", 3, ANG_VEL_OBS_SCALE, "base angular velocity, base frame, rad/s"),
    ObsTerm("base_height", 1, 1.0, "base height above the floor, m"),
    ObsTerm("projected_gravity", 3, 1.0, "unit gravity direction in the base frame"),
    ObsTerm("feet", 12, 1.0, "base-relative feet in the heading frame, m, FL FR RL RR x y z"),
)
MOTION_FEATURE_SIZE = sum(t.size for t in MOTION_FEATURE_TERMS)  # 46


def motion_features(qpos, qvel, feet_heading):
    """The [..., 46] features of :data:`MOTION_FEATURE_TERMS` from MuJoCo ``qpos`` [..., 19], ``qvel``
    [..., 18] (world linear, body angular velocity) and ``feet_heading`` [..., 12]. Batched over any
    leading axes; NumPy or JAX arrays."""
    xp = frames._xp(qpos)
    quat = qpos[..., 3:7]
    lin_body = frames.base_linear_velocity(quat, qvel)
    return xp.concatenate(
        [
            qpos[..., 7:19],
            qvel[..., 6:18] * JOINT_VEL_OBS_SCALE,
            lin_body,
            qvel[..., 3:6] * ANG_VEL_OBS_SCALE,
            qpos[..., 2:3],
            frames.projected_gravity(quat),
            feet_heading,
        ],
        axis=-1,
    )


# Appended to the actor observation of reference-conditioned tracking policies (the label-collection
# policies of ``omnimimic_jax.tracking.tracked_seeds``; never deployed): the target reference frame
# and its progress.
REFERENCE_OBS_TERMS = (
    ObsTerm("reference_features", MOTION_FEATURE_SIZE, 1.0, "motion features of the reference frame"),
    ObsTerm("clip_progress", 1, 1.0, "normalized reference frame index l / (N - 1)"),
)


def actor_obs_terms(
    reference_observation: bool = False,
    base_lin_vel: bool = False,
    clip_clock: bool = False,
    reference_lead: bool = False,
) -> tuple[ObsTerm, ...]:
    """The actor observation's terms: :data:`ACTOR_OBS_TERMS` (with :data:`BASE_LIN_VEL_TERM`, then
    :data:`CLIP_CLOCK_TERM`, then :data:`REFERENCE_LEAD_TERM` before the gait code, each where asked), plus
    :data:`REFERENCE_OBS_TERMS` for a reference-conditioned tracking policy."""
    terms = ACTOR_OBS_TERMS
    if base_lin_vel:
        terms = tuple(_before_gait_code(terms, BASE_LIN_VEL_TERM))
    if clip_clock:
        terms = tuple(_before_gait_code(terms, CLIP_CLOCK_TERM))
    if reference_lead:
        terms = tuple(_before_gait_code(terms, REFERENCE_LEAD_TERM))
    return terms + (REFERENCE_OBS_TERMS if reference_observation else ())


def _reflect_motion_features(features):
    """Reflect motion features [..., 46] of :data:`MOTION_FEATURE_TERMS` (the tracking policies'
    reference observation)."""
    return reflect_observation(features, MOTION_FEATURE_TERMS)


def _reflect_feet(feet):
    flat = reflection.reflect_feet_vectors(feet.reshape(*feet.shape[:-1], 4, 3))
    return flat.reshape(feet.shape)


def _same(x):
    return x


def _negated(x):
    return -x


# How each observation term transforms under the sagittal reflection (omnimimic_jax.core.reflection).
# Every scale is per component, so a term reflects the same scaled or raw; joint_pos is q - q_default and
# reflects like q because the default pose is its own mirror image (tests/test_reflection.py).
_TERM_REFLECTIONS = {
    "base_ang_vel": reflection.reflect_angular,
    "projected_gravity": reflection.reflect_linear,
    "joint_pos": reflection.reflect_joints,
    "joint_vel": reflection.reflect_joints,
    "last_action": reflection.reflect_joints,
    "command": reflection.reflect_command,
    "gait_one_hot": _same,  # a gait's mirror image is the same gait (its other lead)
    "base_lin_vel": reflection.reflect_linear,
    # The mirror image of a frame keeps its cycle progress (motion.augment's convention: p labels the
    # motion stage; the reflected state says which lead), so the clock reflects to itself.
    "clip_clock": _same,
    # The mirror image of a reference is its reflection: s_r flips (a canter's other lead).
    "reference_lead": _negated,
    "base_height": _same,
    "feet": _reflect_feet,
    "reference_features": _reflect_motion_features,
    "clip_progress": _same,
}


def reflect_observation(obs, terms=ACTOR_OBS_TERMS):
    """The observation [..., sum of sizes] laid out as ``terms`` of the robot's mirror image (the world
    reflected in its sagittal plane): what :func:`actor_terms` gives for the reflected state, command and
    last action. An involution; NumPy or JAX arrays. Used by PPO's mirror loss."""
    parts, start = [], 0
    for term in terms:
        parts.append(_TERM_REFLECTIONS[term.name](obs[..., start : start + term.size]))
        start += term.size
    if start != obs.shape[-1]:
        raise ValueError(
            f"observation of size {obs.shape[-1]}, expected {start} for terms {[t.name for t in terms]}"
        )
    return reflection.concat_like(obs, parts)
