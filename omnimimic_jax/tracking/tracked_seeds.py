"""Tracked forward labels (the paper's Sec. III-A, "Obtaining physical labels"): a reference-conditioned
tracking policy per source clip, trained with our PPO in our MJX env (experiments ``tracking_<gait>``),
then rolled out to record the forward seeds of the label bank.

The tracking policies only collect labels: they are never deployed and never initialize the final actor.
Their actor sees the robot state, the reference frame's motion features and l / (N - 1)
(``env.reference_observation``); episodes start from reference poses and velocities of the forward clip.

:func:`record_tracking` rolls a policy out deterministically (guidance, randomization and noise off) from
``starts`` evenly spaced frames, each to the clip's end, and keeps for every frame the measurement of the
latest start at least ``settle`` frames earlier (the earliest start for the first frames), from a rollout
still alive after that step (the step that ends an episode returns the next episode's reset state, so it
is not measured). The env must be built with :func:`recording_config` (forces averaged over each step's
substeps). Per reference frame l (the frame the step tracked):

* ``qpos`` [N, 19], ``qvel`` [N, 18]: the robot state after the step; ``qacc`` [N, 18] = (qvel after -
  qvel before) / dt, MuJoCo convention (world linear, body angular);
* ``tau`` [N, 12]: the applied actuator torque, mean over the step's substeps (N m);
* ``force`` [N, 4, 3]: foot contact forces, mean over the step's substeps (the step's contact impulse /
  dt, so that ``qacc``, ``tau`` and ``force`` describe the same interval; a step-end sample over-read the
  mean vertical force by 1.5-3.4 % on the four clips), rotated from the robot's heading at the step's end into
  the reference frame's heading (the bank stores forces in the world frame of the reference states, N);
  ``force_heading`` [N, 4, 3] the same in the heading frame; ``contact`` [N, 4] (mean fz > 1 N);
* ``jacobian_heading`` [N, 4, 3, 12]: contact-point Jacobians w.r.t. the joints, heading frame (what the
  guidance's force feedback uses);
* ``tracking_rmse`` [N]: joint-position tracking RMSE sqrt(mean_j (q_j - q^ref_j)^2) (rad), which sets the
  forward confidence exp(-rmse / 0.1) in the bank.

``write_seeds`` stores them as ``<dir>/<gait>.npz`` (atomically), the input of ``make labels SEEDS=tracked``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from omnimimic_jax.core import frames
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.env.config import EnvConfig, evaluation_config
from omnimimic_jax.env.go2 import Go2Env
from omnimimic_jax.env.state import EnvState, Reference
from omnimimic_jax.evaluation.rollout import rollout

SEED_KEYS = ("qacc", "force", "tau", "tracking_rmse")  # what the bank reads (experiments.make_labels)


def recording_config(config: EnvConfig) -> EnvConfig:
    """The env a tracking policy is recorded in: :func:`~omnimimic_jax.env.config.evaluation_config`
    (guidance, randomization and noise off; the clip's frame wraps instead of timing out) with the foot
    forces averaged over each control step's substeps."""
    return dataclasses.replace(evaluation_config(config), step_mean_foot_force=True)


def tracking_record(env: Go2Env, state: EnvState, nxt: EnvState) -> dict:
    """Per-step measurements of a batch of envs (``state`` before, ``nxt`` after the step), [B, ...]."""
    dt = env.config.control_dt
    ref = state.ref
    t = env.tables
    q_ref = t.qpos[ref.gait, ref.condition, ref.frame]  # [B, 19]
    ref_yaw = t.yaw[ref.gait, ref.condition, ref.frame]  # [B]
    data = nxt.data
    robot_yaw = frames.quat_yaw(data.qpos[:, 3:7])

    def jacobians(d, yaw):
        d = mjx.com_pos(env.model, mjx.kinematics(env.model, d))
        return env._foot_joint_jacobians(env.model, d, yaw)

    if not env.config.step_mean_foot_force:
        raise ValueError(
            "tracking_record needs the step-mean foot forces: build the env with "
            "omnimimic_jax.tracking.tracked_seeds.recording_config(config) (env.step_mean_foot_force = true)"
        )
    force_world = nxt.foot_force_step_mean
    force_heading = jax.vmap(frames.world_to_heading)(force_world, robot_yaw)
    return {
        "frame": ref.frame,
        "done": nxt.done,
        "qpos": data.qpos,
        "qvel": data.qvel,
        "qacc": (data.qvel - state.data.qvel) / dt,
        "tau": nxt.joint_torque,
        "force_heading": force_heading,
        "force": jax.vmap(frames.heading_to_world)(force_heading, ref_yaw),
        "contact": (force_world[..., 2] > env.config.physics_reward.contact_threshold).astype(jnp.float32),
        "jacobian_heading": jax.vmap(jacobians)(data, robot_yaw),
        "tracking_rmse": jnp.sqrt(jnp.mean((data.qpos[:, 7:] - q_ref[:, 7:]) ** 2, axis=-1)),
    }


def start_frames(num_frames: int, starts: int) -> np.ndarray:
    """``starts`` evenly spaced start frames in [0, N - 1)."""
    return np.unique(np.linspace(0, num_frames - 1, starts, endpoint=False).astype(np.int64))


def select_frames(records: dict, starts: np.ndarray, num_frames: int, settle: int) -> tuple[dict, np.ndarray]:
    """One measurement per reference frame from rollouts started at ``starts`` (records [T, K, ...], step
    s of rollout k tracks frame starts[k] + s). Frame l takes the latest start k with
    starts[k] <= l - settle (the earliest start where none is that early) whose rollout is alive after
    tracking l (a done step's record is the reset state of the next episode: not a measurement); returns
    (arrays [N, ...], the start used per frame [N]). Raises if a frame has no live rollout."""
    done = np.asarray(records["done"]) > 0  # [T, K]
    first_done = np.where(done.any(0), done.argmax(0), done.shape[0])
    chosen = np.full(num_frames, -1)
    for frame in range(num_frames):
        steps = frame - starts  # [K]
        alive = (steps >= 0) & (steps < first_done)
        settled = alive & (steps >= settle)
        pool = np.flatnonzero(settled) if settled.any() else np.flatnonzero(alive)[:1]
        if pool.size:
            chosen[frame] = pool[np.argmax(starts[pool])]
    missing = np.flatnonzero(chosen < 0)
    if missing.size:
        shown = missing[:10].tolist()
        raise RuntimeError(
            f"the tracking policy fell before frames {shown}{'...' if missing.size > 10 else ''} "
            f"({missing.size} of {num_frames}) in every rollout: train it longer or use more starts"
        )
    steps = np.arange(num_frames) - starts[chosen]
    out = {k: np.asarray(v)[steps, chosen] for k, v in records.items() if k not in ("frame", "done")}
    assert np.array_equal(np.asarray(records["frame"])[steps, chosen], np.arange(num_frames))
    return out, starts[chosen]


def record_tracking(env: Go2Env, actor, gait: str, starts: int = 8, settle: int = 25) -> dict:
    """Forward seeds of ``gait`` from deterministic rollouts of ``actor`` (see the module docstring).
    ``env`` must be the tracking policy's env with :func:`recording_config` (the clip's frame then wraps
    instead of timing out; the wrapped steps are not used)."""
    g = env.config.gaits.index(gait)
    n = int(env.tables.num_frames[g])
    first = start_frames(n, starts)
    k = len(first)
    refs = Reference(
        gait=jnp.full(k, g, jnp.int32), condition=jnp.zeros(k, jnp.int32), frame=jnp.asarray(first, jnp.int32)
    )
    commands = env.tables.command[g, 0, first]  # overwritten by follow_reference
    records = jax.device_get(rollout(env, actor, refs, commands, n - 1, record=tracking_record))
    out, used = select_frames(records, first, n - 1, settle)
    # The last frame has no step tracking it: repeat the one before (a time-out frame in training too).
    out = {key: np.concatenate([v, v[-1:]]) for key, v in out.items()}
    out["start_frame"] = np.concatenate([used, used[-1:]])
    return out


def write_seeds(directory: Path | str, gait: str, seeds: dict, meta: dict) -> Path:
    """``directory/<gait>.npz`` with every recorded array and ``meta`` (strings), written atomically."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{gait}.npz"
    arrays = {k: np.asarray(v, dtype=np.float64 if k in SEED_KEYS else np.float32) for k, v in seeds.items()}
    arrays |= {f"meta_{k}": np.asarray(str(v)) for k, v in meta.items()}
    return write_atomic(path, lambda fh: np.savez_compressed(fh, **arrays))
