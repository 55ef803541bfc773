"""Frozen pytrees of the environment: per-env parameters, training progress, state and reward terms."""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp
from flax import struct
from mujoco import mjx

from omnimimic_jax.core.observation import GAITS


@struct.dataclass
class DomainParams:
    """Domain randomization of one env, sampled once per env (``randomize.sample_domain``)."""

    friction: jnp.ndarray  # [] foot-floor friction coefficient
    added_mass: jnp.ndarray  # [] kg on the base
    com_offset: jnp.ndarray  # [3] m, base centre-of-mass shift
    kp_factor: jnp.ndarray  # []
    kd_factor: jnp.ndarray  # []
    motor_offset: jnp.ndarray  # [12] rad, added to the position error


@struct.dataclass
class Progress:
    """Training progress shared by all envs: drives every curriculum and decay."""

    iteration: jnp.ndarray  # [] float, training iteration i
    control_steps: jnp.ndarray  # [] float, accumulated training control steps n_t (per env)
    # [G, 2] float: the iterations DOCE's expansion has advanced for each gait (the gait code's order) and
    # clip direction (forward, time-reversed); i for every one where the expansion is not gated.
    expansion: jnp.ndarray

    @classmethod
    def at(cls, iteration=0.0, control_steps=0.0, expansion=None) -> Progress:
        """Float32, never weak-typed: a state restored from disk then has exactly the types of a fresh
        one, and the jitted training iteration is not compiled a second time for it. ``expansion``
        defaults to ``iteration`` for every gait and direction (the paper's one p for all)."""
        i = jnp.asarray(iteration, jnp.float32)
        e = jnp.full((len(GAITS), 2), i) if expansion is None else jnp.asarray(expansion, jnp.float32)
        return cls(i, jnp.asarray(control_steps, jnp.float32), e)


@struct.dataclass
class EnvParams:
    """What ``reset`` and ``step`` read besides the state. ``settings`` (an
    :class:`~omnimimic_jax.env.config.EnvConfig` whose numeric fields are traced, see
    :mod:`omnimimic_jax.core.settings`) and ``tables`` (:class:`~omnimimic_jax.env.reference.ReferenceTables`)
    replace the env's own config values and tables where given: one run of a sweep passes its own. None:
    the env's own, as compile-time constants."""

    domain: DomainParams
    progress: Progress
    settings: Any = None
    tables: Any = None


@struct.dataclass
class Reference:
    """Which reference an env follows: gait (bank index), condition (0..3) and frame."""

    gait: jnp.ndarray
    condition: jnp.ndarray
    frame: jnp.ndarray


@struct.dataclass
class StyleTerms:
    joint_imitation: jnp.ndarray
    feet_imitation: jnp.ndarray
    orientation_imitation: jnp.ndarray
    physics: jnp.ndarray


@struct.dataclass
class TaskTerms:
    lin_vel_tracking: jnp.ndarray
    ang_vel_tracking: jnp.ndarray
    height: jnp.ndarray
    ang_vel_xy: jnp.ndarray
    torques: jnp.ndarray
    joint_acceleration: jnp.ndarray
    action_rate: jnp.ndarray
    feet_slip: jnp.ndarray
    impact_reduction: jnp.ndarray


@struct.dataclass
class PhysicsTerms:
    """The physics reward's per-term R_k, masks m_k (Table I order) and the gate values."""

    r: jnp.ndarray  # [6]
    masks: jnp.ndarray  # [6]
    g_cmd: jnp.ndarray
    gate: jnp.ndarray
    guide_norm: jnp.ndarray  # |tau_guide| (N m) applied in this step


@struct.dataclass
class EnvState:
    data: mjx.Data
    ref: Reference
    command: jnp.ndarray  # [3]
    resample_in: jnp.ndarray  # control steps until the next command draw
    episode_step: jnp.ndarray
    last_action: jnp.ndarray  # [12]
    last_joint_vel: jnp.ndarray  # [12]
    last_foot_pos: jnp.ndarray  # [4, 3] world
    last_foot_vz: jnp.ndarray  # [4]
    last_contact: jnp.ndarray  # [4] bool
    foot_force: jnp.ndarray  # [4, 3] world, measured at the end of the last step
    # [4, 3] world, mean over the last step's substeps (N); zeros unless env.step_mean_foot_force
    foot_force_step_mean: jnp.ndarray
    impulse_accum: jnp.ndarray  # [4, 3] robot heading frame (N s)
    impulse_ref: jnp.ndarray  # [4, 3]
    impulse_timer: jnp.ndarray  # [4] int, frames left in the touchdown window (0: none)
    obs: jnp.ndarray  # [49] actor observation
    critic_obs: jnp.ndarray  # [81] privileged observation
    terminal_critic_obs: jnp.ndarray  # [81] critic observation at the end of this step, before any reset
    reward: jnp.ndarray  # [2] (style, task), scaled and multiplied by dt
    base_velocity: jnp.ndarray  # [3] body-frame (v_x, v_y, w_z) measured at the end of this step
    motion_transition: jnp.ndarray  # [2, 46] motion features (s, s') of this step, before any reset (AMP)
    joint_torque: jnp.ndarray  # [12] actuator torque applied in this step, mean over its substeps (N m)
    style: StyleTerms
    task: TaskTerms
    physics: PhysicsTerms
    done: jnp.ndarray  # float: episode ended this step (termination or time-out)
    terminated: jnp.ndarray  # float: failure (no bootstrapping)
    truncated: jnp.ndarray  # float: time-out (bootstrap from the value)
    nonfinite: jnp.ndarray  # float: the physics went non-finite this step and the env was reset
    key: jnp.ndarray
