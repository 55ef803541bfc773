"""Evaluation metrics of the paper (Sec. IV-A), as NumPy functions on recorded squared errors.

Conventions:
* Errors count only while an episode is alive: steps before its first termination (``alive_mask``).
* RMSEs pool every counted sample (and every component of a vector quantity) before the root.
* Gait scores average the directions (forward, backward) equally; all-gait scores average the gaits
  equally (``mean_directions_then_gaits``). Per-axis grid agreement pools each command's squared errors
  equally across gaits before the root, then averages over commands (``grid_agreement``).
"""

from __future__ import annotations

import numpy as np


def alive_mask(done: np.ndarray) -> np.ndarray:
    """[T, B] float: 1 for the steps strictly before each env's first ``done``, 0 from it on.

    At a done step the env has already auto-reset: its state (pose, forces) is the next episode's, so the
    done step itself is not scored (only its velocity and reward are kept from the ended episode).
    """
    done = np.asarray(done) > 0
    return (np.cumsum(done, axis=0) == 0).astype(np.float64)


def masked_rmse(sq_errors: np.ndarray, mask: np.ndarray) -> float:
    """sqrt(sum(sq * mask) / sum(mask)), ``mask`` broadcast over the trailing component axes of
    ``sq_errors`` (each component is a sample); NaN with no sample."""
    sq = np.asarray(sq_errors, dtype=np.float64)
    mask = np.asarray(mask, dtype=np.float64)
    m = np.broadcast_to(mask.reshape(mask.shape + (1,) * (sq.ndim - mask.ndim)), sq.shape)
    count = m.sum()
    return float(np.sqrt((sq * m).sum() / count)) if count > 0 else float("nan")


def mean_directions_then_gaits(values: dict[str, dict[str, float]]) -> float:
    """``values[gait][direction]``: the mean over directions within each gait, then over gaits."""
    return float(np.mean([np.mean(list(by_direction.values())) for by_direction in values.values()]))


def axis_agreement(rmse: np.ndarray, c_max: np.ndarray) -> np.ndarray:
    """Per-axis agreement (%) = 100 clip(1 - RMSE_axis / max|command_axis|, 0, 1)."""
    return 100.0 * np.clip(1.0 - np.asarray(rmse) / np.asarray(c_max), 0.0, 1.0)


def command_rmse(mse: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each command's axis RMSE from per-command, per-axis mean squared errors ``mse`` [G, C, 3] (gaits,
    commands, axes): per gait [G, C, 3], and all gaits [C, 3], each command's squared errors pooled
    equally across gaits before the root (paper Sec. IV-A). The grid agreements average these."""
    mse = np.asarray(mse, dtype=np.float64)
    return np.sqrt(mse), np.sqrt(np.mean(mse, axis=0))


def grid_agreement(mse: np.ndarray, c_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis agreement (%) on a command grid from ``mse`` [G, C, 3]: per gait [G, 3] and over all
    gaits [3], the :func:`command_rmse` averaged over commands."""
    per_gait, pooled = command_rmse(mse)
    return axis_agreement(per_gait.mean(axis=1), c_max), axis_agreement(pooled.mean(axis=0), c_max)


def sampled_agreement(mse: np.ndarray, c_max: np.ndarray, population: int) -> dict:
    """:func:`grid_agreement` estimated from a uniform sample without replacement of ``C`` of a grid's
    ``population`` commands, ``mse`` [G, C, 3], with its standard error: the sample's mean per-command
    RMSE is unbiased for the grid's, and its standard error is ``std(RMSE_c) / sqrt(C)`` times the finite
    population correction ``sqrt(1 - C / population)`` (0 when the sample is the whole grid). Agreement is
    linear in the mean RMSE away from its clip at 0 and 100 %, so the error scales by ``100 / c_max``.
    Returns the per-gait [G, 3] and all-gait [3] agreement (%) and their standard errors (percentage
    points)."""
    count = np.shape(mse)[1]
    if not 1 < count <= population:
        raise ValueError(f"a sample of {count} commands of {population}: expected 2..{population}")
    fpc = np.sqrt(1.0 - count / population)

    def estimate(rmse):  # [..., C, 3] -> agreement and standard error [..., 3]
        se = np.std(rmse, axis=-2, ddof=1) / np.sqrt(count) * fpc
        return axis_agreement(np.mean(rmse, axis=-2), c_max), 100.0 * se / np.asarray(c_max)

    per_gait_rmse, pooled = command_rmse(mse)
    per_gait, per_gait_se = estimate(per_gait_rmse)
    all_gaits, all_gaits_se = estimate(pooled)
    return {
        "per_gait": per_gait,
        "per_gait_se": per_gait_se,
        "all_gaits": all_gaits,
        "all_gaits_se": all_gaits_se,
    }


def meets_at_least(estimate: float, standard_error: float, bar: float, z: float = 2.0) -> bool | None:
    """Whether a sampled estimate (e.g. :func:`sampled_agreement`'s) is at or above ``bar``: True when
    ``estimate - z se >= bar``, False when ``estimate + z se < bar``, None when the interval holds the bar
    (the sample cannot tell; the whole grid must). With ``se`` 0 it is the plain comparison."""
    if estimate - z * standard_error >= bar:
        return True
    if estimate + z * standard_error < bar:
        return False
    return None


def marginal_agreement(mse: np.ndarray, commands: np.ndarray, c_max: np.ndarray) -> list[dict]:
    """Per axis, agreement (%) as a function of that axis's command value (the paper's Fig. 5 dashed
    curves): each command's squared errors pooled equally across gaits, the root, averaged over the
    commands sharing the value (i.e. over the other two axes). ``mse`` [G, C, 3], ``commands`` [C, 3].
    Returns ``[{"values": [...], "agreement": [...]}]`` for vx, vy, wz."""
    pooled = command_rmse(mse)[1]  # [C, 3]
    out = []
    for axis in range(3):
        values = np.unique(commands[:, axis])
        rmse = np.array([pooled[commands[:, axis] == v, axis].mean() for v in values])
        out.append({"values": values.tolist(), "agreement": axis_agreement(rmse, c_max[axis]).tolist()})
    return out
