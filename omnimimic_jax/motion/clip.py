"""Reference clips: the kinematic targets of one gait under one condition (s_x, s_r).

A :class:`Clip` holds float64 NumPy arrays indexed by frame. It is a frozen pytree
(``flax.struct.dataclass``), so a stack of clips can be moved to the device as one tree.

Derived quantities and their schemes:

* Velocities and accelerations come from the positions alone, in MuJoCo's convention:
  ``v_{t+1/2} = mj_differentiatePos(q_t, q_{t+1}) / dt``; ``qvel_t = (v_{t-1/2} + v_{t+1/2}) / 2``;
  ``qacc_t = (v_{t+1/2} - v_{t-1/2}) / dt`` (central, second order); at the two ends second-order
  one-sided extrapolations ``qvel_0 = 1.5 v_{1/2} - 0.5 v_{3/2}`` and ``qacc_0 = 2 qacc_1 - qacc_2``
  (mirrored at the last frame). The scheme is symmetric, so reversing the clip and differencing again
  gives exactly ``(-qvel, +qacc)`` in reversed order.
* Feet are the foot-sphere centres from Pinocchio forward kinematics of ``assets/go2/go2.xml``; heading
  frame feet are ``R_yaw^T (p_foot - [x, y, h])``, the definition of the file's columns 22-33.
* Stance: the sphere's lowest point at most ``STANCE_HEIGHT`` above the floor and its horizontal speed
  at most ``STANCE_SPEED``; stance and swing runs shorter than ``MIN_RUN_FRAMES`` are merged into their
  neighbours (removes one-frame flickers).
* Command (v_x, v_y, w_z): the base's heading-frame linear velocity and world yaw rate, averaged over a
  centred window of one stride (shifted inside the clip near its ends).
* Cycle progress (phase in [0, 1)): linear in time between consecutive touchdowns of the reference foot
  (FL), extrapolated with the mean stride before the first and after the last touchdown.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from flax import struct

from omnimimic_jax.core import frames, robot
from omnimimic_jax.motion import csv_format
from omnimimic_jax.motion.sources import ClipSpec

if TYPE_CHECKING:  # Pinocchio is needed to derive clips, not to import this module (GPU machines)
    from omnimimic_jax.core.dynamics import Go2Dynamics

STANCE_HEIGHT = 0.010  # m, lowest point of the foot sphere above the floor
STANCE_SPEED = 0.50  # m/s, horizontal foot speed (canter stance feet slide at 0.1-0.5 m/s)
MIN_RUN_FRAMES = 2  # shorter stance or swing runs are flicker
PHASE_FOOT = 0  # FL

FORWARD = (1, 1)
REVERSED = (-1, 1)
REFLECTED = (1, -1)
REVERSED_REFLECTED = (-1, -1)
CONDITIONS = (FORWARD, REVERSED, REFLECTED, REVERSED_REFLECTED)  # the bank's condition order


@struct.dataclass
class Clip:
    """One reference motion. Shapes: N frames; per-foot arrays in (FL, FR, RL, RR) order."""

    qpos: np.ndarray  # [N, 19] MuJoCo qpos: base xyz (m), quaternion (w, x, y, z), joints (rad)
    qvel: np.ndarray  # [N, 18] MuJoCo qvel: world linear (m/s), body angular (rad/s), joints (rad/s)
    qacc: np.ndarray  # [N, 18] time derivative of qvel
    base_lin_vel: np.ndarray  # [N, 3] body frame (m/s)
    base_ang_vel: np.ndarray  # [N, 3] body frame (rad/s)
    foot_pos_world: np.ndarray  # [N, 4, 3] foot-sphere centres (m)
    foot_pos_heading: np.ndarray  # [N, 4, 3] R_yaw^T (p_foot - [x, y, h]) (m)
    contact: np.ndarray  # [N, 4] bool, stance
    command: np.ndarray  # [N, 3] (v_x, v_y heading frame m/s, w_z rad/s)
    phase: np.ndarray  # [N] cycle progress in [0, 1)
    source_frame: np.ndarray  # [N] int, index of the forward frame this frame was made from
    gait: str = struct.field(pytree_node=False, default="")
    fps: float = struct.field(pytree_node=False, default=50.0)
    condition: tuple[int, int] = struct.field(pytree_node=False, default=FORWARD)  # (s_x, s_r)

    @property
    def num_frames(self) -> int:
        return int(self.qpos.shape[0])

    @property
    def dt(self) -> float:
        return 1.0 / self.fps

    @property
    def duration(self) -> float:
        return self.num_frames / self.fps

    @property
    def joint_pos(self) -> np.ndarray:
        return self.qpos[:, 7:]

    @property
    def joint_vel(self) -> np.ndarray:
        return self.qvel[:, 6:]


def qpos_from_rows(rows: np.ndarray) -> np.ndarray:
    """MuJoCo ``qpos`` [N, 19] from file rows [N, 40]; quaternions kept in one hemisphere."""
    quat = frames.canonical_hemisphere(frames.xyzw_to_wxyz(rows[:, csv_format.QUAT_XYZW]))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return np.concatenate(
        [
            rows[:, csv_format.BASE_XY],
            rows[:, csv_format.BASE_HEIGHT : csv_format.BASE_HEIGHT + 1],
            quat,
            rows[:, csv_format.JOINT_POS],
        ],
        axis=1,
    )


_MJ_MODEL: mujoco.MjModel | None = None


def _mj_model() -> mujoco.MjModel:
    global _MJ_MODEL
    if _MJ_MODEL is None:
        _MJ_MODEL = mujoco.MjModel.from_xml_path(str(robot.ROBOT_XML))
    return _MJ_MODEL


def half_step_velocities(qpos: np.ndarray, dt: float) -> np.ndarray:
    """``v_{t+1/2}`` [N-1, 18] by ``mj_differentiatePos`` between consecutive frames."""
    m = _mj_model()
    out = np.zeros((qpos.shape[0] - 1, m.nv))
    for t in range(qpos.shape[0] - 1):
        mujoco.mj_differentiatePos(m, out[t], dt, qpos[t], qpos[t + 1])
    return out


def differentiate(qpos: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(qvel, qacc)`` [N, 18] each, by the scheme in the module docstring."""
    half = half_step_velocities(qpos, dt)
    qvel = np.empty((qpos.shape[0], half.shape[1]))
    qvel[1:-1] = 0.5 * (half[:-1] + half[1:])
    qvel[0] = 1.5 * half[0] - 0.5 * half[1]
    qvel[-1] = 1.5 * half[-1] - 0.5 * half[-2]
    qacc = np.empty_like(qvel)
    qacc[1:-1] = (half[1:] - half[:-1]) / dt
    qacc[0] = 2 * qacc[1] - qacc[2]
    qacc[-1] = 2 * qacc[-2] - qacc[-3]
    return qvel, qacc


