"""Rigid-body dynamics of the Go2 on the CPU (Pinocchio), in MuJoCo's coordinates.

Label generation needs ``M(q)``, ``C(q, v) v + g(q)``, the passive forces and the foot Jacobians.
Pinocchio computes them from the same ``assets/go2/go2.xml`` that MuJoCo simulates; every quantity
returned here is converted with :mod:`omnimimic_jax.core.frames` so that callers see MuJoCo's ``qpos``,
``qvel``, ``qacc`` and generalized forces only. ``tests/test_dynamics.py`` checks each against MuJoCo.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin

from omnimimic_jax.core import frames, robot


@dataclasses.dataclass(frozen=True)
class PassiveParams:
    """Per-dof passive parameters read from the MJCF: ``qfrc_passive = -damping * qvel``."""

    damping: np.ndarray  # [18] N m s / rad (zero on the free joint)
    armature: np.ndarray  # [18] kg m^2 (already inside M)
    frictionloss: np.ndarray  # [18] N m (must be zero: the QP has no model of dry friction)


class Go2Dynamics:
    """Pinocchio model of ``assets/go2/go2.xml`` with MuJoCo-convention accessors.

    Not a pytree and not jittable: it owns Pinocchio ``Model``/``Data`` objects and runs on the CPU.
    One instance per process (Pinocchio data is not thread-safe).
    """

    def __init__(self, xml_path: Path | str = robot.ROBOT_XML):
        self.xml_path = Path(xml_path)
        self.model = pin.buildModelFromMJCF(str(self.xml_path))
        self.data = self.model.createData()
        if (self.model.nq, self.model.nv) != (robot.NQ, robot.NV):
            raise ValueError(
                f"{self.xml_path}: expected a floating-base model with nq={robot.NQ}, nv={robot.NV}; "
                f"Pinocchio built nq={self.model.nq}, nv={self.model.nv}"
            )
        names = tuple(self.model.names[2:])  # 0 universe, 1 free joint
        if names != robot.JOINT_NAMES:
            raise ValueError(f"{self.xml_path}: joint order {names} differs from robot.JOINT_NAMES")
        self.foot_frame_ids = tuple(
            next(
                i
                for i, f in enumerate(self.model.frames)
                if f.name == site and f.type == pin.FrameType.OP_FRAME
            )
            for site in robot.FOOT_SITES
        )
        self.passive = _read_passive(self.xml_path)
        self.total_mass = float(sum(inertia.mass for inertia in self.model.inertias))

    # --- kinematics -------------------------------------------------------------------------------

    def _kinematics(self, qpos: np.ndarray) -> np.ndarray:
        q = frames.qpos_mj_to_pin(qpos)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return q

    def foot_positions(self, qpos: np.ndarray) -> np.ndarray:
        """World positions [4, 3] (m) of the foot-sphere centres at MuJoCo ``qpos`` [19]."""
        self._kinematics(qpos)
        return np.stack([self.data.oMf[i].translation.copy() for i in self.foot_frame_ids])

    def foot_jacobians(self, qpos: np.ndarray, offset_world: np.ndarray | None = None):
        """Point Jacobians [4, 3, 18] (MuJoCo coordinates) of the foot-sphere centres.

        With ``offset_world`` [3] the Jacobians are those of the points ``centre + offset_world``
        rigidly attached to the feet (e.g. ``(0, 0, -r)``: the contact point on flat ground).
        """
        q = self._kinematics(qpos)
        pin.computeJointJacobians(self.model, self.data, q)
        jacs = []
        for fid in self.foot_frame_ids:
            j6 = pin.getFrameJacobian(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
            j_lin = j6[:3]
            if offset_world is not None:
                # v_point = v_centre + w x r = v_centre - [r]x w.
                j_lin = j_lin - _skew(offset_world) @ j6[3:]
            jacs.append(frames.jacobian_pin_to_mj(qpos, j_lin))
        return np.stack(jacs)

    def com_jacobian(self, qpos: np.ndarray) -> np.ndarray:
        """Jacobian [3, 18] (MuJoCo coordinates) of the whole-body centre of mass (world frame)."""
        q = frames.qpos_mj_to_pin(qpos)
        jac_pin = pin.jacobianCenterOfMass(self.model, self.data, q)
        return frames.jacobian_pin_to_mj(qpos, jac_pin)

    # --- dynamics ---------------------------------------------------------------------------------

    def mass_and_bias(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(M, h)`` with ``h = C(q, v) v + g(q)`` [18] (MuJoCo's ``qfrc_bias``)."""
        q = frames.qpos_mj_to_pin(qpos)
        v = frames.qvel_mj_to_pin(qpos, qvel)
        m_pin = pin.crba(self.model, self.data, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        h_pin = pin.rnea(self.model, self.data, q, v, np.zeros(robot.NV))
        return (
            frames.mass_matrix_pin_to_mj(qpos, m_pin),
            frames.bias_pin_to_mj(qpos, qvel, m_pin, h_pin),
        )

    def passive_force(self, qvel: np.ndarray) -> np.ndarray:
        """``qfrc_passive`` [18] (N m): viscous joint damping ``-d qdot``."""
        return -self.passive.damping * qvel

    def model_hash(self) -> str:
        """SHA-256 of the MJCF text (see :func:`omnimimic_jax.core.robot.model_hash`)."""
        return robot.model_hash(self.xml_path)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _read_passive(xml_path: Path) -> PassiveParams:
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(xml_path))
    params = PassiveParams(
        damping=np.array(m.dof_damping, dtype=np.float64),
        armature=np.array(m.dof_armature, dtype=np.float64),
        frictionloss=np.array(m.dof_frictionloss, dtype=np.float64),
    )
    if np.any(params.frictionloss != 0):
        raise ValueError(
            f"{xml_path}: joint frictionloss must be 0 (label QP models viscous damping only); "
            f"got {params.frictionloss[6:]}"
        )
    return params
