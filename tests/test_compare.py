"""experiments.compare: placement of runs into Tables II-IV and the percent arithmetic."""

import json

import pytest

from experiments import compare


def _results(name, scale=1.0):
    ref = {k: scale * v for k, v in zip(compare.KINEMATIC_COLUMNS[:4] + compare.PHYSICAL_COLUMNS,
                                          (0.25, 0.03, 0.05, 0.2, 30.0, 0.3, 2.0), strict=True)}  # fmt: skip
    gaits = ("trot", "pace", "canter", "pronk")
    return {
        "experiment": name,
        "policy": f"runs/{name}",
        "policy_iteration": 2400,
        "budget_iterations": 2400,
        "seed": 0,
        "policy_commit": "abc1234",
        "commit": "def5678",
        "device": "NVIDIA H100 80GB HBM3",
        "reference": {
            "mean": ref,
            "gait_mean": {g: ref for g in gaits},
            "force_sample": "step_mean",
            "rmse_pooling": "components",
        },
        "grid9": {"mean": 0.3 * scale, "per_gait": {g: 0.3 * scale for g in gaits}},
    }


def test_percent_difference():
    assert compare.percent_difference(0.2, 0.25) == pytest.approx(-20.0)
    assert compare.percent_difference(0.3, 0.2) == pytest.approx(50.0)
    assert compare.cell(0.2, 0.25) == "0.2000 (-20.0 %)" and compare.cell(None, 0.25) == "no run"


def test_runs_are_placed_in_their_tables(tmp_path):
    dirs = []
    for name, scale in (("trot_pace_canter_pronk", 1.0), ("apex_baseline", 2.0), ("data_r1", 1.5)):
        d = tmp_path / name
        d.mkdir()
        (d / "results.json").write_text(json.dumps(_results(name, scale)))
        dirs.append(str(d))
    text = compare.main([*dirs, "--out", str(tmp_path / "cmp.md")])
    # Table II: the full method as OmniMimic, apex_baseline as APEX, no AMP run.
    assert "| mean | OmniMimic (ours) | 0.2500 (-4.8 %) |" in text  # (0.25 - 0.2627) / 0.2627
    assert "| mean | APEX (ours) | 0.5000 (+76.0 %) |" in text  # (0.5 - 0.2841) / 0.2841
    assert "| mean | AMP (ours) | no run | no run |" in text and "- AMP: no run." in text
    # Table III: A is the APEX run, D the full method; B and C have none.
    assert "| A (ours) | 0.5000 (+76.0 %) |" in text and "| B (ours) | no run |" in text
    # Table IV: R1 from data_r1 (Force 45 vs 34.584 N), R3 from the full method.
    assert "| R1 (ours) | 0.3750 (+32.4 %) |" in text and "45.0000 (+30.1 %)" in text
    assert "| R3 (ours) | 0.2500 (-4.8 %) |" in text
    no_sessions = "training device not recorded (no sessions.jsonl beside the evaluation)"
    assert (
        f"policy commit abc1234, {no_sessions}; evaluated on NVIDIA H100 80GB HBM3 at commit def5678" in text
    )
    assert (tmp_path / "cmp.md").read_text() == text
    # Protocols evaluated in separate calls are each named with their own commit and device.
    r = _results("trot_pace_canter_pronk") | {
        "evaluated_at": {"reference": "aaa on GPU-1", "grid9": "bbb on GPU-2", "qualitative": "ccc on cpu"}
    }
    (tmp_path / "trot_pace_canter_pronk" / "results.json").write_text(json.dumps(r))
    text = compare.main([dirs[0]])
    assert (
        "not recorded (no sessions.jsonl beside the evaluation); reference at aaa on GPU-1; grid9 at bbb"
        in text
    )
    assert f"(runs/trot_pace_canter_pronk; results {dirs[0]}/results.json)." in text
    assert "step-end" not in text and "per-foot Euclidean" not in text
    # An evaluation from before the step-mean forces is marked under every table it appears in, and
    # one from before component pooling as well.
    del r["reference"]["force_sample"]
    (tmp_path / "trot_pace_canter_pronk" / "results.json").write_text(json.dumps(r))
    text = compare.main([dirs[0]])
    assert text.count("grid9 at bbb on GPU-2; Force / Load / TD from step-end force samples (") == 3
    del r["reference"]["rmse_pooling"]
    (tmp_path / "trot_pace_canter_pronk" / "results.json").write_text(json.dumps(r))
    text = compare.main([dirs[0]])
    assert text.count("samples (an evaluation before step means); x_ee / Force / TD as per-foot") == 3


