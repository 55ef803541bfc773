"""Force / Load / TD differences between two label banks of the same gait (e.g. variants R2 and R3).

The same quantities as the paper's physical-agreement metrics, computed label against label:
* Force: RMSE (N) of the yaw-aligned foot force over stance feet of valid frames;
* Load: RMSE of the vertical load share over stance feet of valid, loaded frames;
* TD: RMSE (N s) of the 3-D touchdown impulse over touchdowns valid in both banks.
Each RMSE pools the x, y, z components as samples (the convention of
:mod:`omnimimic_jax.evaluation.metrics`).
Conditions are selected by index (default: the backward ones, reversed and reversed-reflected).
"""

from __future__ import annotations

import numpy as np

from omnimimic_jax.core import frames

BACKWARD = (1, 3)


def _yaw_aligned(arrays, cond):
    yaw = frames.quat_yaw(arrays["qpos"][cond][:, 3:7])
    return frames.world_to_heading(arrays["foot_force"][cond], yaw[:, None])


def label_differences(a: dict, b: dict, conditions=BACKWARD) -> dict[str, float]:
    sq_force, sq_load, sq_td = [], [], []
    for c in conditions:
        valid = a["valid"][c] & b["valid"][c]
        stance = a["contact"][c] & valid[:, None]
        diff = _yaw_aligned(a, c) - _yaw_aligned(b, c)
        sq_force.append((diff[stance] ** 2).ravel())
        loaded = (a["load_share"][c].sum(-1) > 0) & (b["load_share"][c].sum(-1) > 0)
        mask = stance & loaded[:, None]
        sq_load.append((a["load_share"][c] - b["load_share"][c])[mask] ** 2)
        td = a["touchdown_valid"][c] & b["touchdown_valid"][c]
        sq_td.append(((a["touchdown_impulse"][c] - b["touchdown_impulse"][c])[td] ** 2).ravel())

    def rmse(parts):
        values = np.concatenate(parts)
        return float(np.sqrt(values.mean())) if values.size else float("nan")

    return {"force_rmse": rmse(sq_force), "load_rmse": rmse(sq_load), "td_rmse": rmse(sq_td)}