def central_difference(x: np.ndarray, dt: float) -> np.ndarray:
    """Time derivative along axis 0: central inside, second-order one-sided at the ends."""
    d = np.empty_like(x)
    d[1:-1] = (x[2:] - x[:-2]) / (2 * dt)
    d[0] = (-3 * x[0] + 4 * x[1] - x[2]) / (2 * dt)
    d[-1] = (3 * x[-1] - 4 * x[-2] + x[-3]) / (2 * dt)
    return d


def stance_schedule(foot_pos_world: np.ndarray, dt: float) -> np.ndarray:
    """Stance mask [N, 4] from foot-sphere centres [N, 4, 3] (thresholds in the module docstring)."""
    lowest = foot_pos_world[..., 2] - robot.FOOT_RADIUS
    speed = np.linalg.norm(central_difference(foot_pos_world, dt)[..., :2], axis=-1)
    raw = (lowest <= STANCE_HEIGHT) & (speed <= STANCE_SPEED)
    return np.stack([_merge_short_runs(raw[:, j], MIN_RUN_FRAMES) for j in range(raw.shape[1])], 1)


def _merge_short_runs(mask: np.ndarray, min_len: int) -> np.ndarray:
    """Flip interior runs shorter than ``min_len`` to the value of their neighbours."""
    out = mask.copy()
    edges = np.flatnonzero(np.diff(out.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [len(out)]])
    for start, stop in itertools.pairwise(bounds):
        if 0 < start and stop < len(out) and stop - start < min_len:
            out[start:stop] = ~out[start]
    return out


def touchdowns(contact: np.ndarray) -> np.ndarray:
    """Frames where a foot's contact goes from swing to stance, for a mask [N]."""
    return np.flatnonzero(~contact[:-1] & contact[1:]) + 1


def stride_frames(contact: np.ndarray) -> float:
    """Mean stride length in frames, from touchdowns of the reference foot of a stance mask [N, 4]."""
    td = touchdowns(contact[:, PHASE_FOOT])
    if td.size < 2:
        raise ValueError("fewer than two touchdowns of the reference foot: cannot find the stride")
    return float(np.mean(np.diff(td)))


def cycle_progress(contact: np.ndarray) -> np.ndarray:
    """Phase [N] in [0, 1): 0 at each touchdown of the reference foot, linear in between."""
    td = touchdowns(contact[:, PHASE_FOOT])
    period = stride_frames(contact)
    n = np.arange(contact.shape[0], dtype=np.float64)
    # Knots: touchdowns at integer cycle counts, extended by one mean stride at both ends.
    knots_t = np.concatenate([[td[0] - period], td, [td[-1] + period]])
    knots_c = np.arange(len(knots_t), dtype=np.float64)
    cycles = np.interp(n, knots_t, knots_c, left=np.nan, right=np.nan)
    before, after = n < knots_t[0], n > knots_t[-1]
    cycles[before] = (n[before] - knots_t[0]) / period
    cycles[after] = knots_c[-1] + (n[after] - knots_t[-1]) / period
    return np.mod(cycles, 1.0)


