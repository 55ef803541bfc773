"""The GPU job scripts' sweeps (``experiments/jobs/*.sh``) build the variants they say they do.

A job script's mistake (a misspelt key, values that do not line up) costs a scarce GPU call; here each
script runs with ``sweep.sh`` replaced by one that records its arguments, and those arguments go through
``experiments.sweep --dry-run``, which builds every variant's config without training."""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from experiments import sweep

JOBS = Path(__file__).resolve().parents[1] / "experiments" / "jobs"
RECORDER = '#!/usr/bin/env bash\nprintf "%s\\0" "$@" > "$RECORD"\n'


def sweep_of(script: str, tmp_path: Path, *args: str, **env: str) -> list:
    """The variants that ``experiments/jobs/SCRIPT LIMIT RUNS ARGS...`` would hand experiments.sweep."""
    shutil.copy(JOBS / script, tmp_path / script)
    (tmp_path / "sweep.sh").write_text(RECORDER)
    (tmp_path / "sweep.sh").chmod(0o755)
    record = tmp_path / "args"
    run_env = {**os.environ, "RECORD": str(record), **env}
    subprocess.run(["bash", str(tmp_path / script), "470", "runs", *args], check=True, env=run_env)
    limit, runs, name, *options = record.read_text().split("\0")[:-1]
    assert (limit, runs) == ("470", "runs")
    return sweep.main([name, *options, "--dry-run"])["variants"]


def test_the_lateral_screening_builds_its_eight_variants(tmp_path):
    variants = sweep_of("lateral_screening.sh", tmp_path, "--num-envs", "1536", CURRICULUM="600")
    cfgs = [v["config"] for v in variants]
    assert len(cfgs) == 8 and {c.num_envs for c in cfgs} == {1536}  # the later --num-envs wins
    assert {c.iterations for c in cfgs} == {600}
    paper, task_only = cfgs[0], cfgs[1]
    assert paper.env.command.curriculum_iterations == 600 and paper.env.guidance.enabled
    assert task_only.learner.ppo.group_weights == (0.0, 1.0) and not task_only.env.guidance.enabled
    assert task_only.env.command.curriculum_iterations == 1 and not task_only.env.physics_reward.enabled
    assert [c.env.guidance.decay_base for c in cfgs[:4]] == [0.998, 0.998, 0.99, 0.995]
    assert cfgs[4].env.sigmas.joint_imitation == 0.04 and cfgs[4].env.sigmas.feet_imitation == 0.04
    assert cfgs[5].env.imitation_command_gate == 1 and cfgs[6].env.sigmas.lin_vel_tracking == 1.0
    assert cfgs[7].learner.ppo.mirror_coef == 0.1
    # The style variants keep the paper's learner, but for the mirror loss's one coefficient.
    assert all(c.learner == paper.learner for c in cfgs[2:7])
    assert cfgs[7].learner == dataclasses.replace(
        paper.learner, ppo=dataclasses.replace(paper.learner.ppo, mirror_coef=0.1)
    )
    assert all(c.env.guidance.enabled and c.env.physics_reward.enabled for c in cfgs[2:])


def test_the_screening_keeps_the_papers_curriculum_by_default(tmp_path):
    cfgs = [v["config"] for v in sweep_of("lateral_screening.sh", tmp_path)]
    assert {(c.num_envs, c.iterations) for c in cfgs} == {(2048, 600)}
    assert [c.env.command.curriculum_iterations for c in cfgs] == [2000, 1] + [2000] * 6


def test_the_lead_check_repeats_the_decay_run_beside_its_controls(tmp_path):
    cfgs = [v["config"] for v in sweep_of("lateral_lead_check.sh", tmp_path)]
    assert len(cfgs) == 4 and {(c.num_envs, c.iterations) for c in cfgs} == {(4096, 600)}
    assert {c.env.command.curriculum_iterations for c in cfgs} == {2000}  # the lead's I_c, the paper's
    assert [c.env.guidance.decay_base for c in cfgs[:3]] == [0.998, 0.99, 0.995]
    task_only = cfgs[3]
    assert task_only.learner.ppo.group_weights == (0.0, 1.0)
    assert not task_only.env.guidance.enabled and not task_only.env.physics_reward.enabled


def test_a_dry_run_writes_nothing_and_refuses_what_the_sweep_would(tmp_path):
    vary = ["--vary", "env.guidance.decay_base=0.998,0.99", "--runs-dir", str(tmp_path), "--dry-run"]
    listed = sweep.main(["trot_pace_canter_pronk", *vary])["variants"]
    assert [v["label"] for v in listed] == ["v0_base", "v1_decay_base-0.99"]
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(SystemExit, match="unknown key"):
        sweep.main(["trot_pace_canter_pronk", "--vary", "env.no_such_key=1,2", "--dry-run"])
