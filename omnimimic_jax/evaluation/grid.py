"""Command-grid protocol (paper Sec. IV-A): commands on a Cartesian grid, one long rollout each,
velocity-tracking RMSE after a warm-up, with the terminal velocity held after an early termination."""

from __future__ import annotations

import itertools

import numpy as np

C_MAX = (2.0, 2.0, 1.5)  # m/s, m/s, rad/s
GRID_STEPS = 1602  # control steps per rollout
DISCARD_STEPS = 50  # the first 50 steps are not scored


def grid_commands(values_per_axis=(9, 9, 9), c_max=C_MAX) -> np.ndarray:
    """All commands of the grid [prod(values), 3]: ``linspace(-c, c, n)`` per axis, vx slowest."""
    axes = [np.linspace(-c, c, n) for n, c in zip(values_per_axis, c_max, strict=True)]
    return np.array(list(itertools.product(*axes)))


def sample_commands(values_per_axis, count: int, seed: int = 0, c_max=C_MAX) -> np.ndarray:
    """``count`` commands [count, 3] of :func:`grid_commands` drawn uniformly without replacement (seeded),
    in the grid's order: a random subset whose mean per-command RMSE estimates the whole grid's without
    bias (the fine grid's 52,111 commands a gait take about 11 h on two CPU cores; 2,048 take 15 min)."""
    commands = grid_commands(values_per_axis, c_max)
    if not 0 < count <= len(commands):
        raise ValueError(
            f"a sample of {count} commands from a grid of {len(commands)}: expected 1..{len(commands)}"
        )
    rows = np.random.default_rng(seed).choice(len(commands), size=count, replace=False)
    return commands[np.sort(rows)]


def hold_after_end(velocity: np.ndarray, end: np.ndarray) -> np.ndarray:
    """``velocity`` [T, B, 3] with each env's last live velocity held from its end index ``end`` [B]
    on (``end`` = T: never ended; ``end`` = 0: zero velocity throughout)."""
    t = np.arange(velocity.shape[0])[:, None]
    last = np.clip(end - 1, 0, velocity.shape[0] - 1)
    held = velocity[last, np.arange(velocity.shape[1])]  # [B, 3]
    out = np.where((t < end)[..., None], velocity, held[None])
    return np.where((end == 0)[None, :, None], 0.0, out)


def squared_errors(velocity: np.ndarray, commands: np.ndarray, end: np.ndarray, discard=DISCARD_STEPS):
    """Squared tracking errors [T - discard, B, 3] of the scored window."""
    v = hold_after_end(velocity, end)[discard:]
    return (v - commands[None]) ** 2


def per_command_axis_mse(sq_errors: np.ndarray) -> np.ndarray:
    """[B, 3]: each command's mean squared error per axis over its scored steps."""
    return np.mean(sq_errors, axis=0)


def grid_score(axis_mse: np.ndarray) -> float:
    """The Grid-9^3 score from per-command, per-axis MSEs [B, 3]: each command's RMSE over the three
    components (vx, vy, wz pooled without normalization), averaged over the commands."""
    return float(np.mean(np.sqrt(np.mean(axis_mse, axis=-1))))


def three_component_rmse(sq_errors: np.ndarray) -> float:
    """:func:`grid_score` of squared errors [T, B, 3] (every step counts equally)."""
    return grid_score(per_command_axis_mse(sq_errors))
