"""The training loop on the CPU: CLI smoke run, exact resume, config overrides, two devices."""

import dataclasses
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from experiments import configs, train
from experiments import export as export_cli
from experiments import runs as runs_cli
from omnimimic_jax.core import provenance
from omnimimic_jax.core.errors import InputError
from omnimimic_jax.experiment import run as run_lib
from omnimimic_jax.experiment.config import find_config
from omnimimic_jax.experiment.progress import finished
from omnimimic_jax.learn.checkpoint import (
    RunCheckpoints,
    latest_run,
    read_portable,
    saved_iteration,
)
from omnimimic_jax.policy import export_format


def _final_state(run_dir, name="trot_pace_canter_pronk"):
    cfg = configs.from_dict(json.loads((run_dir / "config.json").read_text()))
    trainer = run_lib.build_trainer(cfg)
    like = trainer.init(np.zeros(2, dtype=np.uint32))
    state, saved_cfg = RunCheckpoints(run_dir / "checkpoints").restore(like)
    assert saved_cfg["name"] == name
    return state


def test_cli_smoke_run_and_exact_resume(tmp_path, bank_dir, capsys):
    def args(runs_dir, *extra):
        return [
            "trot_pace_canter_pronk",
            "--num-envs",
            "8",
            "--bank",
            str(bank_dir),
            "--runs-dir",
            str(runs_dir),
            *extra,
        ]

    # 4 iterations in one go ...
    last = train.main(args(tmp_path, "--iterations", "4", "--set", "checkpoint_every=2"))
    out = capsys.readouterr().out
    assert "it     4/4" in out and "steps/s" in out and "ETA" in out and "p 0.001" in out
    assert np.isfinite(last["style_reward"]) and last["iteration"] == 4
    (run_a,) = (tmp_path / "trot_pace_canter_pronk").iterdir()
    lines = (run_a / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == 4 and "task/lin_vel_tracking" in json.loads(lines[0])
    # Each gait's command following, one column a metric and gait (learn/gait_metrics.py).
    by_gait = [k for k in json.loads(lines[0]) if k.startswith("by_gait/")]
    assert len(by_gait) == 40 and "by_gait/lateral_gain_reversed/pronk" in by_gait
    assert (run_a / "config.json").is_file() and list((run_a / "tb").iterdir())
    # ... equal 2 iterations plus a resume for 2.
    train.main(args(tmp_path / "b", "--iterations", "2", "--set", "checkpoint_every=2"))
    (run_b,) = (tmp_path / "b" / "trot_pace_canter_pronk").iterdir()
    train.main(["trot_pace_canter_pronk", "--resume", str(run_b), "--iterations", "4"])
    assert "resumed" in capsys.readouterr().out
    # Both runs and the resume went through one compiled iteration (a restored state has exactly a fresh
    # one's types; one weak-typed leaf compiled it again on every resume).
    cfg_b = configs.from_dict(json.loads((run_b / "config.json").read_text()))
    assert run_lib.build_trainer(cfg_b)._compiled._cache_size() == 1
    a, b = _final_state(run_a), _final_state(run_b)
    assert int(a.iteration) == int(b.iteration) == 4
    assert float(a.control_steps) == float(b.control_steps) == 4 * 24
    for x, y in zip(jax_leaves(a.params), jax_leaves(b.params), strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(np.asarray(a.actor_stats.mean), np.asarray(b.actor_stats.mean))
    np.testing.assert_array_equal(np.asarray(a.env_state.data.qpos), np.asarray(b.env_state.data.qpos))
    # The latest checkpoint's actor is kept as an export; every invocation is logged with its commit.
    desc, arrays = export_format.read_export(run_b / "policy")
    assert desc["iteration"] == 4 and desc["network"]["kind"] == "smp"
    exported = export_format.actor_params(arrays)
    for x, y in zip(jax_leaves(exported), jax_leaves(b.params.actor), strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(arrays["obs_mean"], np.asarray(b.actor_stats.mean, dtype=np.float32))
    # experiments.export re-exports a kept checkpoint: the same arrays.
    export_cli.main([str(run_b), str(tmp_path / "exported"), "--step", "4"])
    desc2, arrays2 = export_format.read_export(tmp_path / "exported")
    assert desc2["iteration"] == 4 and sorted(arrays2) == sorted(arrays)
    for k in arrays:
        np.testing.assert_array_equal(arrays2[k], arrays[k])
    sessions = [json.loads(x) for x in (run_b / "sessions.jsonl").read_text().splitlines()]
    assert [x["start_iteration"] for x in sessions] == [0, 2] and all(x["commit"] for x in sessions)
    # A re-export names the session that trained to its step, not the tree it was exported from.
    assert desc2["commit"] == sessions[1]["commit"]
    log = run_b / "sessions.jsonl"
    log.write_text(
        json.dumps({**sessions[0], "commit": "first"})
        + "\n"
        + json.dumps({**sessions[1], "commit": "second"})
        + "\n"
    )
    assert [run_lib.session_commit(run_b, i) for i in (1, 2, 3, 4)] == ["first", "first", "second", "second"]
    assert run_lib.session_commit(tmp_path, 4) is None


def test_time_limit_stops_with_a_checkpoint_and_continue_chains_it(tmp_path, bank_dir, capsys, monkeypatch):
    common = ["--num-envs", "8", "--bank", str(bank_dir), "--runs-dir", str(tmp_path), "--continue"]
    chained = ["trot_pace_canter_pronk", *common, "--iterations", "2", "--time-limit", "0.01"]
    # Every look at the working tree finds a new commit (as when one lands while a long run trains).
    commits = iter(f"c{i}" for i in range(1000))
    monkeypatch.setattr(provenance, "commit", lambda: next(commits))
    # --continue with no run yet starts one; the time limit stops it after one iteration.
    assert not finished(tmp_path, "trot_pace_canter_pronk")  # no run yet
    last = train.main(chained)
    out = capsys.readouterr().out
    assert last["iteration"] == 1 and "time limit" in out
    assert re.search(r"ready after [\d.]+ s: .* env and trainer [\d.]+ s, reset [\d.]+ s", out)  # no restore
    assert not finished(tmp_path, "trot_pace_canter_pronk")  # 1 of 2
    (run,) = (tmp_path / "trot_pace_canter_pronk").iterdir()
    assert RunCheckpoints(run / "checkpoints").latest_step() == 1
    description = export_format.read_export(run / "policy")[0]
    session = json.loads((run / "sessions.jsonl").read_text().splitlines()[0])
    assert description["iteration"] == 1 and description["commit"] == session["commit"]  # the trainer's
    # The same command line again continues that run (no second run directory) and ends it.
    last = train.main(chained)
    out = capsys.readouterr().out
    assert last["iteration"] == 2 and f"resumed {run} at iteration 1" in out and "reset and restore" in out
    assert list((tmp_path / "trot_pace_canter_pronk").iterdir()) == [run]
    assert RunCheckpoints(run / "checkpoints").latest_step() == 2
    assert len((run / "metrics.jsonl").read_text().splitlines()) == 2
    assert finished(tmp_path, "trot_pace_canter_pronk")
    assert not finished(tmp_path, "trot_pace_canter_pronk", "apex_baseline")  # one has no run
    # The same questions as the job scripts ask them (exit status, the run printed).
    assert runs_cli.main(["finished", str(tmp_path), "trot_pace_canter_pronk"]) == 0
    assert runs_cli.main(["finished", str(tmp_path), "trot_pace_canter_pronk", "apex_baseline"]) == 1
    capsys.readouterr()
    assert runs_cli.main(["latest", str(tmp_path), "trot_pace_canter_pronk"]) == 0
    assert capsys.readouterr().out.strip() == str(run)
    assert runs_cli.main(["latest", str(tmp_path), "apex_baseline"]) == 1
    assert "apex_baseline: no run" in capsys.readouterr().err
    # Once it has ended, the same command line says so and trains nothing.
    last = train.main(chained)
    assert last["iteration"] == 2 and "has finished: iteration 2 of 2" in capsys.readouterr().out
    assert len((run / "metrics.jsonl").read_text().splitlines()) == 2
    # Settings unlike the run's are refused with the field named, before anything is trained.
    with pytest.raises(InputError, match=r"learner\.ppo\.learning_rate \(run: 0\.001, asked: 0\.0005\)"):
        train.main([*chained, "--set", "learner.ppo.learning_rate=0.0005"])
    with pytest.raises(SystemExit, match="not both"):
        train.main([*chained, "--resume", str(run)])
    assert latest_run(tmp_path / "nothing_here") is None


def test_a_run_keeps_its_policy_every_n_iterations_and_may_start_keeping_on_continue(tmp_path, bank_dir):
    """policy_history_every = N keeps the export of every N-th iteration beside the latest one; it changes
    what a run keeps, not what it trains, so --continue may set it on a run begun without it."""
    common = ["--num-envs", "8", "--bank", str(bank_dir), "--runs-dir", str(tmp_path), "--continue"]
    train.main(["trot_pace_canter_pronk", *common, "--iterations", "2"])  # no history
    (run,) = (tmp_path / "trot_pace_canter_pronk").iterdir()
    assert not (run / run_lib.HISTORY_DIR).exists()
    train.main(["trot_pace_canter_pronk", *common, "--iterations", "5", "--set", "policy_history_every=2"])
    assert list((tmp_path / "trot_pace_canter_pronk").iterdir()) == [run]  # continued, not a new run
    history = sorted(p.name for p in (run / run_lib.HISTORY_DIR).iterdir())
    assert history == ["iteration_00004"]  # 3 and 5 are not multiples of 2; 2 was trained without it
    kept, kept_arrays = export_format.read_export(run / run_lib.HISTORY_DIR / "iteration_00004")
    # A kept export finds its run's config two levels up (the probes and evaluate take it as a policy).
    assert find_config(run / run_lib.HISTORY_DIR / "iteration_00004").name == "trot_pace_canter_pronk"
    latest, latest_arrays = export_format.read_export(run / "policy")
    assert kept["iteration"] == 4 and latest["iteration"] == 5
    assert json.loads((run / "config.json").read_text())["policy_history_every"] == 2
    changed = [k for k in kept_arrays if not np.array_equal(kept_arrays[k], latest_arrays[k])]
    assert any(k.startswith("actor/") for k in changed)  # iteration 5's update moved the actor
    # Counts below their least value are refused before anything is built, naming the field.
    for bad, expected in (("policy_history_every=-1", r"\[0, inf\)"), ("checkpoint_every=0", r"\[1, inf\)")):
        with pytest.raises(InputError, match=rf"{bad.split('=')[0]} = -?\d+; expected in {expected}"):
            train.main(["trot_pace_canter_pronk", *common[:-1], "--iterations", "1", "--set", bad])
    with pytest.raises(InputError, match=r"num_envs = 0; expected in \[1, inf\)"):
        train.main(["trot_pace_canter_pronk", *common[2:-1], "--num-envs", "0", "--iterations", "1"])
    assert list((tmp_path / "trot_pace_canter_pronk").iterdir()) == [run]  # nothing written for them


def test_portable_state_continues_a_run_on_another_machine(tmp_path, bank_dir, capsys):
    """Only config, logs and portable.npz travel: --resume continues from them (fresh env states)."""
    import shutil

    import jax

    common = ["--num-envs", "8", "--bank", str(bank_dir), "--runs-dir", str(tmp_path)]
    # The paper's settings: DOCE ungated (the full method gates its expansion; see below).
    train.main(["paper_literal", *common, "--iterations", "2", "--set", "checkpoint_every=2"])
    (run,) = (tmp_path / "paper_literal").iterdir()
    saved = _final_state(run, "paper_literal")
    carried = tmp_path / "carried"
    carried.mkdir()
    for name in ("config.json", "metrics.jsonl", "sessions.jsonl", "portable.npz"):
        shutil.copy(run / name, carried / name)
    assert (run / "portable.npz").stat().st_size < 16 * 2**20
    assert [saved_iteration(d) for d in (run, carried, tmp_path / "empty")] == [2, 2, None]
    trainer = run_lib.build_trainer(configs.from_dict(json.loads((run / "config.json").read_text())))
    fresh = trainer.init(np.zeros(2, dtype=np.uint32))
    restored = read_portable(carried / "portable.npz", fresh)
    for x, y in zip(jax_leaves(restored.params), jax_leaves(saved.params), strict=True):
        np.testing.assert_array_equal(x, y)
    for x, y in zip(jax_leaves(restored.opt_state), jax_leaves(saved.opt_state), strict=True):
        np.testing.assert_array_equal(x, y)
    assert int(restored.iteration) == 2 and float(restored.control_steps) == 48

    # Both restores give exactly the types of a fresh state (no weak-typed scalar in it), so a resumed run
    # reuses the compiled iteration: one weak-typed leaf made every resume compile it again.
    def types(state):
        return [(x.shape, x.dtype, jax.typeof(x).weak_type) for x in jax.tree.leaves(state)]

    assert not any(weak for *_, weak in types(fresh))
    assert types(restored) == types(fresh) and types(saved) == types(fresh)
    np.testing.assert_array_equal(np.asarray(restored.critic_stats.var), np.asarray(saved.critic_stats.var))
    np.testing.assert_array_equal(np.asarray(restored.key), np.asarray(saved.key))
    # Ungated, DOCE's expansion count of every gait and clip direction is the iteration count; a portable
    # state written before the counts existed resumes with that too.
    np.testing.assert_array_equal(np.asarray(restored.expansion), np.full((4, 2), 2.0, np.float32))
    older = tmp_path / "older.npz"
    with np.load(carried / "portable.npz") as npz:
        np.savez(older, **{k: npz[k] for k in npz.files if k != ".expansion"})
    np.testing.assert_array_equal(np.asarray(read_portable(older, fresh).expansion), np.full((4, 2), 2.0))
    capsys.readouterr()
    last = train.main(["paper_literal", "--resume", str(carried), "--iterations", "3"])
    assert "from portable.npz" in capsys.readouterr().out and last["iteration"] == 3
    with pytest.raises(ValueError, match="portable state lacks"):
        amp_like = run_lib.build_trainer(
            dataclasses.replace(configs.get("amp_baseline"), num_envs=8, bank_dir=str(bank_dir))
        ).init(np.zeros(2, dtype=np.uint32))
        read_portable(carried / "portable.npz", amp_like)


def test_a_gated_expansion_advances_each_clip_by_its_logged_gain(tmp_path, bank_dir):
    """command.expansion_gate = tau: each gait's and clip direction's expansion count advances in an
    iteration only where its logged planar gain reached tau, and its next rollout draws at that count's p."""
    from omnimimic_jax.core.observation import GAITS

    common = ["--num-envs", "8", "--bank", str(bank_dir), "--runs-dir", str(tmp_path), "--iterations", "3"]
    train.main(["trot_pace_canter_pronk", *common, "--set", "env.command.expansion_gate=0.3"])
    (run,) = (tmp_path / "trot_pace_canter_pronk").iterdir()
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    tau = np.float32(0.3)
    counts = np.zeros((4, 2), np.float32)
    for row in rows:
        for d, direction in enumerate(("forward", "reversed")):
            for g, gait in enumerate(GAITS):
                # the p this rollout drew at is the count before it, over I_c = 2,000
                assert row[f"by_gait/expansion_p_{direction}/{gait}"] == pytest.approx(counts[g, d] / 2000)
                counts[g, d] += np.float32(row[f"by_gait/planar_gain_{direction}/{gait}"]) >= tau
    np.testing.assert_array_equal(np.asarray(_final_state(run).expansion), counts)
    assert rows[-1]["curriculum_p"] == pytest.approx(2 / 2000)  # the logged p stays the iteration's


def jax_leaves(tree):
    import jax

    return [np.asarray(x) for x in jax.tree.leaves(tree)]


def test_config_overrides_are_checked():
    cfg = configs.apply_overrides(
        configs.get("trot_pace_canter_pronk"),
        [
            "env.command.uniform_commands=1",
            "learner.ppo.learning_rate=5e-4",
            "num_envs=16",
            "env.command.c_max=1,1,1",
        ],
    )
    assert (
        cfg.env.command.sampler == "uniform" and cfg.learner.ppo.learning_rate == 5e-4 and cfg.num_envs == 16
    )
    assert cfg.env.command.c_max == (1.0, 1.0, 1.0)
    with pytest.raises(InputError, match=r"unknown key; valid keys:(.|\n)*env\.command\.uniform_commands"):
        configs.apply_overrides(cfg, ["env.command.uniform_comands=1"])
    with pytest.raises(InputError, match="expected a value of type <class 'int'>"):
        configs.apply_overrides(cfg, ["num_envs=lots"])
    assert configs.from_dict(configs.to_dict(cfg)) == cfg
    with pytest.raises(InputError, match="unknown experiment 'nope'"):
        configs.get("nope")
    defaults = configs.get("trot_pace_canter_pronk")
    assert (defaults.num_envs, defaults.iterations) == (4096, 2400)
    # What a command line asks for: overrides, then the fields given (None leaves the experiment's own).
    asked = configs.requested("tracking_trot", ["learner.ppo.learning_rate=5e-4"], num_envs=64, seed=None)
    assert (asked.num_envs, asked.seed, asked.iterations) == (64, 0, 1000)
    assert asked.learner.ppo.learning_rate == 5e-4 and asked.env.gaits == ("trot",)
    assert defaults.learner.actor == "smp" and defaults.env.command.sampler == "doce"


def test_two_devices_shard_the_envs_and_match_one_device(bank_dir, tmp_path):
    """Envs sharded over 2 (forced) CPU devices give the same iteration as 1 device; the scaling
    benchmark (1 and 2 devices at 4 envs each) resumes from its JSON. Programs compiled under the forced
    device count hit no cache entry of the other tests (XLA's flags are part of the key), so the
    subprocess compiles one: the 2-device trainer at 8 envs, which the benchmark's 2-device row reuses.
    The one-device iteration and the benchmark's one-device row run here, in the test process: the first
    is the CLI smoke test's trainer (``run.build_trainer`` keeps one per setting), the second the 4-env
    program of the other tests, so they compile nothing again."""
    out_json, out_png = tmp_path / "scaling.json", tmp_path / "scaling.png"
    two_npz = tmp_path / "two.npz"
    from benchmarks import scaling

    argv = ["--envs-per-device", "4", "--iterations", "3", "--bank", str(bank_dir), "--out", str(out_json)]
    scaling.main(["--devices", "1", *argv])  # the baseline row, in this process
    script = f"""
import jax, numpy as np
from experiments import configs
from omnimimic_jax.experiment import run as run_lib
cfg = configs.get("trot_pace_canter_pronk")
import dataclasses
cfg = dataclasses.replace(cfg, num_envs=8, bank_dir={str(bank_dir)!r})
two = run_lib.build_trainer(cfg)
assert len(two.devices) == 2, two.devices
s2, m2 = two.train_iteration(two.init(jax.random.PRNGKey(0)))
shards = {{d.id for d in s2.env_state.data.qpos.sharding.device_set}}
assert len(s2.env_state.data.qpos.addressable_shards) == 2 and shards == {{0, 1}}
leaves = [np.asarray(x) for x in jax.tree.leaves(s2.params)]
np.savez({str(two_npz)!r}, float(m2.style_reward), *leaves)
print("OK", float(m2.style_reward))
from benchmarks import scaling
argv = ["--devices", "1", "2", "4", *{argv!r}, "--plot", {str(out_png)!r}, "--resume"]
scaling.main(argv)  # the 1-device row is kept from the test process's JSON
scaling.main(argv)  # both sizes kept: nothing trained again
"""
    xla_flags = f"{os.environ.get('XLA_FLAGS', '')} --xla_force_host_platform_device_count=2"
    env = dict(os.environ, XLA_FLAGS=xla_flags, JAX_PLATFORMS="cpu")
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=1200
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert "OK" in out.stdout
    import jax

    cfg = dataclasses.replace(configs.get("trot_pace_canter_pronk"), num_envs=8, bank_dir=str(bank_dir))
    one_device = run_lib.build_trainer(cfg)
    assert len(one_device.devices) == 1
    s1, m1 = one_device.train_iteration(one_device.init(jax.random.PRNGKey(0)))
    with np.load(two_npz) as npz:
        style_two, *two_leaves = (npz[f"arr_{i}"] for i in range(len(npz.files)))
    # Same rollout (the env step is per env); the update differs only by float32 reassociation of the
    # cross-device means, which Adam's per-parameter scaling amplifies for tiny gradients: weights of
    # size ~0.3 agree to 3e-4 after 20 minibatch steps.
    np.testing.assert_allclose(float(m1.style_reward), float(style_two), rtol=1e-5)
    one_leaves = jax.tree.leaves(s1.params)
    assert len(one_leaves) == len(two_leaves)
    for a, b in zip(one_leaves, two_leaves, strict=True):
        np.testing.assert_allclose(np.asarray(a), b, rtol=0, atol=3e-4)
    assert "4 devices: skipped, this host has 2" in out.stdout
    assert out.stdout.count("1 devices: kept from") == 2 and out.stdout.count("2 devices: kept from") == 1
    result = json.loads(out_json.read_text())
    assert (result["local_devices"], result["envs_per_device"]) == (2, 4) and result["commit"]
    one, two = result["rows"]
    assert (one["devices"], one["envs"], two["devices"], two["envs"]) == (1, 4, 2, 8)
    for row in (one, two):
        assert row["env_steps_per_s"] == pytest.approx(row["envs"] * 24 / row["iteration_s"])
        assert row["per_device_steps_per_s"] == pytest.approx(row["env_steps_per_s"] / row["devices"])
        assert row["budget_min"] == pytest.approx(2400 * row["iteration_s"] / 60)
        assert row["sample_budget_steps"] == 2400 * 4096 * 24 and len(row["curves"]["task_reward"]) == 3
    assert one["efficiency"] == 1.0
    assert two["efficiency"] == pytest.approx(two["per_device_steps_per_s"] / one["per_device_steps_per_s"])
    assert one["learning"]["at_least_as_well"] and one["learning"]["task_reward"]["relative"] == 0.0
    assert out_png.stat().st_size > 10_000


def test_a_diverged_run_stops_and_saves_nothing(tmp_path, bank_dir, monkeypatch):
    """NaN parameters at iteration 3: the run stops there with a message naming the last good
    checkpoint (step 2), and no checkpoint or export of the NaN state is written."""
    import jax

    from omnimimic_jax.learn import checkpoint as ckpt
    from omnimimic_jax.learn.trainer import Trainer

    real = Trainer.train_iteration

    def diverging(self, state):
        state, metrics = real(self, state)
        if int(state.iteration) >= 3:
            state = state.replace(params=jax.tree.map(lambda x: x * np.nan, state.params))
        return state, metrics

    monkeypatch.setattr(Trainer, "train_iteration", diverging)
    common = ["--num-envs", "8", "--bank", str(bank_dir), "--runs-dir", str(tmp_path)]
    with pytest.raises(InputError, match=r"iteration 3: .*not finite.*latest checkpoint is step 2"):
        train.main(["trot_pace_canter_pronk", *common, "--iterations", "6", "--set", "checkpoint_every=2"])
    (run,) = (tmp_path / "trot_pace_canter_pronk").iterdir()
    assert RunCheckpoints(run / "checkpoints").latest_step() == 2
    assert export_format.read_export(run / "policy")[0]["iteration"] == 2
    assert len((run / "metrics.jsonl").read_text().splitlines()) == 3  # the diverged iteration is logged
    # The checkpoint manager refuses such a state on its own, too.
    state = _final_state(run)
    assert ckpt.learner_is_finite(state)
    bad = state.replace(opt_state=jax.tree.map(lambda x: x * np.inf, state.opt_state))
    with pytest.raises(ckpt.NonFiniteStateError, match="not saving step 4"):
        RunCheckpoints(run / "checkpoints", save_interval=2).save(4, bad, {}, force=True)
    assert RunCheckpoints(run / "checkpoints").latest_step() == 2


def test_clips_train_together_as_one_program_like_each_alone(tmp_path, bank_dir, capsys):
    """``train tracking_trot tracking_pace``: one vmapped program (StackedTrainer), two run directories
    that chain with --continue in lockstep; policy 0 ends where tracking_trot trained alone ends (up to
    float rounding), and policy 1's observations read pace's clip, not trot's."""
    import jax

    from omnimimic_jax.core.observation import ACTOR_OBS_SIZE, motion_features
    from omnimimic_jax.env.go2 import frame_of
    from omnimimic_jax.env.reference import stack_tables
    from omnimimic_jax.learn.stacked import StackedTrainer
    from omnimimic_jax.learn.trainer import Trainer

    names = ["tracking_trot", "tracking_pace"]
    common = ["--num-envs", "4", "--bank", str(bank_dir), "--runs-dir", str(tmp_path), "--continue"]
    last = train.main([*names, *common, "--iterations", "1"])
    assert sorted(last) == sorted(names) and all(m["iteration"] == 1 for m in last.values())
    out = capsys.readouterr().out
    assert "4 envs each on 1 cpu device(s)" in out
    assert "tracking_trot it     1/1" in out and "tracking_pace it     1/1" in out
    last = train.main([*names, *common, "--iterations", "2"])  # both resume at 1
    assert all(m["iteration"] == 2 for m in last.values()) and finished(tmp_path, *names)
    assert capsys.readouterr().out.count("resumed") == 2
    train.main([*names, *common, "--iterations", "2"])
    assert capsys.readouterr().out.count("has finished") == 2
    runs = {name: latest_run(tmp_path / name) for name in names}
    for name, run in runs.items():
        assert json.loads((run / "config.json").read_text())["name"] == name
        metrics = (run / "metrics.jsonl").read_text().splitlines()
        assert len(metrics) == 2
        # A one-clip run logs its own gait's command following only.
        gait = name.removeprefix("tracking_")
        by_gait = sorted(k for k in json.loads(metrics[0]) if k.startswith("by_gait/"))
        assert by_gait == sorted(
            f"by_gait/{m}/{gait}"
            for m in (
                "lateral_gain",
                "lateral_gain_forward",
                "lateral_gain_reversed",
                "lin_vel_error",
                "yaw_rate_error",
                "failures_per_1000",
                "planar_gain_forward",
                "planar_gain_reversed",
                "expansion_p_forward",
                "expansion_p_reversed",
            )
        )
        assert (
            export_format.read_export(run / "policy")[0]["iteration"] == 2
            and (run / "portable.npz").is_file()
        )
        assert [s["start_iteration"] for s in map(json.loads, (run / "sessions.jsonl").open())] == [0, 1]

    def restored(name):
        cfg = configs.from_dict(json.loads((runs[name] / "config.json").read_text()))
        trainer = run_lib.build_trainer(cfg)
        fresh = trainer.init(jax.random.PRNGKey(cfg.seed))
        return trainer, fresh, RunCheckpoints(runs[name] / "checkpoints").restore(fresh)[0]

    trot, state, together = restored("tracking_trot")
    for _ in range(2):
        state, _ = trot.train_iteration(state)
    for a, b in zip(jax.tree.leaves(state.params), jax.tree.leaves(together.params), strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-4)
    np.testing.assert_allclose(together.learning_rate, state.learning_rate, rtol=1e-4)

    pace, _, pace_state = restored("tracking_pace")
    ref = pace_state.env_state.ref

    def features(env):
        return jax.vmap(
            lambda r: motion_features(
                frame_of(env.tables, "qpos", r),
                frame_of(env.tables, "qvel", r),
                frame_of(env.tables, "feet_heading", r).reshape(-1),
            )
        )(ref)

    seen = np.asarray(pace_state.env_state.obs[:, ACTOR_OBS_SIZE:-1])  # no observation noise here
    np.testing.assert_allclose(seen, features(pace.env), atol=1e-5)
    assert not np.allclose(seen, features(trot.env), atol=1e-2)

    # Stacked tables: padded to the longer clip (last frame repeated, b_t = 0 there), gaits in order.
    stacked = stack_tables([trot.env.tables, pace.env.tables])
    n = [int(t.num_frames[0]) for t in (trot.env.tables, pace.env.tables)]
    short = int(np.argmin(n))
    assert stacked.qpos.shape[:3] == (2, 1, 4) and stacked.qpos.shape[3] == max(n)
    assert stacked.gaits == ("trot", "pace")
    np.testing.assert_array_equal(
        stacked.qpos[short, :, :, n[short] :],
        stacked.qpos[short, :, :, -1:].repeat(max(n) - n[short], axis=2),
    )
    assert float(np.abs(stacked.valid[short, :, :, n[short] :]).sum()) == 0.0

    # Runs at different iterations do not train together; trainers that differ beyond their clips either.
    train.main(["tracking_trot", *common, "--iterations", "3"])
    with pytest.raises(InputError, match=r"lockstep.*at 3 of 4.*at 2 of 4"):
        train.main([*names, *common, "--iterations", "4"])
    other = Trainer(pace.env, dataclasses.replace(pace.config, gamma_r=0.5), 4)
    with pytest.raises(
        ValueError, match=r"trainer 1 differs from trainer 0 in structural setting\(s\) learner.gamma_r"
    ):
        StackedTrainer([trot, other])
