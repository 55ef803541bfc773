"""Time reversal and sagittal reflection of clips: the four conditions (s_x, s_r) of Eq. 5.

* Reversal (s_x = -1): frame order reversed; joint and base velocities negated; accelerations keep
  their sign (d^2/dt^2 is even in t); the root translation re-anchored so that the reversed clip starts
  at the forward clip's first (x, y); touchdowns become liftoffs (the stance mask is reversed in time);
  commands negated; cycle progress ``p -> (1 - p) mod 1``.
* Reflection (s_r = -1): every quantity through :mod:`omnimimic_jax.core.reflection` (legs swapped, hip
  angles, lateral positions and velocities, roll and yaw rates and the quaternion's x and z negated);
  cycle progress unchanged (it labels the motion stage of the source frame).

``source_frame`` keeps the forward frame each frame was made from, the integer lookup that carries
physical labels to the other conditions. Both maps are involutions and commute (tested).
"""

from __future__ import annotations

import numpy as np

from omnimimic_jax.core import reflection
from omnimimic_jax.motion.clip import CONDITIONS, Clip


def reverse(clip: Clip) -> Clip:
    """The time-reversed clip (condition s_x flipped)."""
    r = slice(None, None, -1)
    shift = np.zeros(3)
    shift[:2] = clip.qpos[0, :2] - clip.qpos[-1, :2]
    qpos = clip.qpos[r].copy()
    qpos[:, :3] += shift
    return clip.replace(
        qpos=qpos,
        qvel=-clip.qvel[r],
        qacc=clip.qacc[r].copy(),
        base_lin_vel=-clip.base_lin_vel[r],
        base_ang_vel=-clip.base_ang_vel[r],
        foot_pos_world=clip.foot_pos_world[r] + shift,
        foot_pos_heading=clip.foot_pos_heading[r].copy(),
        contact=clip.contact[r].copy(),
        command=-clip.command[r],
        phase=np.mod(1.0 - clip.phase[r], 1.0),
        source_frame=clip.source_frame[r].copy(),
        condition=(-clip.condition[0], clip.condition[1]),
    )


def reflect(clip: Clip) -> Clip:
    """The sagittally reflected clip (condition s_r flipped)."""
    return clip.replace(
        qpos=reflection.reflect_qpos(clip.qpos),
        qvel=reflection.reflect_qvel(clip.qvel),
        qacc=reflection.reflect_qvel(clip.qacc),
        base_lin_vel=reflection.reflect_linear(clip.base_lin_vel),
        base_ang_vel=reflection.reflect_angular(clip.base_ang_vel),
        foot_pos_world=reflection.reflect_feet_vectors(clip.foot_pos_world),
        foot_pos_heading=reflection.reflect_feet_vectors(clip.foot_pos_heading),
        contact=reflection.reflect_feet_scalars(clip.contact),
        command=reflection.reflect_command(clip.command),
        condition=(clip.condition[0], -clip.condition[1]),
    )


def to_condition(clip: Clip, condition: tuple[int, int]) -> Clip:
    """The clip under ``condition`` = (s_x, s_r), from a clip in any condition."""
    out = clip
    if condition[0] != clip.condition[0]:
        out = reverse(out)
    if condition[1] != clip.condition[1]:
        out = reflect(out)
    return out


def four_conditions(clip: Clip) -> tuple[Clip, Clip, Clip, Clip]:
    """(forward, reversed, reflected, reversed-reflected), the bank's condition order."""
    return tuple(to_condition(clip, c) for c in CONDITIONS)
