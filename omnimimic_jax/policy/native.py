"""Sim-to-sim: an exported policy in native MuJoCo (the C engine on the CPU, not MJX), NumPy only.

The loop is the training environment's, without anything that exists only in training: the actor
runs at 50 Hz on the observation of :mod:`omnimimic_jax.core.observation`; each control step applies the PD
law ``tau = clip(Kp (q_default + 0.25 a - q) - Kd qdot, +-effort)`` for 4 physics steps of 5 ms. The
physics is the same MJCF (``assets/go2/scene.xml``), but solved by MuJoCo C with converged settings
(Newton, 100 iterations, 50 line-search iterations) instead of MJX's two iterations, which is the
point of the comparison.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from omnimimic_jax.core import frames, robot
from omnimimic_jax.policy.deploy import NumpyPolicy

CONVERGED_ITERATIONS = 100
CONVERGED_LS_ITERATIONS = 50


@dataclasses.dataclass
class NativeSim:
    """One robot in native MuJoCo driven by ``policy``; mutable by nature (MjData), kept in one place."""

    policy: NumpyPolicy
    iterations: int = CONVERGED_ITERATIONS
    ls_iterations: int = CONVERGED_LS_ITERATIONS
    # s_r for a policy that sees the reference lead (env.actor_reference_lead): +1 the clip's own, -1 its
    # mirror image; read by every observation, so it may change between control steps.
    reference_lead: float = 1.0

    def __post_init__(self):
        self.model = mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
        self.model.opt.iterations = self.iterations
        self.model.opt.ls_iterations = self.ls_iterations
        self.data = mujoco.MjData(self.model)
        self.hip_bodies = np.array([self.model.body(name).id for name in robot.HIP_BODIES])
        if not np.isclose(self.model.opt.timestep, self.policy.control_dt / robot.SUBSTEPS):
            raise ValueError(
                f"{robot.SCENE_XML}: timestep {self.model.opt.timestep} s, but the policy "
                f"{self.policy.source} runs at {self.policy.control_dt} s per {robot.SUBSTEPS} substeps"
            )
        self.reset()

    def reset(self) -> None:
        """Default pose at rest, feet just touching the floor (the env's "standing" start), zero last
        action."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
        self.data.qpos[7:] = self.policy.default_joint_pos
        self.data.qpos[2] = robot.standing_base_height(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        self.last_action = np.zeros(robot.NUM_JOINTS)
        self.cycle_progress = 0.0  # the clip clock's p (used by a policy that sees it)

    def observation(self, command, gait: str) -> np.ndarray:
        d = self.data
        lin_vel_body = frames.base_linear_velocity(d.qpos[3:7], d.qvel)
        return self.policy.observation(
            d.qvel[3:6],
            d.qpos[3:7],
            d.qpos[7:],
            d.qvel[6:],
            self.last_action,
            command,
            gait,
            lin_vel_body,
            self.cycle_progress,
            self.reference_lead,
        )

    def control_step(self, command, gait: str) -> np.ndarray:
        """One 50 Hz step: observe, act, 4 physics steps of the PD law; returns the action."""
        action = self.policy.act(self.observation(command, gait))
        q_target = self.policy.joint_targets(action)
        for _ in range(robot.SUBSTEPS):
            self.data.ctrl[:] = self.policy.pd_torque(q_target, self.data.qpos[7:], self.data.qvel[6:])
            mujoco.mj_step(self.model, self.data)
        self.last_action = action
        if self.policy.stride_periods is not None:
            self.cycle_progress = self.policy.advance_clock(self.cycle_progress, gait)
        return action

    def base_velocity(self) -> np.ndarray:
        """(vx, vy) in the base frame (m/s) and the yaw rate wz (rad/s): what commands specify."""
        v = frames.base_linear_velocity(self.data.qpos[3:7], self.data.qvel)
        return np.array([v[0], v[1], self.data.qvel[5]])

    def fallen(self) -> bool:
        """A failure as training counts it (:func:`omnimimic_jax.core.robot.failure_flags` at the env's
        default thresholds): base box or a hip at the floor, or tilted beyond 60 degrees. Only the feet
        collide with the floor in this model, so the check is geometric in both engines."""
        rot = frames.quat_to_matrix(self.data.qpos[3:7])  # as the env measures it
        hip_z = self.data.xpos[self.hip_bodies, 2]
        return bool(any(robot.failure_flags(self.data.qpos[2], rot, hip_z)))
