"""Command-grid protocol: exact commands, terminal-velocity hold, pooled RMSE."""

import ctypes.util
import json
import os
from pathlib import Path

import numpy as np
import pytest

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


def test_a_sample_of_the_fine_grid_is_a_seeded_subset_in_grid_order():
    full = grid.grid_commands((41, 41, 31))
    sample = grid.sample_commands((41, 41, 31), 2048, seed=3)
    assert sample.shape == (2048, 3) and len(np.unique(sample, axis=0)) == 2048  # without replacement
    rows = [np.flatnonzero((full == c).all(axis=1)) for c in sample[:50]]
    assert all(len(r) == 1 for r in rows) and np.all(np.diff(np.concatenate(rows)) > 0)  # the grid's order
    np.testing.assert_array_equal(sample, grid.sample_commands((41, 41, 31), 2048, seed=3))
    assert not np.array_equal(sample, grid.sample_commands((41, 41, 31), 2048, seed=4))
    np.testing.assert_array_equal(grid.sample_commands((3, 2, 1), 6), grid.grid_commands((3, 2, 1)))
    with pytest.raises(ValueError, match="a sample of 7 commands from a grid of 6"):
        grid.sample_commands((3, 2, 1), 7)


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
    # A report from before --native-solver ran the converged setting, and says so.
    assert "native solver 100 iterations, 50 line-search iterations (converged)" in text
    mjx_like = markdown(result | {"native_solver": {"iterations": 2, "ls_iterations": 4}})
    assert "native solver 2 iterations, 4 line-search iterations." in mjx_like


def test_sim2sim_score_names_each_fall_and_the_solver_option_is_checked():
    import argparse

    from experiments.sim2sim import score, solver_setting

    # Three commands, 60 steps; the second ends at step 55, the third runs out: one fall, at step 55.
    commands = np.array([[0.0, 0.0, 0.0], [1.0, -1.0, 0.75], [0.0, 1.0, 0.0]])
    velocity = np.zeros((60, 3, 3))
    result = score(velocity, np.array([60, 55, 60]), commands)
    assert result["falls"] == 1 and result["fallen"] == [{"command": [1.0, -1.0, 0.75], "step": 55}]
    assert solver_setting("2,4") == (2, 4)
    for bad in ("2", "2,4,8", "0,4", "a,b"):
        with pytest.raises(argparse.ArgumentTypeError, match="ITERATIONS,LS_ITERATIONS"):
            solver_setting(bad)


def test_sim2sim_reads_a_run_directory(tmp_path, bank_dir):
    """``experiments.sim2sim RUN_DIR``: the run's ``policy/`` export and its ``config.json`` (as a sweep
    variant's directory holds them), here one command of one gait for a few steps in both engines."""
    import shutil

    from experiments import sim2sim

    shipped = Path(__file__).parents[1] / "assets" / "policies" / "trot_pace_canter_pronk"
    run = tmp_path / "run"
    (run / "policy").mkdir(parents=True)
    shutil.copy(shipped / "config.json", run / "config.json")
    for name in ("policy.json", "policy.npz"):
        shutil.copy(shipped / name, run / "policy" / name)
    out = tmp_path / "sim2sim.json"
    args = [str(run), "--gaits", "trot", "--subset", "4", "--steps", "60", "--out", str(out)]
    result = sim2sim.main([*args, "--bank", str(bank_dir), "--native-solver", "2,4"])
    assert result["policy"] == str(run / "policy") and result["commands"] == [[0.0, 0.0, 0.0]]
    assert result["native_solver"] == {"iterations": 2, "ls_iterations": 4}
    assert set(result["gaits"]) == {"trot"} and json.loads(out.read_text())["steps"] == 60
    assert out.with_suffix(".md").is_file()


def test_qualitative_success_by_hand():
    from omnimimic_jax.evaluation.filmstrip import qualitative_success

    assert qualitative_success([1, 1, 1], [0.8, 0.6, 0.9])
    assert not qualitative_success([1, 1, 1], [0.8, 0.04, 0.97])  # vy below half the command
    assert not qualitative_success([-1, 1, -1], [0.8, 0.9, -0.9])  # vx has the wrong sign
    assert qualitative_success([-1, -1, 1], [-0.5, -0.5, 0.5])  # exactly half counts


def test_filmstrip_panel_draws_the_last_pose_opaque_and_ghosts_earlier_ones():
    import mujoco

    from omnimimic_jax.core import robot
    from omnimimic_jax.evaluation import filmstrip

    # Skip only where the headless backend's library is not installed; any other failure is a failure.
    backend = os.environ.get("MUJOCO_GL", "egl")
    library = {"egl": "EGL", "osmesa": "OSMesa", "glfw": "GL"}.get(backend)
    if library is not None and ctypes.util.find_library(library) is None:
        pytest.skip(f"MUJOCO_GL={backend}: lib{library} is not installed, no headless OpenGL here")
    renderer = filmstrip.FilmstripRenderer(size=(96, 128))
    model = mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    qpos = np.tile(data.qpos, (150, 1))
    qpos[:, 0] = np.linspace(0.0, 1.5, 150)  # walking forward 1.5 m in 3 s
    panel = renderer.panel(qpos, control_dt=0.02)
    assert panel.shape == (96, 128, 3) and panel.dtype == np.uint8
    # Same camera as the panel's: the final pose's robot pixels are exactly the single render's.
    steps = [min(149, max(0, round(t / 0.02) - 1)) for t in filmstrip.POSE_TIMES_S]
    camera = renderer._camera(qpos[steps, :3])
    last, last_mask = renderer._render_pose(qpos[steps[-1]], camera)
    _, first_mask = renderer._render_pose(qpos[steps[0]], camera)
    assert last_mask.sum() > 50
    np.testing.assert_array_equal(panel[last_mask], last[last_mask])
    # A ghost: where only the first pose is, the panel is between the background and that pose.
    ghost = first_mask & ~last_mask
    assert ghost.sum() > 20
    diff_bg = np.abs(panel[ghost].astype(int) - last[ghost].astype(int)).sum()
    assert diff_bg > 0  # the earliest pose left a trace
    renderer.close()