def command_window(contact: np.ndarray) -> int:
    """Odd window (frames) closest to one stride of a stance mask [N, 4]: the command average."""
    return 2 * round(stride_frames(contact) / 2) + 1


def centred_average(x: np.ndarray, window: int) -> np.ndarray:
    """Mean over a window of ``window`` frames (odd) centred on each frame; near the ends the window
    is shifted to lie inside the clip (a reversal-symmetric rule, so reversed clips average the same
    frames)."""
    n = x.shape[0]
    window = min(window, n - (1 - n % 2))
    half = window // 2
    c = np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(x, axis=0)])
    start = np.clip(np.arange(n) - half, 0, n - window)
    return (c[start + window] - c[start]) / window


def reference_command(qpos: np.ndarray, qvel: np.ndarray, window: int) -> np.ndarray:
    """Per-frame command [N, 3]: heading-frame (v_x, v_y) and world yaw rate, stride-averaged."""
    yaw = frames.quat_yaw(qpos[:, 3:7])
    v_heading = frames.world_to_heading(qvel[:, :3], yaw)
    rot = frames.quat_to_matrix(qpos[:, 3:7])
    yaw_rate = np.einsum("nij,nj->ni", rot, qvel[:, 3:6])[:, 2]
    raw = np.concatenate([v_heading[:, :2], yaw_rate[:, None]], axis=1)
    return centred_average(raw, window)


def clip_from_qpos(
    qpos: np.ndarray, fps: float, gait: str, dynamics: Go2Dynamics, window: int | None = None
) -> Clip:
    """Derive every field of a forward clip from its positions ``qpos`` [N, 19].

    ``window`` (frames, odd) sets the command average; by default one stride of the clip.
    """
    dt = 1.0 / fps
    qvel, qacc = differentiate(qpos, dt)
    rot = frames.quat_to_matrix(qpos[:, 3:7])
    feet = np.stack([dynamics.foot_positions(q) for q in qpos])
    yaw = frames.quat_yaw(qpos[:, 3:7])
    feet_heading = frames.world_to_heading(feet - qpos[:, None, 0:3], yaw[:, None])
    contact = stance_schedule(feet, dt)
    if window is None:
        window = command_window(contact)
    return Clip(
        qpos=qpos,
        qvel=qvel,
        qacc=qacc,
        base_lin_vel=np.einsum("nji,nj->ni", rot, qvel[:, :3]),
        base_ang_vel=qvel[:, 3:6].copy(),
        foot_pos_world=feet,
        foot_pos_heading=feet_heading,
        contact=contact,
        command=reference_command(qpos, qvel, window),
        phase=cycle_progress(contact),
        source_frame=np.arange(qpos.shape[0]),
        gait=gait,
        fps=fps,
        condition=FORWARD,
    )


def load_clip(motion_dir: Path, spec: ClipSpec, fps: float, dynamics: Go2Dynamics) -> Clip:
    """Read and derive the forward clip of ``spec`` from ``motion_dir``."""
    path = Path(motion_dir) / spec.file
    rows = csv_format.read_rows(path, spec.first_row, spec.last_row)
    try:
        return clip_from_qpos(qpos_from_rows(rows), fps, spec.gait, dynamics)
    except ValueError as err:
        raise csv_format.MotionFormatError(
            f"{path}: rows {spec.first_row}-{spec.last_row} ({spec.gait}): {err}"
        ) from err


def file_velocity_error(rows: np.ndarray, clip: Clip) -> dict[str, float]:
    """RMSE and max abs difference of the file's body-frame velocity columns from the derived ones."""
    d_lin = rows[:, csv_format.LIN_VEL] - clip.base_lin_vel
    d_ang = rows[:, csv_format.ANG_VEL] - clip.base_ang_vel
    return {
        "lin_rmse": float(np.sqrt(np.mean(d_lin**2))),
        "lin_max": float(np.abs(d_lin).max()),
        "ang_rmse": float(np.sqrt(np.mean(d_ang**2))),
        "ang_max": float(np.abs(d_ang).max()),
    }


def file_foot_error(rows: np.ndarray, clip: Clip) -> float:
    """RMSE (m) of forward-kinematics heading-frame feet against the file's columns 22-33."""
    file_feet = rows[:, csv_format.FEET_HEADING].reshape(-1, 4, 3)
    return float(np.sqrt(np.mean((clip.foot_pos_heading - file_feet) ** 2)))
