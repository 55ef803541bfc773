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
    assert "policy commit abc1234; evaluated on NVIDIA H100 80GB HBM3 at commit def5678" in text
    assert (tmp_path / "cmp.md").read_text() == text
    # Protocols evaluated in separate calls are each named with their own commit and device.
    r = _results("trot_pace_canter_pronk") | {
        "evaluated_at": {"reference": "aaa on GPU-1", "grid9": "bbb on GPU-2", "qualitative": "ccc on cpu"}
    }
    (tmp_path / "trot_pace_canter_pronk" / "results.json").write_text(json.dumps(r))
    text = compare.main([dirs[0]])
    assert "policy commit abc1234; reference at aaa on GPU-1; grid9 at bbb on GPU-2 (runs/" in text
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


def test_results_without_an_experiment_are_refused(tmp_path):
    r = _results("x")
    del r["experiment"]
    (tmp_path / "results.json").write_text(json.dumps(r))
    with pytest.raises(SystemExit, match="has no 'experiment'"):
        compare.main([str(tmp_path)])