def test_reduced_budgets_are_marked(tmp_path):
    # An ablation set at an equal reduced budget (300 iterations x 256 envs of the named 2400 x 4096),
    # beside the full method at its own budget (4096 envs recorded) and one evaluation from before
    # num_envs was recorded (only its iterations can be compared).
    runs = {
        "trot_pace_canter_pronk": {"num_envs": 4096},
        "ablation_b": {"budget_iterations": 300, "num_envs": 256, "policy_iteration": 300},
        "ablation_d": {"budget_iterations": 300, "num_envs": 256, "policy_iteration": 300},
        "amp_baseline": {"budget_iterations": 10_000},
    }
    dirs = []
    for name, fields in runs.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.json").write_text(json.dumps(_results(name) | fields))
        dirs.append(str(tmp_path / name))
    reduced = "reduced budget: 300 iterations x 256 envs, not the experiment's 2400 x 4096"
    assert compare.budget_note(_results("ablation_b") | runs["ablation_b"]) == reduced
    assert compare.budget_note(_results("trot_pace_canter_pronk") | {"num_envs": 4096}) is None
    assert compare.budget_note(_results("amp_baseline") | {"budget_iterations": 10_000}) is None
    assert compare.budget_note(_results("custom_name") | {"budget_iterations": 5}) is None
    more = compare.budget_note(_results("ablation_c") | {"num_envs": 8192})
    assert more == "changed budget: 2400 iterations x 8192 envs, not the experiment's 2400 x 4096"
    text = compare.main(dirs)
    # Table III takes ablation_d (not the full-budget full method) as D: B and D at one reduced budget.
    assert "| B (ours, reduced budget) | 0.2500 (-13.6 %) |" in text  # (0.25 - 0.2893) / 0.2893
    assert "| D (ours, reduced budget) | 0.2500 (-4.8 %) |" in text
    assert f"- B: `ablation_b`, policy iteration 300 of a 300-iteration budget (**{reduced}**), seed" in text
    table3 = text.split("## Table III")[1].split("## Table IV")[0]
    assert "Unequal budgets" not in table3
    # Table II: the full method and AMP at their experiments' own budgets (2400 and 10,000) are equal;
    # Table IV: R3 = data_r3 or else the full method at 2400 x 4096, alone, so nothing to flag either.
    table2, table4 = text.split("## Table III")[0], text.split("## Table IV")[1]
    assert "| mean | OmniMimic (ours) |" in table2 and "| mean | AMP (ours) |" in table2
    assert "Unequal budgets" not in table2 and "| R3 (ours) |" in table4
    # A reduced A beside a full-budget D is flagged under Table III.
    runs["ablation_d"] = {"num_envs": 4096}
    (tmp_path / "ablation_d" / "results.json").write_text(
        json.dumps(_results("ablation_d") | runs["ablation_d"])
    )
    table3 = compare.main(dirs).split("## Table III")[1].split("## Table IV")[0]
    assert (
        f"- **Unequal budgets** across the rows of ours (B: {reduced}; D: its experiment's budget)." in table3
    )


def test_results_without_an_experiment_are_refused(tmp_path):
    r = _results("x")
    del r["experiment"]
    (tmp_path / "results.json").write_text(json.dumps(r))
    with pytest.raises(SystemExit, match="has no 'experiment'"):
        compare.main([str(tmp_path)])


def test_reference_against_other_labels_than_r3_is_marked(tmp_path):
    mark = "Force / Load / TD against the run's own R1 labels, not the common R3 labels"
    d = tmp_path / "data_r1"
    d.mkdir()
    # An evaluation that recorded no label variant read the run config's bank: data_r1's holds R1.
    (d / "results.json").write_text(json.dumps(_results("data_r1")))
    assert compare.main([str(d)]).count(mark) == 1  # under Table IV only
    assert compare.reference_label_variant(_results("trot_pace_canter_pronk")) == "R3"
    assert compare.reference_label_variant(_results("custom_name")) is None
    assert compare.reference_marks(_results("custom_name")) == []
    # Evaluated against the common labels (what experiments.evaluate records now): no mark.
    r = _results("data_r1")
    r["reference"] |= {"label_variant": "R3", "label_bank": "motion_bank/labels"}
    (d / "results.json").write_text(json.dumps(r))
    assert "not the common R3 labels" not in compare.main([str(d)])


def _artifact(root, name, config=None):
    """An artifact directory NAME/ with evaluation/results.json and, given ``config``, NAME/config.json."""
    (root / name / "evaluation").mkdir(parents=True)
    (root / name / "evaluation" / "results.json").write_text(json.dumps(_results(name)))
    if config is not None:
        (root / name / "config.json").write_text(json.dumps(compare.configs.to_dict(config)))
    return str(root / name / "evaluation")


