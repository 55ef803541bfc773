"""The CPU entry points run end to end on real data and print what they promise."""

import numpy as np
import pytest

from experiments import inspect_labels, inspect_motions, make_labels
from omnimimic_jax.experiment import run as run_lib
from omnimimic_jax.labels import io as label_io


def test_inspect_motions(tmp_path, capsys, default_set):
    summary = inspect_motions.main(["trot_pace_canter_pronk", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "canter  rev-refl" in out and "duty FL/FR/RL/RR" in out
    assert set(summary) == {"trot", "pace", "canter", "pronk"}
    # Measured foot-position RMSE against the file columns: 9.4 mm (trot, pace, pronk), 38 mm canter.
    assert summary["trot"]["foot_fk_rmse"] == pytest.approx(0.0094, abs=0.001)
    assert summary["canter"]["foot_fk_rmse"] == pytest.approx(0.038, abs=0.003)
    for name in ("contacts", "commands"):
        assert (tmp_path / f"{name}_trot_pace_canter_pronk.png").stat().st_size > 10_000


@pytest.fixture(scope="module")
def built_bank(tmp_path_factory, default_set):
    out = tmp_path_factory.mktemp("labels")
    results = make_labels.main(["--out", str(out), "--workers", "1"])
    return out, results


def test_make_labels_writes_every_gait_and_a_summary(built_bank, capsys):
    out, results = built_bank
    assert sorted(p.name for p in out.glob("*.npz")) == ["canter.npz", "pace.npz", "pronk.npz", "trot.npz"]
    for gait, arrays in results.items():
        data = label_io.read_bank(out / f"{gait}.npz")
        assert str(data["seed_source"]) == "inverse_dynamics" and str(data["variant"]) == "R3"
        np.testing.assert_array_equal(data["valid"], arrays["valid"])


def test_tracked_seeds_path(tmp_path, built_bank, default_set):
    """The pipeline accepts seeds from another source (here: the inverse-dynamics seeds saved as if
    recorded by tracking policies, with a 0.05 rad tracking RMSE); the bank records the source."""
    _, results = built_bank
    seed_dir = tmp_path / "seeds"
    seed_dir.mkdir()
    for gait, ref in results.items():
        n = ref["valid"].shape[1]
        np.savez(
            seed_dir / f"{gait}.npz",
            qacc=ref["qacc"][0],
            force=ref["foot_force"][0],
            tau=ref["tau"][0],
            tracking_rmse=np.full(n, 0.05),
        )
    out = tmp_path / "bank"
    tracked = make_labels.main(
        ["--seeds", "tracked", "--seed-dir", str(seed_dir), "--out", str(out), "--workers", "1"]
    )
    data = label_io.read_bank(out / "trot.npz")
    assert str(data["seed_source"]) == "tracked"
    # Same seeds, same completion; confidence now decays with the tracking RMSE: exp(-0.05 / 0.1).
    np.testing.assert_allclose(tracked["trot"]["foot_force"], results["trot"]["foot_force"], atol=1e-9)
    assert tracked["trot"]["confidence"][0].max() == pytest.approx(np.exp(-0.5))
    ref = results["trot"]
    np.savez(
        seed_dir / "trot.npz",
        qacc=ref["qacc"][0],
        force=ref["foot_force"][0][:-1],
        tau=ref["tau"][0],
        tracking_rmse=np.zeros(400),
    )
    with pytest.raises(
        ValueError, match=r"seeds field 'force' has shape \(399, 4, 3\), expected \(400, 4, 3\)"
    ):
        make_labels.read_tracked_seeds(seed_dir / "trot.npz", 400)


def test_inspect_labels_r2_vs_r3(built_bank, tmp_path, capsys):
    out, _ = built_bank
    table = inspect_labels.main(["--bank", str(out), "--out", str(tmp_path)])
    assert set(table) == {"trot", "pace", "canter", "pronk", "mean"}
    # Completion changes the backward forces by a few newtons (the damping torque and smoothing).
    assert 1.0 < table["mean"]["force_rmse"] < 50.0
    assert 0.0 < table["mean"]["td_rmse"] < 5.0
    assert (tmp_path / "labels_canter.png").is_file()
    assert "R2 vs R3" in capsys.readouterr().out


def test_progress_line_says_when_imitation_terms_are_not_rewarded():
    from omnimimic_jax.experiment.run import progress_line

    metrics = {
        "iteration": 7,
        "style_reward": 0.02,
        "task_reward": 0.01,
        "style/joint_imitation": 0.0064,
        "task/lin_vel_tracking": 0.0155,
        **dict.fromkeys(["lin_vel_error", "yaw_rate_error", "curriculum_p", "d_t", "alpha", "rho"], 0.5),
        **dict.fromkeys(["kl", "learning_rate", "action_std", "episode_ends", "nonfinite"], 0.0),
    }
    line = progress_line(metrics, 10, 1000.0, 3.0)
    assert "style 0.0200 [q 0.0064]" in line and "v +0.0155" in line and "D ref" not in line
    amp_line = progress_line(
        {**metrics, "amp/d_reference": 0.9, "amp/d_policy": -0.4, "amp/style_score": 0.6}, 10, 1000.0, 3.0
    )
    assert "[r^S from D; imitation terms logged, not rewarded: q 0.0064]" in amp_line
    assert "D ref +0.90 pol -0.40 r^S 0.600" in amp_line


def test_tensorboard_tags_group_every_metric():
    """Every scalar the trainer logs lands in a TensorBoard group (style/, task/, episodes/, ppo/,
    schedules/, throughput/, amp/, by_gait/); metrics.jsonl keeps the flat names."""
    import dataclasses

    from omnimimic_jax.learn.trainer import IterationMetrics

    groups = {*run_lib.TENSORBOARD_GROUPS, "amp"}
    for f in dataclasses.fields(IterationMetrics):
        if f.name in ("iteration", "style", "task", "amp", "by_gait"):  # the step, and groups of their own
            continue
        assert run_lib.tensorboard_tag(f.name).split("/")[0] in groups, f.name
    assert run_lib.tensorboard_tag("kl") == "ppo/kl" and run_lib.tensorboard_tag("d_t") == "schedules/d_t"
    assert run_lib.tensorboard_tag("style/joint_imitation") == "style/joint_imitation"
    assert run_lib.tensorboard_tag("by_gait/lateral_gain/pronk") == "by_gait/lateral_gain/pronk"
    assert run_lib.tensorboard_tag("env_steps_per_s") == "throughput/env_steps_per_s"


def test_training_summary_and_curves_take_a_run_continued_across_the_per_gait_metrics(tmp_path):
    """A run continued across 5394de2 logs by_gait/... only from then on: the summary averages each such
    metric over the rows that have it, and the curves get their per-gait row."""
    from experiments.learning_report import lateral_gain_lines, plot_curves

    base = {
        "style_reward": 0.02, "task_reward": 0.01, "lin_vel_error": 0.5, "yaw_rate_error": 0.4,
        "action_std": 1.0, "curriculum_p": 0.5, "d_t": 0.3, "alpha": 1.0, "rho": 0.0, "gate": 0.8,
        "learning_rate": 1e-3, "episode_ends": 2.0, "terminations": 1.0, "env_steps": 96.0,
        "style/joint_imitation": 0.01, "task/lin_vel_tracking": 0.02,
    }  # fmt: skip
    old = [dict(base, iteration=i) for i in (1, 2)]
    new = [dict(base, iteration=i, **{"by_gait/lateral_gain/pronk": g}) for i, g in ((3, 0.2), (4, 0.6))]
    summary = run_lib.final_training_summary(old + new, last=3)
    assert summary["last"] == 3 and summary["by_gait/lateral_gain/pronk"] == pytest.approx(0.4)
    assert "by_gait/lateral_gain/pronk" not in run_lib.final_training_summary(old)
    plot_curves(old + new, tmp_path / "curves.png")
    assert (tmp_path / "curves.png").stat().st_size > 0
    # Rows that also split the gain by clip direction draw forward and reversed, else the all-clip gain.
    assert lateral_gain_lines(new[-1], ("pronk",)) == (("", "-", ""),)
    split = {"by_gait/lateral_gain_forward/pronk": 0.1, "by_gait/lateral_gain_reversed/pronk": 0.9}
    assert [s for s, _, _ in lateral_gain_lines(dict(new[-1], **split), ("pronk",))] == [
        "_forward",
        "_reversed",
    ]
    plot_curves(old + new + [dict(new[-1], iteration=5, **split)], tmp_path / "split.png")
    assert (tmp_path / "split.png").stat().st_size > 0
    # Rows with DOCE per clip (planar gain, p, failures) get a fourth row of panels: a taller figure.
    per_clip = {
        f"by_gait/{m}_{d}/pronk": 0.5 for m in ("planar_gain", "expansion_p") for d in ("forward", "reversed")
    }
    rows = (
        old
        + new
        + [dict(new[-1], iteration=6, **split, **per_clip, **{"by_gait/failures_per_1000/pronk": 3})]
    )
    plot_curves(rows, tmp_path / "per_clip.png")
    from PIL import Image

    heights = [Image.open(tmp_path / f).size[1] for f in ("split.png", "per_clip.png")]
    assert heights[1] > heights[0] * 1.2


def test_the_shipped_model_card_is_generated_from_the_results_files():
    """``assets/policies/<name>/README.md`` is what ``experiments.model_card`` writes from the committed
    results: regenerate it after a new evaluation (the test fails while it is stale or hand-edited)."""
    from experiments import model_card
    from omnimimic_jax.motion.sources import REPO_ROOT

    policy = REPO_ROOT / "assets" / "policies" / "trot_pace_canter_pronk"
    card = model_card.model_card(
        policy.relative_to(REPO_ROOT), REPO_ROOT / "artifacts" / "trot_pace_canter_pronk"
    )
    assert card == (policy / "README.md").read_text()
    # The full method (#43's default) meets the paper's Table II mean row and fine-grid agreement.
    assert "## Known limits\n\n- None found against the paper's numbers." in card
    assert "51 observations (proprioception, command, gait code, the clip clock (" in card
    assert "trained as `trot_pace_canter_pronk_clock`" in card
