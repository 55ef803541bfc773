"""experiments.evaluate on the CPU with tiny grids: scores, table, and resuming from saved chunks."""

import dataclasses
import json
import shutil

import numpy as np
import pytest

from experiments import configs, evaluate
from omnimimic_jax.core import robot
from omnimimic_jax.core.errors import InputError
from omnimimic_jax.experiment.config import common_reference_labels

SHIPPED = robot.ASSET_DIR.parent / "policies" / "trot_pace_canter_pronk"


def test_every_variant_is_evaluated_against_the_common_r3_labels():
    # Table IV: R1 (masked) and R2 (naively reversed) are scored on the full method's R3 bank.
    for name in ("data_r1", "data_r2"):
        cfg = common_reference_labels(configs.EXPERIMENTS[name]())
        assert (cfg.bank_dir, cfg.label_variant) == ("motion_bank/labels", "R3")
        assert cfg.name == name  # nothing else changes
    # An R3 run keeps its own bank (e.g. the tracked one); a named bank is used as given.
    tracked = dataclasses.replace(configs.full_method(), bank_dir="motion_bank/labels_tracked")
    assert common_reference_labels(tracked).bank_dir == "motion_bank/labels_tracked"
    named = common_reference_labels(configs.EXPERIMENTS["data_r1"](), "/data/bank")
    assert (named.bank_dir, named.label_variant) == ("/data/bank", "R3")


def test_grid_evaluation_writes_results_and_resumes(tmp_path, bank_dir, capsys):
    args = [str(SHIPPED), "--protocols", "grid9", "--grid9-values", "2", "1", "1", "--steps", "60"]
    args += ["--chunk", "4", "--out", str(tmp_path), "--bank", str(bank_dir)]
    first = evaluate.main(args)
    out = capsys.readouterr().out
    assert out.count("grid9: rollouts") == 2  # 2 commands x 4 gaits in chunks of 4
    g9 = first["grid9"]
    assert set(g9["per_gait"]) == {"trot", "pace", "canter", "pronk"} and g9["mean"] > 0
    # Per-axis agreement (vx, vy, wz) on this grid too, as the fine grid reports it.
    assert len(g9["all_gaits_agreement"]) == 3 and set(g9["per_gait_agreement"]) == set(g9["per_gait"])
    # The training budget of the shipped policy's run, for experiments.compare's budget marks.
    assert (first["budget_iterations"], first["num_envs"]) == (2400, 4096)
    table = (tmp_path / "table.md").read_text()
    assert "| mean | OmniMimic (paper) | 0.2627 | 0.0357 | 0.0572 | 0.2266 | 0.2880 |" in table
    assert f"| mean | **ours** | n/a | n/a | n/a | n/a | {g9['mean']:.4f} |" in table
    chunks = sorted((tmp_path / "chunks").rglob("*.npy"))
    assert len(chunks) == 2 and not list((tmp_path / "chunks").rglob("*.tmp.npy"))
    # Started again: every chunk is read back, nothing is rolled out, the same scores.
    second = evaluate.main(args)
    assert "grid9: rollouts" not in capsys.readouterr().out
    assert second["grid9"]["per_gait"] == g9["per_gait"]
    # The chunks' own times (recorded when they ran) still add up after the resume.
    timing = second["grid9"]["chunk_seconds"]
    assert len(timing["chunks"]) == 2 and timing == g9["chunk_seconds"]
    assert timing["total"] == sum(c["seconds"] for c in timing["chunks"].values()) > 0
    assert json.loads((tmp_path / "results.json").read_text())["grid9"]["mean"] == g9["mean"]


def test_a_results_file_that_is_not_one_is_refused_by_name(tmp_path, bank_dir):
    """An OUT/results.json cut short (a call killed mid-write before writes were atomic) or of another
    shape is refused, naming it, before anything runs; it is neither merged over nor overwritten."""
    args = [str(SHIPPED), "--protocols", "grid9", "--grid9-values", "1", "1", "1", "--steps", "10"]
    args += ["--out", str(tmp_path), "--bank", str(bank_dir)]
    for text, found in (('{"grid9": {"mean"', "found no JSON"), ("[1, 2]", "found a JSON list")):
        (tmp_path / "results.json").write_text(text)
        with pytest.raises(
            InputError, match=rf"results.json: not an experiments.evaluate results file.*{found}"
        ):
            evaluate.main(args)
        assert (tmp_path / "results.json").read_text() == text
    assert not (tmp_path / "chunks").exists()


