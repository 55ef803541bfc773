"""Reference-aligned tracking and physical agreement (paper Sec. IV-A, Table II).

Per gait and direction (forward: the original reference, condition 0; backward: its time reversal,
condition 1), ``trajectories`` rollouts start at evenly spaced reference frames and run for one clip
duration; the command is the reference's at every frame (``command.follow_reference``), the actor is
deterministic and guidance, randomization and noise are off. Every step is compared with the reference
frame it was taken against (APEX's reward convention); only steps before an env's first termination
count. Metrics (RMSE):

* q: the 12 joint angles (rad); h: base height (m); x_ee: the four feet's 12 coordinates, base-relative
  in the heading frame (m); Cmd: base-frame (vx, vy, wz) minus the command, the three components pooled
  without normalization;
* Force: heading-frame contact force against the label (N) on stance feet of stable-support, valid
  frames; Load: vertical load share on the same feet; TD: 3-D touchdown impulse (N s) over the 0.1 s
  windows of valid reference touchdowns.

Every RMSE pools the components of a vector quantity as samples (:mod:`~omnimimic_jax.evaluation.metrics`),
as the paper's Cmd does explicitly and its q does over the 12 angles: x_ee is the RMSE of 12 coordinates,
Force and TD of the 3 components of each scored foot. The per-foot Euclidean RMSE (the norm of a foot's
3-D error as one sample), which evaluations before ``RMSE_POOLING`` reported, is exactly sqrt(3) times
these (the masks are per foot).

The simulated forces are each control step's mean over its substeps (``EnvConfig.step_mean_foot_force``),
so a window's impulse is the contact impulse the robot received, touchdowns inside a step included.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from omnimimic_jax.core import frames
from omnimimic_jax.env.config import EnvConfig, evaluation_config
from omnimimic_jax.env.go2 import Go2Env
from omnimimic_jax.env.state import EnvState, Reference
from omnimimic_jax.evaluation import metrics
from omnimimic_jax.evaluation.rollout import rollout

DIRECTIONS = {"forward": 0, "backward": 1}  # condition index of each direction
KINEMATIC = ("q", "h", "x_ee", "cmd")
PHYSICAL = ("force", "load", "td")
# How Force, Load and TD sample the simulated contact forces, saved with the results (evaluations
# without it, before this was introduced, used the step-end sample).
FORCE_SAMPLE = "step_mean"
# How the RMSEs treat the x, y, z of a foot's position, force and impulse error, saved likewise
# (earlier evaluations took each foot's Euclidean error as one sample: sqrt(3) times these).
RMSE_POOLING = "components"


def reference_tracking_config(config: EnvConfig) -> EnvConfig:
    cfg = evaluation_config(config, start="reference")
    command = dataclasses.replace(cfg.command, follow_reference=True)
    return dataclasses.replace(cfg, command=command, step_mean_foot_force=True)


@struct.dataclass
class TrackingRecord:
    """Per-step squared errors [T, B, ...] and the masks of the physical ones."""

    q: jnp.ndarray  # [T, B, 12] rad^2
    h: jnp.ndarray  # [T, B] m^2
    x_ee: jnp.ndarray  # [T, B, 4, 3] m^2
    cmd: jnp.ndarray  # [T, B, 3]
    force: jnp.ndarray  # [T, B, 4, 3] N^2
    load: jnp.ndarray  # [T, B, 4]
    support: jnp.ndarray  # [T, B, 4] feet scored by Force and Load
    td: jnp.ndarray  # [T, B, 4, 3] (N s)^2
    td_window: jnp.ndarray  # [T, B, 4] a valid touchdown window ended at this step
    done: jnp.ndarray  # [T, B]


def _pose_and_yaw(nxt: EnvState) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """``measured_pose`` and the base yaw [B, 1] (rad) it rotated the feet by."""
    qpos = nxt.data.qpos
    yaw = frames.quat_yaw(qpos[:, 3:7])[:, None]
    feet = frames.world_to_heading(nxt.last_foot_pos - qpos[:, None, :3], yaw)
    return qpos[:, 7:], qpos[:, 2], feet, yaw


def measured_pose(nxt: EnvState) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """What q, h and x_ee compare after a step (batched): the joint angles [B, 12] (rad), the base height
    [B] (m) and the four feet [B, 4, 3] (m), base-relative in the heading frame."""
    return _pose_and_yaw(nxt)[:3]


def tracking_record(env: Go2Env, state: EnvState, nxt: EnvState) -> TrackingRecord:
    """Squared errors of the state after one step against the reference frame the step used."""
    t, ref = env.tables, state.ref
    idx = (ref.gait, ref.condition, ref.frame)
    ref_qpos = t.qpos[idx]
    joints, height, feet, yaw = _pose_and_yaw(nxt)
    measured = env.measured_foot_force(nxt.foot_force, nxt.foot_force_step_mean)
    force = frames.world_to_heading(measured, yaw)
    fz = jnp.maximum(measured[..., 2], 0.0)
    total = fz.sum(-1, keepdims=True)
    share = jnp.where(total > 0, fz / jnp.maximum(total, 1e-9), 0.0)
    support = t.contact[idx] * (t.stable_support[idx] * t.valid[idx])[:, None]
    # A touchdown window ends at this step when its timer ran out and no new one starts (the env's rule).
    starts = t.touchdown_valid[idx] > 0.5
    ended = (state.impulse_timer == 1) & ~starts
    return TrackingRecord(
        q=(joints - ref_qpos[:, 7:]) ** 2,
        h=(height - ref_qpos[:, 2]) ** 2,
        x_ee=(feet - t.feet_heading[idx]) ** 2,
        cmd=(nxt.base_velocity - state.command) ** 2,
        force=(force - t.force_heading[idx]) ** 2,
        load=(share - t.load_share[idx]) ** 2,
        support=support,
        td=(nxt.impulse_accum - nxt.impulse_ref) ** 2,
        td_window=ended.astype(jnp.float32),
        done=nxt.done,
    )


def start_frames(num_frames: int, trajectories: int) -> np.ndarray:
    """Evenly spaced start frames over the clip: floor(k N / n), k = 0 .. n-1."""
    return (np.arange(trajectories) * num_frames) // trajectories


def scores(rec: TrackingRecord, steps: int | None = None) -> dict[str, float]:
    """RMSE of every metric over the first ``steps`` steps (default: all) before each env's first
    termination."""
    n = steps or np.asarray(rec.done).shape[0]
    r = {k: np.asarray(getattr(rec, k))[:n] for k in ("q", "h", "x_ee", "cmd", "force", "load", "td")}
    alive = metrics.alive_mask(np.asarray(rec.done)[:n])
    support = np.asarray(rec.support)[:n] * alive[..., None]
    td_mask = np.asarray(rec.td_window)[:n] * alive[..., None]
    return {
        "q": metrics.masked_rmse(r["q"], alive),
        "h": metrics.masked_rmse(r["h"], alive),
        "x_ee": metrics.masked_rmse(r["x_ee"], alive),
        "cmd": metrics.masked_rmse(r["cmd"], alive),
        "force": metrics.masked_rmse(r["force"], support),
        "load": metrics.masked_rmse(r["load"], support),
        "td": metrics.masked_rmse(r["td"], td_mask),
        "alive_fraction": float(alive.mean()),
    }


def evaluate_reference_tracking(
    env: Go2Env, actor, trajectories: int = 128, steps: int | None = None
) -> dict:
    """``{gait: {direction: scores}}`` plus per-gait and all-gait means (directions, then gaits), from
    one batched rollout of every (gait, direction, start frame). ``env`` must be built with
    :func:`reference_tracking_config`; ``steps`` defaults to each clip's length (one clip duration)."""
    if not (env.config.command.follow_reference and env.config.step_mean_foot_force):
        raise ValueError(
            "the env must follow the reference command and measure step-mean foot forces: build it with "
            "reference_tracking_config"
        )
    groups = [(g, d) for g in range(len(env.config.gaits)) for d in DIRECTIONS]
    lengths = {g: steps or int(env.tables.num_frames[g]) for g, _ in groups}
    gait = np.repeat([g for g, _ in groups], trajectories)
    condition = np.repeat([DIRECTIONS[d] for _, d in groups], trajectories)
    start = np.concatenate([start_frames(int(env.tables.num_frames[g]), trajectories) for g, _ in groups])
    refs = Reference(gait=jnp.asarray(gait), condition=jnp.asarray(condition), frame=jnp.asarray(start))
    rec = rollout(env, actor, refs, jnp.zeros((len(gait), 3)), max(lengths.values()), record=tracking_record)
    per_gait: dict = {}
    for k, (g, d) in enumerate(groups):
        part = slice(k * trajectories, (k + 1) * trajectories)
        group = jax.tree.map(lambda x, part=part: np.asarray(x)[:, part], rec)
        per_gait.setdefault(env.config.gaits[g], {})[d] = scores(group, lengths[g])
    names = KINEMATIC + PHYSICAL
    by_metric = {k: {g: {d: v[k] for d, v in dirs.items()} for g, dirs in per_gait.items()} for k in names}
    return {
        "per_gait": per_gait,
        "gait_mean": {
            gait: {k: float(np.mean(list(by_metric[k][gait].values()))) for k in names} for gait in per_gait
        },
        "mean": {k: metrics.mean_directions_then_gaits(by_metric[k]) for k in names},
        "force_sample": FORCE_SAMPLE,
        "rmse_pooling": RMSE_POOLING,
    }
