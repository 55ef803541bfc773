"""experiments.sweep: K variants of numeric settings as one vmapped program (CPU, 4 envs, 2 iterations).

Every variant must follow the run ``experiments.train`` makes alone with the same settings (up to float
rounding), for an env setting and a learner setting; structural keys are refused by name; a sweep
continues exactly from its checkpoint; the summary holds each variant's values, metrics and scores.
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from experiments import configs, sweep, train
from experiments import runs as runs_cli
from omnimimic_jax.core import settings
from omnimimic_jax.core.errors import InputError
from omnimimic_jax.env.config import EnvConfig
from omnimimic_jax.experiment.run import RunError
from omnimimic_jax.learn.checkpoint import latest_run
from omnimimic_jax.policy import export_format

# The paper's settings: the variants below vary the prior decay around its 0.998 (the full method's is 0.99).
NAME = "paper_literal"


def _common(bank_dir, runs_dir, iterations=2):
    return [
        "--num-envs",
        "4",
        "--iterations",
        str(iterations),
        "--bank",
        str(bank_dir),
        "--runs-dir",
        str(runs_dir),
    ]


def _policy(run_dir) -> dict[str, np.ndarray]:
    return export_format.read_export(run_dir / "policy")[1]


def _close(a: dict, b: dict, atol=1e-4) -> bool:
    return a.keys() == b.keys() and all(np.allclose(a[k], b[k], atol=atol) for k in a)


def _solo(bank_dir, runs_dir, *sets) -> dict[str, np.ndarray]:
    train.main([NAME, *_common(bank_dir, runs_dir), *(x for s in sets for x in ("--set", s))])
    return _policy(latest_run(runs_dir / NAME))


# One sweep of an env setting and a learner setting together (zipped): variant 0 the defaults, variant 1
# both changed. Were either setting read as a compile-time constant, variant 1 would train with the other
# variant's value and not match its solo run.
VARY = ["--vary", "env.guidance.decay_base=0.998,0.9", "--vary", "learner.ppo.entropy_coef=0.01,0.05"]
CHANGED = ["env.guidance.decay_base=0.9", "learner.ppo.entropy_coef=0.05"]


@pytest.fixture(scope="module")
def env_sweep(tmp_path_factory, bank_dir):
    runs = tmp_path_factory.mktemp("sweep_runs")
    summary = sweep.main([NAME, *VARY, *_common(bank_dir, runs)])
    return runs, summary


def test_settings_are_traced_leaves_and_structure_is_static():
    cfg = EnvConfig()
    stacked = settings.stack([cfg, EnvConfig(rewards=cfg.rewards.__class__(joint_imitation=1.0))])
    assert stacked.rewards.joint_imitation.tolist() == [3.5, 1.0] and stacked.gaits == cfg.gaits
    assert stacked.guidance.decay_base.dtype == np.float32 and stacked.guidance.enabled.dtype == np.bool_
    assert "episode.phase_bins" in settings.static_paths(cfg)
    assert "guidance.decay_base" not in settings.static_paths(cfg)
    assert "episode.condition_mask" not in settings.static_paths(cfg)  # runs with other conditions stack
    with pytest.raises(ValueError, match=r"structural setting\(s\) episode.phase_bins"):
        settings.stack([cfg, EnvConfig(episode=cfg.episode.__class__(phase_bins=4))])


def test_settings_shared_by_every_variant_enter_the_sweep_unbatched():
    """A leaf equal in all variants keeps one copy and vmap axis None, so a ``lax.cond`` on it stays a
    branch (batched, vmap computes both branches); the leaves that differ keep their variant axis."""
    import jax
    import jax.numpy as jnp

    from omnimimic_jax.learn.stacked import common_leaves_unbatched

    cfg = EnvConfig()
    other = EnvConfig(guidance=cfg.guidance.__class__(decay_base=0.9))
    params, axes = common_leaves_unbatched(settings.stack([cfg, other]))
    assert axes.guidance.decay_base == 0 and params.guidance.decay_base.tolist() == pytest.approx(
        [0.998, 0.9]
    )
    assert axes.rewards.joint_imitation is None and params.rewards.joint_imitation.shape == ()
    assert float(params.rewards.joint_imitation) == 3.5 and params.gaits == cfg.gaits
    assert sum(a == 0 for a in jax.tree.leaves(axes, is_leaf=lambda a: a is None)) == 1
    nan = common_leaves_unbatched({"x": np.array([np.nan, np.nan]), "y": np.array([1, 2])})[1]
    assert nan == {"x": None, "y": 0}  # NaN equals NaN here: one setting, not two

    def branch(x, c):
        return jax.lax.cond(c.rewards.joint_imitation > 0, lambda: 2.0 * x, lambda: x)

    x = jnp.ones(2)
    shared = str(jax.make_jaxpr(jax.vmap(branch, in_axes=(0, axes)))(x, params))
    batched = str(jax.make_jaxpr(jax.vmap(branch))(x, settings.stack([cfg, other])))
    assert "cond[" in shared and "cond[" not in batched  # batched: both branches, selected
    np.testing.assert_allclose(jax.vmap(branch, in_axes=(0, axes))(x, params), [2.0, 2.0])


def test_a_stacked_program_batches_only_what_its_variants_vary(bank_dir):
    """StackedTrainer's run parameters: the swept setting and nothing else carries the variant axis (the
    tables too are shared when the variants share their clips); ``share_common_settings=False`` (the
    benchmark's comparison) batches every leaf."""
    import jax

    from benchmarks import train_throughput
    from omnimimic_jax.experiment.run import build_trainer
    from omnimimic_jax.learn.stacked import StackedTrainer

    trainers = [build_trainer(c) for c in train_throughput.sweep_configs(NAME, 2, 4, str(bank_dir))]
    program = StackedTrainer(trainers)
    axes = jax.tree.leaves(program.run_axes, is_leaf=lambda a: a is None)
    assert program.run_axes.env.guidance.decay_base == 0 and sum(a == 0 for a in axes) == 1
    assert program.run_axes.tables.qpos is None and program.run_params.tables.qpos.ndim == 4
    everything = StackedTrainer(trainers, share_common_settings=False)
    assert set(jax.tree.leaves(everything.run_axes)) == {0}
    assert everything.run_params.tables.qpos.shape[0] == 2


def test_sweep_of_an_env_and_a_learner_setting_equal_solo_runs(env_sweep, tmp_path, bank_dir):
    runs, summary = env_sweep
    rows = summary["variants"]
    assert [r["values"] for r in rows] == [
        {"env.guidance.decay_base": "0.998", "learner.ppo.entropy_coef": "0.01"},
        {"env.guidance.decay_base": "0.9", "learner.ppo.entropy_coef": "0.05"},
    ]
    assert [r["label"] for r in rows] == ["v0_base", "v1_decay_base-0.9_entropy_coef-0.05"]
    stamp = _sweep_stamp(runs)
    swept = [_policy(runs / "sweeps" / NAME / stamp / r["label"]) for r in rows]
    default = _solo(bank_dir, tmp_path / "solo_default")
    changed = _solo(bank_dir, tmp_path / "solo_changed", *CHANGED)
    assert _close(swept[0], default) and _close(swept[1], changed)
    assert not _close(default, changed, atol=1e-6)  # the settings changed the run
    for row, value in zip(rows, (0.998, 0.9), strict=True):  # each run's config.json has its own values
        saved = json.loads((runs / "sweeps" / NAME / stamp / row["label"] / "config.json").read_text())
        assert saved["env"]["guidance"]["decay_base"] == value and row["done"] == 2
        assert np.isfinite(row["training"]["task_reward"]) and row["training"]["over_iterations"] == 2
    assert (
        json.loads((runs / "sweeps" / NAME / stamp / rows[1]["label"] / "config.json").read_text())[
            "learner"
        ]["ppo"]["entropy_coef"]
        == 0.05
    )


def test_the_throughput_benchmark_times_a_sweep(env_sweep, bank_dir):
    """``benchmarks.train_throughput --sweep K``'s row: K variants of the prior decay as one program (the
    program the sweep above compiled, so the persistent cache serves it)."""
    from benchmarks import train_throughput

    cfgs = train_throughput.sweep_configs(NAME, 2, 4, str(bank_dir))
    assert [c.env.guidance.decay_base for c in cfgs] == pytest.approx([0.998, 0.997])
    row = train_throughput.measure_sweep(cfgs, iterations=1, phases=True)
    steps = configs.get(NAME).learner.ppo.steps_per_env
    assert (row["envs"], row["variants"], row["total_envs"]) == (4, 2, 8)
    assert row["env_steps_per_s"] == pytest.approx(8 * steps / row["iteration_s"]) and row["compile_s"] > 0
    # Where a sweep's iteration goes: its phases, each mapped over the variants and timed alone.
    assert all(row[f"{phase}_s"] > 0 for phase in ("rollout", "advantage", "update", "shuffle"))


def _sweep_stamp(runs_dir) -> str:
    (stamp,) = [p.name for p in (runs_dir / "sweeps" / NAME).iterdir()]
    return stamp


def test_structural_keys_are_refused_by_name(tmp_path, bank_dir):
    for key, values in (
        ("env.episode.phase_bins", "8,4"),
        ("learner.ppo.steps_per_env", "24,12"),
        ("learner.actor", "smp,dense"),
        ("num_envs", "4,8"),
    ):
        with pytest.raises(SystemExit, match=f"--vary {key}: a structural setting"):
            sweep.main([NAME, "--vary", f"{key}={values}", *_common(bank_dir, tmp_path)])
    with pytest.raises(SystemExit, match="zipped keys need equally many values"):
        sweep.main(
            [NAME, "--vary", "env.kp=20,25", "--vary", "env.kd=0.5,0.6,0.7", *_common(bank_dir, tmp_path)]
        )
    assert not (tmp_path / "sweeps").exists()


def test_values_split_and_product_with_seeds():
    assert sweep.split_values("(2,2,1.5),(1,1,1)") == ["(2,2,1.5)", "(1,1,1)"]
    vary = [("env.kp", ["20", "25"]), ("learner.ppo.clip", ["0.1", "0.2"])]
    out = sweep.variants(NAME, vary, product=True, seeds=2, overrides=[], seed=3)
    assert len(out) == 8 and len({v.label for v in out}) == 8
    assert out[0].label == "v0_clip-0.1_seed-3" and out[1].cfg.seed == 4  # kp 20 is the default
    assert (out[7].cfg.env.kp, out[7].cfg.learner.ppo.clip, out[7].cfg.seed) == (25.0, 0.2, 4)


def test_a_sweep_continues_exactly_and_reports_evaluations(env_sweep, tmp_path, bank_dir, monkeypatch):
    runs, _ = env_sweep
    args = [NAME, *VARY, "--continue"]
    sweep.main([*args, *_common(bank_dir, tmp_path, iterations=1)])
    evaluated = []

    def fake_evaluate(
        run_dir, protocols
    ):  # Grid-9^3 takes minutes on the CPU: record the call, write a result
        evaluated.append((run_dir, protocols))
        out = Path(run_dir) / "evaluation"
        out.mkdir(parents=True, exist_ok=True)
        grid9 = {"mean": 0.5, "per_gait": {"trot": 0.5}, "all_gaits_agreement": [90.0, 60.0, 85.0]}
        (out / "results.json").write_text(json.dumps({"grid9": grid9}))

    monkeypatch.setattr(sweep, "evaluate_run", fake_evaluate)
    # Keeping exports (and checkpoints) from here on changes what the runs keep, not what they train: the
    # same sweep goes on.
    keep = ["--set", "policy_history_every=2", "--set", "checkpoint_every=1"]
    summary = sweep.main([*args, *keep, *_common(bank_dir, tmp_path, iterations=2), "--evaluate", "grid9"])
    stamp = _sweep_stamp(tmp_path)  # one sweep: continued, not started again
    for row in summary["variants"]:
        continued = _policy(tmp_path / "sweeps" / NAME / stamp / row["label"])
        in_one_go = _policy(runs / "sweeps" / NAME / _sweep_stamp(runs) / row["label"])
        assert _close(continued, in_one_go, atol=1e-6)
        kept = tmp_path / "sweeps" / NAME / stamp / row["label"] / "policy_history" / "iteration_00002"
        assert _close(export_format.read_export(kept)[1], continued, atol=0.0)  # each variant's own
        saved = json.loads((tmp_path / "sweeps" / NAME / stamp / row["label"] / "config.json").read_text())
        assert (saved["policy_history_every"], saved["checkpoint_every"]) == (2, 1)  # the new keeping
        assert row["evaluation"]["agreement"] == [90.0, 60.0, 85.0] and row["evaluation"]["grid9"] == 0.5
    assert len(evaluated) == 2
    table = (tmp_path / "sweeps" / NAME / stamp / "sweep.md").read_text()
    assert (
        "| v1_decay_base-0.9_entropy_coef-0.05 | 0.9 | 0.05 | 2/2 |" in table
        and "| v0_base | 0.998 |" in table
    )
    assert "0.5000 | 90.0 | 60.0 | 85.0 |" in table
    sweep.main([*args, *keep, *_common(bank_dir, tmp_path, iterations=2), "--evaluate", "grid9"])
    assert len(evaluated) == 2  # finished and evaluated: nothing runs again


def test_a_sweep_carried_without_its_states_is_finished_by_its_exports(
    env_sweep, tmp_path, bank_dir, monkeypatch
):
    """What sweep.sh brings back of a finished sweep (no checkpoints, no portable states): ``--continue``
    trains nothing and evaluates every variant; when a variant's export is short of its iterations, the
    sweep, which trains in lockstep, is refused, naming every variant without its state."""
    runs, _ = env_sweep
    stamp = _sweep_stamp(runs)
    source = runs / "sweeps" / NAME / stamp
    assert [p.parent.name for p in runs_cli.finished_states(source)] == [
        "v0_base",
        "v1_decay_base-0.9_entropy_coef-0.05",
    ]
    carried = tmp_path / "sweeps" / NAME / stamp
    shutil.copytree(source, carried, ignore=shutil.ignore_patterns("checkpoints", "portable.npz"))
    assert runs_cli.finished_states(carried) == []  # nothing left to leave behind
    evaluated = []
    monkeypatch.setattr(sweep, "evaluate_run", lambda run, protocols: evaluated.append(Path(run).name))
    monkeypatch.setattr(sweep.runs_lib, "train_together", lambda *a: pytest.fail("trained again"))
    args = [NAME, *VARY, "--continue", *_common(bank_dir, tmp_path), "--evaluate", "grid9"]
    summary = sweep.main(args)
    assert [r["done"] for r in summary["variants"]] == [2, 2] and len(evaluated) == 2
    export = carried / "v1_decay_base-0.9_entropy_coef-0.05" / "policy" / export_format.POLICY_JSON
    export.write_text(json.dumps({**json.loads(export.read_text()), "iteration": 1}))
    with pytest.raises(
        SystemExit, match=r"2 variant\(s\) hold a policy export but neither checkpoints/"
    ) as err:
        sweep.main(args)  # the variants train in lockstep: every one needs its state
    assert "entropy_coef-0.05 (exported at iteration 1)" in str(err.value)


def test_a_dry_run_checks_the_sweep_it_would_continue(env_sweep, tmp_path, bank_dir, capsys):
    """``--dry-run --continue`` names the sweep it would continue and where each variant stands, checks
    each saved config against this code's as the continuation would (a mismatch is refused by field) and
    writes nothing; with no such sweep it says a new one would start."""
    runs, _ = env_sweep
    stamp = _sweep_stamp(runs)
    carried = tmp_path / "sweeps" / NAME / stamp
    shutil.copytree(runs / "sweeps" / NAME / stamp, carried)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    args = [NAME, *VARY, "--continue", "--dry-run", *_common(bank_dir, tmp_path, iterations=3)]
    planned = sweep.main(args)
    assert planned["continues"] == carried
    assert planned["iterations"] == {"v0_base": 2, "v1_decay_base-0.9_entropy_coef-0.05": 2}
    out = capsys.readouterr().out
    assert f"--continue: would continue {carried}" in out
    assert "v0_base: iteration 2 of 3, its state is here; its config matches" in out
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before  # nothing written
    saved = carried / "v0_base" / "config.json"
    config = json.loads(saved.read_text())
    config["env"]["sigmas"]["joint_imitation"] = 0.5  # as if this code's default had moved
    saved.write_text(json.dumps(config))
    with pytest.raises(RunError, match=r"env.sigmas.joint_imitation \(run: 0.5, asked: 0.01\)"):
        sweep.main(args)
    fresh = sweep.main([NAME, *VARY, "--continue", "--dry-run", *_common(bank_dir, tmp_path / "none")])
    assert fresh["continues"] is None and "a new one would start" in capsys.readouterr().out
    assert not (tmp_path / "none").exists()


def test_the_summary_reads_every_protocol_it_finds(tmp_path):
    run = tmp_path / "v0_base"
    (run / "evaluation").mkdir(parents=True)
    qualitative = [
        {"command": [1.0, 1.0, 1.0], "mean_velocity": [0.9, 0.6, 0.9], "success": True},
        {"command": [1.0, -1.0, 1.0], "mean_velocity": [0.9, 0.2, 0.9], "success": False},
        {"command": [1.0, 1.0, -1.0], "mean_velocity": [math.nan] * 3, "success": False},  # fell before 1 s
    ]
    reference = {
        "per_gait": {
            "trot": {
                "forward": {"q": 0.2, "h": 0.02, "x_ee": 0.06},
                "backward": {"q": 0.4, "h": 0.04, "x_ee": 0.1},
            }
        }
    }
    results = {"qualitative": qualitative, "reference": reference}
    (run / "evaluation" / "results.json").write_text(json.dumps(results))
    scores = sweep.evaluation_scores(run)
    # One success; lateral response (+0.6 - 0.2 + 0) / 3 (the second goes the wrong way, the third fell
    # before the window); q, h, x_ee means of the two directions.
    assert scores["qualitative_successes"] == 1 and scores["lateral_response"] == pytest.approx(0.4 / 3)
    assert scores["reference"] == pytest.approx({"q": 0.3, "h": 0.03, "x_ee": 0.08})
    assert "grid9" not in scores
    row = {"label": "v0_base", "values": {}, "iterations": 2, "done": 2, "training": {}, "evaluation": scores}
    table = sweep.sweep_markdown({"experiment": NAME, "variants": [row]})
    assert "| 1/8 | 0.13 | 0.300 | 0.030 | 0.080 |" in table


def test_a_failed_evaluation_does_not_stop_the_other_variants(env_sweep, tmp_path, bank_dir, monkeypatch):
    """A variant whose evaluation fails (a GPU machine that cannot render, say) leaves the next variant's
    evaluation running; the sweep then exits naming it, and the summary holds the others."""
    runs, _ = env_sweep
    stamp = _sweep_stamp(runs)
    shutil.copytree(runs / "sweeps" / NAME / stamp, tmp_path / "sweeps" / NAME / stamp)
    evaluated = []

    def first_fails(run_dir, protocols):
        evaluated.append(Path(run_dir).name)
        if Path(run_dir).name == "v0_base":
            raise subprocess.CalledProcessError(1, ["python", "-m", "experiments.evaluate", str(run_dir)])
        out = Path(run_dir) / "evaluation"
        out.mkdir(parents=True, exist_ok=True)
        grid9 = {"mean": 0.5, "per_gait": {"trot": 0.5}, "all_gaits_agreement": [90.0, 60.0, 85.0]}
        (out / "results.json").write_text(json.dumps({"grid9": grid9}))

    monkeypatch.setattr(sweep, "evaluate_run", first_fails)
    args = [NAME, *VARY, "--continue", *_common(bank_dir, tmp_path), "--evaluate", "grid9"]
    with pytest.raises(SystemExit, match=r"evaluation of 1 variant\(s\) failed .*: v0_base;") as err:
        sweep.main(args)
    assert "--continue --evaluate" in str(err.value)
    assert evaluated == ["v0_base", "v1_decay_base-0.9_entropy_coef-0.05"]
    table = (tmp_path / "sweeps" / NAME / stamp / "sweep.md").read_text()
    assert "0.5000 | 90.0 | 60.0 | 85.0 |" in table  # the second variant's scores are in the summary


def test_a_moved_sweep_is_summarized_from_its_run_directories(env_sweep, tmp_path):
    """``--summarize`` after the sweep was moved (committed, metrics compressed) and a variant evaluated by
    hand: the summary follows the directories as they stand."""
    runs, before = env_sweep
    moved = tmp_path / "committed"
    shutil.copytree(runs / "sweeps" / NAME / _sweep_stamp(runs), moved)
    v0, v1 = moved / "v0_base", moved / "v1_decay_base-0.9_entropy_coef-0.05"
    with open(v0 / "metrics.jsonl", "rb") as src, gzip.open(v0 / "metrics.jsonl.gz", "wb") as dst:
        dst.write(src.read())
    (v0 / "metrics.jsonl").unlink()
    (v1 / "evaluation").mkdir()
    grid9 = {"mean": 0.7, "per_gait": {"trot": 0.7}, "all_gaits_agreement": [80.0, 44.4, 90.0]}
    (v1 / "evaluation" / "results.json").write_text(json.dumps({"grid9": grid9}))
    summary = sweep.main(["--summarize", str(moved)])
    rows = summary["variants"]
    assert [r["run_dir"] for r in rows] == [str(v0), str(v1)]
    assert [r["training"] for r in rows] == [r["training"] for r in before["variants"]]  # .gz read alike
    assert rows[0]["evaluation"] == {} and rows[1]["evaluation"]["agreement"] == [80.0, 44.4, 90.0]
    assert json.loads((moved / "sweep.json").read_text()) == json.loads(json.dumps(summary))
    assert "0.7000 | 80.0 | 44.4 | 90.0 |" in (moved / "sweep.md").read_text()
    with pytest.raises(SystemExit, match=r"no sweep\.json there"):
        sweep.main(["--summarize", str(tmp_path)])


def test_a_setting_of_what_runs_keep_does_not_make_another_sweep():
    """--continue finds a sweep by its options; policy_history_every, checkpoint_every and keep_checkpoints
    change only what its runs keep, so a sweep under way may be continued with them (each run's
    --continue accepts them too)."""

    def spec(*settings):
        args = argparse.Namespace(
            vary=["env.guidance.decay_floor=0.0,0.3"],
            product=False,
            seeds=1,
            set=list(settings),
            num_envs=4096,
            seed=None,
            bank=None,
        )
        return sweep._spec(args)

    base = spec("env.guidance.decay_base=0.99")
    assert spec("env.guidance.decay_base=0.99", "policy_history_every=400") == base
    assert spec("env.guidance.decay_base=0.99", "checkpoint_every=200", "keep_checkpoints=2") == base
    assert spec("env.guidance.decay_base=0.995") != base


def test_a_dry_run_refuses_a_variant_outside_a_settings_range(tmp_path):
    """--dry-run is there to check a sweep before a GPU call: a value outside its range is named there."""
    vary = ["--vary", "env.guidance.decay_floor=0.3,1.3", "--runs-dir", str(tmp_path), "--dry-run"]
    with pytest.raises(InputError, match=r"variant v1_decay_floor-1\.3: env\.guidance\.decay_floor = 1\.3"):
        sweep.main(["trot_pace_canter_pronk", *vary])
    assert not list(tmp_path.iterdir())