def test_a_later_protocol_keeps_what_the_results_name_the_export(tmp_path, bank_dir):
    """A shipped run's results.json (experiments.ship renamed its experiment, kept the run's as
    ``trained_as``) evaluated again with another protocol from another path of the same export keeps its
    name and path, which experiments.compare places and cites it by, and what it held, and gains the
    protocol."""
    out = tmp_path / "out"
    out.mkdir()
    shipped = {
        "policy": "assets/policies/trot_pace_canter_pronk",
        "policy_sha256": evaluate.export_fingerprint(SHIPPED),
        "experiment": "shipped_name",
        "trained_as": "the_runs_name",
        "grid9": {"mean": 0.2, "per_gait": {"trot": 0.1, "pace": 0.2, "canter": 0.3, "pronk": 0.2}},
    }
    (out / "results.json").write_text(json.dumps(shipped))
    copy = tmp_path / "copy"
    shutil.copytree(SHIPPED, copy)
    args = [str(copy), "--protocols", "qualitative", "--out", str(out), "--bank", str(bank_dir)]
    evaluate.main(args)
    merged = json.loads((out / "results.json").read_text())
    assert {k: merged[k] for k in shipped} == shipped and len(merged["qualitative"]) == 8
    assert merged["evaluated_at"]["qualitative"].endswith("on cpu")


def test_another_exports_results_or_chunks_are_never_merged_or_reused(tmp_path, bank_dir):
    """An OUT holds one export's evaluation: its results.json and every chunk record the export's
    fingerprint, and evaluating another export there is refused, naming the file, before anything is
    mixed; so is an older results file (no fingerprint) of another policy iteration."""
    out = tmp_path / "out"
    args = ["--protocols", "grid9", "--grid9-values", "1", "1", "1", "--steps", "60", "--chunk", "4"]
    args += ["--out", str(out), "--bank", str(bank_dir)]
    first = evaluate.main([str(SHIPPED), *args])
    assert (
        first["policy_sha256"] == evaluate.export_fingerprint(SHIPPED) and len(first["policy_sha256"]) == 16
    )
    records = [json.loads(p.read_text()) for p in (out / "chunks").rglob("*.json")]
    assert records and all(r["policy_sha256"] == first["policy_sha256"] for r in records)
    # Another export: the shipped one with one weight changed (same iteration and commit).
    other = tmp_path / "other"
    shutil.copytree(SHIPPED, other)
    with np.load(SHIPPED / "policy.npz") as z:
        arrays = {k: z[k] for k in z.files}
    first_key = sorted(arrays)[0]
    arrays[first_key] = arrays[first_key] + 1e-3
    np.savez(other / "policy.npz", **arrays)
    saved = (out / "results.json").read_text()
    with pytest.raises(
        InputError, match=r"out/results.json: holds an evaluation of another export \(policy_sha256"
    ):
        evaluate.main([str(other), *args])
    assert (out / "results.json").read_text() == saved
    # Its results moved aside, the chunks still name the first export.
    (out / "results.json").rename(tmp_path / "aside.json")
    with pytest.raises(InputError, match=r"grid9_0000_0_4.json: a chunk of another export"):
        evaluate.main([str(other), *args])
    # A results file from before fingerprints is compared by the policy's iteration and commit.
    legacy = {k: v for k, v in first.items() if k != "policy_sha256"} | {"policy_iteration": 2000}
    (out / "results.json").write_text(json.dumps(legacy))
    with pytest.raises(InputError, match=r"policy_iteration 2000 there, 2400 here"):
        evaluate.main([str(SHIPPED), *args])


