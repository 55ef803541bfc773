"""The paper's qualitative protocol: a gait from standing for the 8 sign combinations of (+-1 m/s,
+-1 m/s, +-1 rad/s), each command's mean base-frame velocity over 1-6 s (before any fall)."""

from __future__ import annotations

import itertools

import jax.numpy as jnp
import numpy as np

from omnimimic_jax.env.state import Reference
from omnimimic_jax.evaluation.rollout import first_done, pose_record, rollout

TRACKING_STEPS = 300  # 6 s
TRACKING_WINDOW = (50, 300)  # control steps: 1-6 s


def command_text(command) -> str:
    """A command of the protocol as written in its tables and captions: "(+1, -1, +1)"."""
    return "(" + ", ".join(f"{c:+.0f}" for c in command) + ")"


def velocity_text(velocity) -> str:
    """A mean velocity [3] as written beside its command: "(+0.73, +0.14, -0.06)"."""
    return "(" + ", ".join(f"{v:+.2f}" for v in velocity) + ")"


def command_tracking(env, actor, gait: str = "trot", poses: bool = False):
    """The gait from standing for the 8 sign combinations of (+-1, +-1, +-1): one dict per command with
    the mean body-frame velocity over 1-6 s. With ``poses``, also the qpos trajectories [T, 8, 19]."""
    combos = np.array(list(itertools.product((1.0, -1.0), repeat=3)))
    n = len(combos)
    g = env.config.gaits.index(gait)
    refs = Reference(
        gait=jnp.full(n, g, jnp.int32), condition=jnp.zeros(n, jnp.int32), frame=jnp.zeros(n, jnp.int32)
    )
    rec, qpos = rollout(env, actor, refs, jnp.asarray(combos), TRACKING_STEPS, record=pose_record)
    ends = first_done(rec.done)
    lo, hi = TRACKING_WINDOW
    out = []
    for b in range(n):
        stop = min(hi, int(ends[b]))
        vel = np.asarray(rec.base_velocity[lo:stop, b], np.float64) if stop > lo else np.full((1, 3), np.nan)
        mean = vel.mean(axis=0)
        out.append(
            {
                "command": combos[b].tolist(),
                "mean_velocity": mean.round(3).tolist(),
                "abs_error": np.abs(mean - combos[b]).round(3).tolist(),
                "fell_at_step": int(ends[b]) if ends[b] < TRACKING_STEPS else None,
            }
        )
    return (out, np.asarray(qpos)) if poses else out
