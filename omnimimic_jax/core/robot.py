"""Unitree Go2 constants: joint order, default pose, limits, PD gains and timing. The one source for them.

Joint order everywhere (actions, observations, labels, exports) is legs (FL, FR, RL, RR), each
(hip, thigh, calf): the order of the joints in ``assets/go2/go2.xml`` and of the APEX motion files.
``tests/test_robot.py`` checks every constant here against the compiled MJCF.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

ASSET_DIR = Path(__file__).resolve().parents[2] / "assets" / "go2"
ROBOT_XML = ASSET_DIR / "go2.xml"  # robot only: Pinocchio reads this file
SCENE_XML = ASSET_DIR / "scene.xml"  # robot + floor: MuJoCo / MJX read this file

LEGS = ("FL", "FR", "RL", "RR")
JOINT_KINDS = ("hip", "thigh", "calf")
JOINT_NAMES = tuple(f"{leg}_{kind}_joint" for leg in LEGS for kind in JOINT_KINDS)
FOOT_SITES = tuple(f"{leg}_foot" for leg in LEGS)
BASE_BODY = "base"
IMU_SITE = "imu"
NUM_JOINTS = 12
NUM_FEET = 4
NQ = 19  # 7 free-joint coordinates + 12 joints
NV = 18  # 6 free-joint velocities + 12 joints

# Default standing pose (rad), APEX go2_config: hip +-0.1 (left +), thigh 0.8 front / 1.0 rear, calf -1.5.
DEFAULT_JOINT_POS = np.array(
    [0.1, 0.8, -1.5, -0.1, 0.8, -1.5, 0.1, 1.0, -1.5, -0.1, 1.0, -1.5], dtype=np.float64
)
DEFAULT_BASE_HEIGHT = 0.30  # m, standing height of the home keyframe in scene.xml

# Limits from the unitree_ros go2_description URDF (see assets/go2/README.md).
EFFORT_LIMIT = np.tile([23.7, 23.7, 35.55], NUM_FEET)  # N m
VELOCITY_LIMIT = np.tile([30.1, 30.1, 20.07], NUM_FEET)  # rad/s
JOINT_LOWER = np.array([-1.0472, -1.5708, -2.7227] * 2 + [-1.0472, -0.5236, -2.7227] * 2)
JOINT_UPPER = np.array([1.0472, 3.4907, -0.83776] * 2 + [1.0472, 4.5379, -0.83776] * 2)

# PD law of APEX (apex_digest section 1): tau = Kp (q_default + 0.25 a - q) - Kd qdot, every joint.
KP = 20.0  # N m / rad
KD = 0.5  # N m s / rad
ACTION_SCALE = 0.25  # rad per unit action

PHYSICS_DT = 0.005  # s (200 Hz)
CONTROL_DT = 0.02  # s (50 Hz)
SUBSTEPS = 4  # physics steps per control step

FOOT_RADIUS = 0.022  # m, foot collision sphere
GRAVITY = 9.81  # m/s^2, magnitude (MuJoCo default)
BASE_HALF_EXTENTS = (0.1881, 0.04675, 0.057)  # m, the base box of the Go2 (visual geom)
HIP_BODIES = tuple(f"{leg}_hip" for leg in LEGS)

# What a fall is, in training (the env's episode end) and in native MuJoCo alike (EpisodeConfig's defaults).
BASE_CONTACT_HEIGHT = 0.005  # m: the base box's lowest corner below this = base contact
HIP_CONTACT_HEIGHT = 0.05  # m: a hip body below this = hip contact
TILT_COS_MAX = -0.5  # projected gravity z above this = tilted beyond 60 degrees
_BASE_CORNERS = np.array(np.meshgrid(*[[-1, 1]] * 3)).reshape(3, -1) * np.asarray(BASE_HALF_EXTENTS)[:, None]


def failure_flags(
    base_z,
    rot,
    hip_z,
    base_height_min: float = BASE_CONTACT_HEIGHT,
    hip_height_min: float = HIP_CONTACT_HEIGHT,
    tilt_cos_max: float = TILT_COS_MAX,
):
    """The three failures that end an episode, each alone: (base contact, hip contact, tilt).

    ``base_z`` (m) the base origin's height, ``rot`` [3, 3] the base-to-world rotation, ``hip_z`` [4] (m)
    the hip bodies' heights, NumPy or JAX arrays (the flags are of the same kind, so the jitted env and
    the native-MuJoCo loop share this). Base contact: the lowest of the base box's 8 corners (half
    extents ``BASE_HALF_EXTENTS``) below ``base_height_min``; hip contact: a hip below
    ``hip_height_min``; tilt: projected gravity's z (= -R[2, 2]) above ``tilt_cos_max`` (-0.5: tilted
    beyond 60 degrees). A deep crouch whose base clears the floor is not a fall."""
    base_lowest = (base_z + rot[2, :] @ _BASE_CORNERS).min()
    return base_lowest < base_height_min, hip_z.min() < hip_height_min, -rot[2, 2] > tilt_cos_max


def standing_base_height(model, data) -> float:
    """Base height (m) at which the default pose, upright, has its lowest foot sphere touching the floor.

    ``model``/``data``: a MuJoCo ``MjModel`` of the scene and an ``MjData`` whose ``qpos`` holds the
    default pose; its kinematics are recomputed here."""
    import mujoco

    mujoco.mj_kinematics(model, data)
    feet = data.site_xpos[[model.site(name).id for name in FOOT_SITES]]
    return float(data.qpos[2] - (feet[:, 2].min() - FOOT_RADIUS))


def total_mass(xml_path: Path | str | None = None) -> float:
    """Total mass of the robot model (kg), read with MuJoCo (the value every module uses)."""
    import mujoco

    return float(mujoco.MjModel.from_xml_path(str(xml_path or SCENE_XML)).body_mass.sum())


def mean_effort_limit() -> float:
    """Mean joint effort limit (N m): the torque scale of the label QP."""
    return float(EFFORT_LIMIT.mean())


def model_hash(xml_path: Path | str = ROBOT_XML) -> str:
    """SHA-256 of the robot MJCF text: stored in label banks so a bank built on another model is refused."""
    return hashlib.sha256(Path(xml_path).read_bytes()).hexdigest()