def test_fine_grid_writes_agreement_and_figures(tmp_path, bank_dir):
    args = [str(SHIPPED), "--protocols", "fine", "--fine-values", "3", "2", "1", "--steps", "60"]
    results = evaluate.main([*args, "--chunk", "24", "--out", str(tmp_path), "--bank", str(bank_dir)])
    fine = results["fine"]
    assert len(fine["all_gaits_agreement"]) == 3 and set(fine["per_gait_agreement"]) == {
        "trot",
        "pace",
        "canter",
        "pronk",
    }
    assert all(0.0 <= a <= 100.0 for a in fine["all_gaits_agreement"])
    assert [len(c["values"]) for c in fine["marginal_agreement"]] == [3, 2, 1]
    for name in ("radar.png", "marginals.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_fine_grid_estimated_from_a_sample_of_its_commands(tmp_path, bank_dir):
    """fine_sample: the fine grid's agreement from some of its commands, with standard errors, kept apart
    from fine; the whole grid as the sample gives fine's numbers."""
    args = [str(SHIPPED), "--fine-values", "3", "2", "1", "--steps", "60", "--bank", str(bank_dir)]
    sampled = evaluate.main(
        [*args, "--protocols", "fine_sample", "--fine-sample", "3", "--out", str(tmp_path)]
    )
    entry = sampled["fine_sample"]
    assert (entry["commands"], entry["population"], entry["seed"]) == (3, 6, 0) and "fine" not in sampled
    assert len(entry["all_gaits_agreement_se"]) == 3 and set(entry["per_gait_agreement_se"]) == set(
        entry["per_gait_agreement"]
    )
    assert "estimated from 3 of its 6 commands" in (tmp_path / "table.md").read_text()
    whole = evaluate.main(
        [*args, "--protocols", "fine", "fine_sample", "--fine-sample", "6", "--out", str(tmp_path / "w")]
    )
    np.testing.assert_allclose(
        whole["fine_sample"]["all_gaits_agreement"], whole["fine"]["all_gaits_agreement"]
    )
    assert whole["fine_sample"]["all_gaits_agreement_se"] == [0.0, 0.0, 0.0]


def test_qualitative_protocol_renders_filmstrips(tmp_path, bank_dir):
    results = evaluate.main(
        [str(SHIPPED), "--protocols", "qualitative", "--out", str(tmp_path), "--bank", str(bank_dir)]
    )
    entries = results["qualitative"]
    assert [e["command"] for e in entries][:2] == [[1.0, 1.0, 1.0], [1.0, 1.0, -1.0]] and len(entries) == 8
    for e in entries:
        assert isinstance(e["success"], bool) and len(e["mean_velocity"]) == 3
    assert (tmp_path / "qualitative_trot.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (tmp_path / "table.md").read_text()
    followed = sum(e["success"] for e in entries)
    assert f"Fig. 7, trot from standing: {followed} of 8 combined commands followed" in table
    assert table.count("\n| (+1, +1, +1) | (") == 1 and table.count("\n| (-1, -1, -1) | (") == 1


def test_the_fig7_table_lists_each_command_with_its_velocity_fall_and_success():
    tracking = [
        {
            "command": [1.0, -1.0, 1.0],
            "mean_velocity": [0.8, -0.6, 0.9],
            "fell_at_step": None,
            "success": True,
        },
        {
            "command": [-1.0, 1.0, -1.0],
            "mean_velocity": [0.73, 0.14, -0.06],
            "fell_at_step": 120,
            "success": False,
        },
        {"command": [1.0, 1.0, 1.0], "mean_velocity": [0.5, 0.5, 0.5], "fell_at_step": None},  # not scored
    ]
    lines = evaluate.qualitative_markdown(tracking)
    assert lines[0].startswith("Fig. 7, trot from standing: 1 of 3 combined commands followed")
    assert lines[-3:] == [
        "| (+1, -1, +1) | (+0.80, -0.60, +0.90) | - | yes |",
        "| (-1, +1, -1) | (+0.73, +0.14, -0.06) | 120 | no |",
        "| (+1, +1, +1) | (+0.50, +0.50, +0.50) | - | n/a |",
    ]


def test_the_fine_grid_runs_by_default_only_on_a_gpu():
    assert evaluate.default_protocols("cpu") == ["reference", "grid9", "qualitative"]
    assert evaluate.default_protocols("gpu") == ["reference", "grid9", "fine", "qualitative"]


def test_qualitative_scores_its_commands_where_nothing_can_render(tmp_path, monkeypatch, capsys):
    """A GPU machine without an OpenGL backend (no PyOpenGL) still gets the protocol's successes."""

    def no_backend(*args, **kwargs):
        raise ImportError("Failed to import OpenGL backend (MUJOCO_GL='egl'): No module named 'OpenGL'")

    monkeypatch.setattr(evaluate.filmstrip, "FilmstripRenderer", no_backend)
    tracking = [
        {"command": [1.0, 1.0, 1.0], "mean_velocity": [0.8, 0.6, 0.9], "fell_at_step": None},
        {"command": [1.0, 1.0, 1.0], "mean_velocity": [0.8, 0.04, 0.97], "fell_at_step": None},
        {"command": [1.0, -1.0, 1.0], "mean_velocity": [0.8, -0.6, 0.9], "fell_at_step": 120},
    ]
    scored = evaluate.qualitative_filmstrips(tracking, np.zeros((10, 3, 19)), 0.02, tmp_path)
    assert [e["success"] for e in scored] == [True, False, False]  # vy below half; a fall
    assert not (tmp_path / "qualitative_trot.png").exists()
    printed = capsys.readouterr().out
    assert "no filmstrip" in printed and "No module named 'OpenGL'" in printed and "PyOpenGL" in printed
