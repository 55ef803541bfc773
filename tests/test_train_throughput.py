"""The training-throughput benchmark on the CPU: its row arithmetic against hand-computed numbers, and
its single-experiment and ``--stack`` paths end to end at four envs, so that a broken benchmark shows
here and not in a GPU call (the figures themselves are measured on the GPU)."""

import json

import pytest

from benchmarks import train_throughput
from experiments import configs


def _at_four_envs(bank_dir, *args):
    """The benchmark's rows for ``args`` at 4 envs, one timed iteration, without Brax."""
    common = ["--envs", "4", "--iterations", "1", "--brax-iterations", "0", "--bank", str(bank_dir)]
    return train_throughput.main([*args, *common])


def test_timing_row_rate_and_budget_from_hand_numbers():
    # 4096 envs x 24 steps = 98,304 steps in 0.25 s; 2400 iterations at 0.25 s = 10 min.
    row = train_throughput.timing_row(4096, 98_304, 0.25, 30.0, 2400, policies=4)
    assert list(row) == [
        "envs",
        "policies",
        "env_steps_per_s",
        "iteration_s",
        "compile_s",
        "budget_iterations",
        "budget_min",
    ]
    assert row["env_steps_per_s"] == pytest.approx(393_216.0)
    assert row["budget_min"] == pytest.approx(10.0)
    assert (row["envs"], row["policies"], row["compile_s"]) == (4096, 4, 30.0)


def test_stack_rejects_a_single_name():
    with pytest.raises(SystemExit):
        train_throughput.main(["--stack", "tracking_trot", "--brax-iterations", "0"])


def test_stack_times_the_policies_together_and_writes_the_row(tmp_path, bank_dir, capsys):
    out = tmp_path / "stacked.json"
    rows = _at_four_envs(bank_dir, "--stack", "tracking_trot", "tracking_pace", "--out", str(out))
    printed = capsys.readouterr().out
    assert "experiment tracking_trot + tracking_pace" in printed
    assert "2 x 4 envs:" in printed and "(all policies)" in printed
    saved = json.loads(out.read_text())
    assert saved["experiment"] == "tracking_trot + tracking_pace" and saved["rows"] == rows
    (row,) = rows
    cfg = configs.requested("tracking_trot", (), num_envs=4, bank_dir=str(bank_dir))
    steps = 2 * 4 * cfg.learner.ppo.steps_per_env  # both policies' steps count
    assert (row["envs"], row["policies"], row["total_envs"]) == (4, 2, 8)
    assert row["iteration_s"] > 0 and row["compile_s"] > 0
    assert row["env_steps_per_s"] == pytest.approx(steps / row["iteration_s"])
    assert row["budget_iterations"] == cfg.iterations
    assert row["budget_min"] == pytest.approx(cfg.iterations * row["iteration_s"] / 60.0)
    assert "rollout_s" not in row and "brax_env_steps_per_s" not in row  # per-phase and Brax: single only


def test_single_experiment_row_has_its_phases(bank_dir, capsys):
    (row,) = _at_four_envs(bank_dir, "--experiment", "tracking_trot")
    assert "     4 envs:" in capsys.readouterr().out
    cfg = configs.requested("tracking_trot", (), num_envs=4, bank_dir=str(bank_dir))
    assert row["env_steps_per_s"] == pytest.approx(4 * cfg.learner.ppo.steps_per_env / row["iteration_s"])
    assert all(row[k] > 0 for k in ("rollout_s", "advantage_s", "update_s", "compile_s"))
    assert "policies" not in row and "brax_env_steps_per_s" not in row
