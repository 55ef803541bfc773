"""The training-throughput benchmark on the CPU: its row arithmetic against hand-computed numbers, and
its single-experiment and ``--stack`` paths end to end at four envs, so that a broken benchmark shows
here and not in a GPU call; and the Brax comparison it runs: the ``device_put_replicated`` shim, the
Brax ``Env`` adapter and Brax's PPO trainer on it for two steps (the figures are measured on the GPU)."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from benchmarks import brax_ppo, train_throughput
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
    assert all(row[k] > 0 for k in ("rollout_s", "advantage_s", "update_s", "shuffle_s", "compile_s"))
    assert "policies" not in row and "brax_env_steps_per_s" not in row
    # --sweep K's variants (timed end to end in tests/test_sweep.py): the prior decay spread below its own.
    decays = [c.env.guidance.decay_base for c in train_throughput.sweep_configs("tracking_trot", 3, 4, None)]
    assert decays == pytest.approx([0.99, 0.989, 0.988])


@pytest.fixture
def had_device_put_replicated():
    """Whether JAX had ``device_put_replicated`` before the test (JAX >= 0.10 removed it; Brax 0.14.2
    calls it); a shim the test installs is removed afterwards, so later tests see JAX as it was."""
    had = hasattr(jax, "device_put_replicated")
    yield had
    if not had and hasattr(jax, "device_put_replicated"):
        del jax.device_put_replicated


def test_device_put_replicated_shim_stacks_on_a_device_axis(had_device_put_replicated):
    assert brax_ppo.install_device_put_replicated_shim() is (not had_device_put_replicated)
    assert brax_ppo.install_device_put_replicated_shim() is False  # there now
    devices = jax.local_devices()
    out = jax.device_put_replicated({"w": jnp.arange(3.0), "b": jnp.float32(2.0)}, devices)
    assert out["w"].shape == (len(devices), 3) and out["b"].shape == (len(devices),)
    np.testing.assert_array_equal(np.asarray(out["w"]), np.tile(np.arange(3.0), (len(devices), 1)))


def test_brax_adapter_sizes_and_reward_follow_the_env(trot_env):
    """The sizes the adapter declares are those its observations have; its one reward is the mean of
    the env's two groups (style, task) and ``done`` is the env's."""
    adapter = brax_ppo.make_brax_env(trot_env["env"])
    state = jax.jit(adapter.reset)(jax.random.PRNGKey(0))
    assert {key: obs.shape for key, obs in state.obs.items()} == adapter.observation_size
    assert adapter.observation_size["state"] == (trot_env["env"].actor_obs_size,)
    assert adapter.action_size == 12
    state = jax.jit(adapter.step)(state, jnp.full(12, 0.1))
    groups = np.asarray(state.pipeline_state.reward)
    assert float(state.reward) == pytest.approx(0.5 * groups[0] + 0.5 * groups[1])
    assert float(state.done) == float(state.pipeline_state.done)


def test_brax_ppo_trains_on_the_adapter_end_to_end(bank_dir, had_device_put_replicated):
    """Brax's own PPO trainer (with the shim, only its vmap wrapper, the adaptive-KL schedule and
    bootstrap on time-out) runs four epochs of 4 envs x 24 steps on our env and reports finite losses:
    the benchmark's Brax column cannot first fail in a GPU call."""
    result = brax_ppo.measure(num_envs=4, iterations=2, bank=str(bank_dir), epochs=2)
    assert result["shim"] is (not had_device_put_replicated)
    # 2 warm-up + 2 timed epochs of one iteration (4 envs x 24 steps) each, and no compile in the timed
    # ones (Brax's second epoch compiles again on this JAX: the guard caught it with one warm-up epoch).
    assert result["env_steps"] == 4 * configs.full_method().learner.ppo.steps_per_env * 4
    assert len(result["brax_sps_per_epoch"]) == 4 and result["brax_steady_epochs"] == 2
    losses = ("training/policy_loss", "training/v_loss", "training/entropy_loss", "training/total_loss")
    assert all(np.isfinite(result["training_metrics"][key]) for key in losses)
    assert result["brax_env_steps_per_s"] > 0


def test_the_compile_guard_fails_a_window_with_a_compile_and_passes_a_steady_one():
    from benchmarks import compile_guard

    f = jax.jit(lambda x: jnp.sin(x) * 2.0)
    f(jnp.ones(3)).block_until_ready()  # compiled before the window
    with compile_guard.no_compiles("steady"):
        for _ in range(3):
            f(jnp.ones(3)).block_until_ready()
    with pytest.raises(compile_guard.CompileInWindow, match=r"forced recompile: .*compile event"):
        with compile_guard.no_compiles("forced recompile"):
            f(jnp.ones(5)).block_until_ready()  # a new shape: traced and compiled again


def test_a_cut_off_benchmark_keeps_the_rows_it_measured(tmp_path, monkeypatch):
    # The single run is measured, then the sweep row dies (as a GPU call killed at its time limit):
    # the JSON already holds the single run's row, and it is a complete, readable file.
    row = train_throughput.timing_row(4096, 98_304, 0.25, 30.0, 2400)

    def dies(*args, **kwargs):
        raise RuntimeError("cut off")

    monkeypatch.setattr(train_throughput, "measure", lambda *args, **kwargs: dict(row))
    monkeypatch.setattr(train_throughput, "measure_sweep", dies)
    out = tmp_path / "throughput.json"
    argv = ["--envs", "4096", "--iterations", "1", "--brax-iterations", "0", "--sweep", "4"]
    with pytest.raises(RuntimeError, match="cut off"):
        train_throughput.main([*argv, "--out", str(out)])
    saved = json.loads(out.read_text())
    assert saved["rows"] == [row] and saved["experiment"] == "trot_pace_canter_pronk"
