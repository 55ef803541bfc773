"""Command-grid protocol: exact commands, terminal-velocity hold, pooled RMSE."""

import numpy as np

from experiments.sim2sim import subset_commands
from omnimimic_jax.evaluation import grid


def test_grid_commands_are_exact():
    c = grid.grid_commands()
    assert c.shape == (729, 3)
    np.testing.assert_allclose(np.unique(c[:, 0]), [-2, -1.5, -1, -0.5, 0, 0.5, 1, 1.5, 2])
    np.testing.assert_allclose(np.unique(c[:, 2]), np.arange(-1.5, 1.51, 0.375))
    np.testing.assert_allclose(c[0], [-2, -2, -1.5])
    np.testing.assert_allclose(c[1], [-2, -2, -1.125])  # wz fastest, vx slowest
    assert grid.grid_commands((41, 41, 31)).shape == (52111, 3)
    sub = subset_commands([2, 4, 6])
    assert sub.shape == (27, 3)
    np.testing.assert_allclose(np.unique(sub[:, 1]), [-1, 0, 1])
    np.testing.assert_allclose(np.unique(sub[:, 2]), [-0.75, 0, 0.75])


def test_terminal_velocity_is_held_after_an_end():
    v = np.arange(4 * 3 * 3, dtype=float).reshape(4, 3, 3)
    held = grid.hold_after_end(v, np.array([4, 2, 0]))
    np.testing.assert_array_equal(held[:, 0], v[:, 0])  # never ended
    np.testing.assert_array_equal(held[:2, 1], v[:2, 1])
    np.testing.assert_array_equal(held[2:, 1], np.stack([v[1, 1]] * 2))  # the last live step, held
    np.testing.assert_array_equal(held[:, 2], 0.0)  # ended before the first step


def test_rmse_per_command_then_averaged():
    # Two commands, three steps, no discard: errors (1, 0, 0) everywhere for the first, (0, 2, 2) for
    # the second until it ends after step 1, then held -> squared errors mean = (1 + 8) / 6.
    commands = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    v = np.zeros((3, 2, 3))
    v[:, 0, 0] = 1.0
    v[:, 1] = [1.0, -1.0, -1.0]
    v[2, 1] = [9.0, 9.0, 9.0]  # after the end: ignored (held)
    sq = grid.squared_errors(v, commands, np.array([3, 2]), discard=0)
    assert sq.shape == (3, 2, 3)
    # per command: sqrt(3 / 9) and sqrt(3 * 8 / 9) (vx, vy, wz pooled), then the mean over commands
    assert np.isclose(grid.three_component_rmse(sq), (np.sqrt(1 / 3) + np.sqrt(8 / 3)) / 2)
    np.testing.assert_allclose(grid.per_command_axis_mse(sq), [[1, 0, 0], [0, 4, 4]])


def test_sim2sim_markdown_table():
    from experiments.sim2sim import markdown

    cell = {"rmse": 0.5, "rmse_per_axis": [0.1, 0.2, 0.3], "falls": 1}
    result = {
        "policy": "p",
        "policy_iteration": 7,
        "policy_commit": "abc",
        "commands": [[0, 0, 0]] * 27,
        "steps": 1602,
        "gaits": {"trot": {"mjx": cell, "native": cell | {"rmse": 0.6}}},
        "mjx_mean_rmse": 0.5,
        "native_mean_rmse": 0.6,
    }
    text = markdown(result)
    assert "| trot | 0.5000 | 0.100 / 0.200 / 0.300 | 1 | 0.6000 |" in text
    assert "27 commands" in text and "| mean | 0.5000 | | | 0.6000 |" in text