def test_runs_with_other_settings_than_their_experiment_has_now_are_marked(tmp_path):
    from experiments import configs

    # apex_baseline as configs.py defines it now, up to what a run keeps and its budget (which the
    # results' budget_iterations and num_envs mark): no mark.
    now = configs.replace_fields(configs.get("apex_baseline"), checkpoint_every=7, iterations=300)
    text = compare.main([_artifact(tmp_path / "now", "apex_baseline", now)])
    assert "| mean | APEX (ours) |" in text and "other settings" not in text
    # One trained before the default's departures: the paper's prior decay and no clip clock.
    before = configs.replace_fields(
        configs.get("apex_baseline"), **{"env.guidance.decay_base": 0.998, "env.actor_clip_clock": False}
    )
    text = compare.main([_artifact(tmp_path / "before", "apex_baseline", before)])
    assert "| mean | APEX (ours, other settings) |" in text and "| A (ours, other settings) |" in text
    shown = "other settings than `apex_baseline` has now: env.guidance.decay_base 0.998 (now 0.99), "
    assert shown + "env.actor_clip_clock False (now True)**" in text
    # Without a config.json nothing is claimed either way.
    assert "other settings" not in compare.main([_artifact(tmp_path / "none", "apex_baseline")])


def test_each_run_names_the_devices_and_commits_it_trained_on(tmp_path):
    """From the run's sessions.jsonl beside its evaluation: consecutive invocations on one device at one
    commit make one stretch, which ends where the next starts (the last at the policy's iteration)."""
    d = _artifact(tmp_path, "ablation_c")
    sessions = [
        {"commit": "3824383", "device": "1 x NVIDIA H200", "start_iteration": 0},
        {"commit": "3824383", "device": "1 x NVIDIA H200", "start_iteration": 491},
        {"commit": "60dcd8f0123", "device": "1 x NVIDIA H200", "start_iteration": 1988},
        {"commit": "60dcd8f0123", "device": "1 x NVIDIA H100 80GB HBM3", "start_iteration": 2200},
    ]
    (tmp_path / "ablation_c" / "sessions.jsonl").write_text("".join(json.dumps(s) + "\n" for s in sessions))
    text = compare.main([d])
    assert (
        "policy commit abc1234, trained on 1 x NVIDIA H200 at 3824383 (iterations 0-1988), then 1 x NVIDIA "
        "H200 at 60dcd8f (iterations 1988-2200), then 1 x NVIDIA H100 80GB HBM3 at 60dcd8f (iterations "
        "2200-2400); evaluated on"
    ) in text


def test_two_results_of_one_experiment_are_refused(tmp_path):
    first, second = _artifact(tmp_path / "a", "data_r1"), _artifact(tmp_path / "b", "data_r1")
    with pytest.raises(
        SystemExit, match=r"b/data_r1/evaluation/results.json: a second result of .*'data_r1'"
    ):
        compare.main([first, second])


def _tracking(velocity_for):
    """The qualitative protocol's eight entries, each command's mean velocity from ``velocity_for``."""
    combos = [[x, y, w] for x in (1.0, -1.0) for y in (1.0, -1.0) for w in (1.0, -1.0)]
    entries = []
    for c in combos:
        v = velocity_for(c)
        ok = all(vi * ci > 0 and abs(vi) >= 0.5 * abs(ci) for vi, ci in zip(v, c, strict=True))
        entries.append({"command": c, "mean_velocity": v, "fell_at_step": None, "success": ok})
    return entries


def test_fig7_lists_each_command_for_table_twos_methods(tmp_path):
    """Fig. 7 beside Table II: each command's velocity and success per method, the count followed, the
    paper's words; a method without a run says so, one evaluated without the protocol says "not
    evaluated"; rows are matched by command, not by position."""
    full = _results("trot_pace_canter_pronk") | {"qualitative": _tracking(lambda c: [0.9 * x for x in c])}
    stuck = _tracking(lambda c: [0.73, 0.14, 0.04])  # one clip, whatever the command
    stuck[0]["fell_at_step"] = 120
    amp = _results("amp_baseline") | {"qualitative": stuck[::-1]}  # the same commands, reversed order
    apex = _results("apex_baseline")
    dirs = []
    for r in (full, amp, apex):
        d = tmp_path / r["experiment"]
        d.mkdir()
        (d / "results.json").write_text(json.dumps(r))
        dirs.append(str(d))
    text = compare.main(dirs)
    section = text[text.index("## Fig. 7") : text.index("## Table III")]
    assert "AMP remained nearly stationary for negative longitudinal commands" in section
    assert "| command (vx, vy, wz) | AMP (ours) | APEX (ours) | OmniMimic (ours) |" in section
    assert (
        "| (+1, +1, +1) | (+0.73, +0.14, +0.04) not followed, fell at 120 | not evaluated | "
        "(+0.90, +0.90, +0.90) followed |" in section
    )
    assert (
        "| (-1, -1, -1) | (+0.73, +0.14, +0.04) not followed | not evaluated | "
        "(-0.90, -0.90, -0.90) followed |" in section
    )
    assert "| followed | 0 of 8 | not evaluated | 8 of 8 |" in section
    text = compare.main(dirs[:1])
    assert "| followed | no run | no run | 8 of 8 |" in text
