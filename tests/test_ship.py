"""experiments.ship: a run is shipped as a named experiment only when it is that experiment's finished,
fully evaluated run; the two folders are written whole, and replaced only when asked."""

from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path

import pytest

from experiments import configs, ship
from omnimimic_jax.core import robot

SHIPPED = robot.ASSET_DIR.parent / "policies" / "trot_pace_canter_pronk"
ARTIFACTS = robot.ASSET_DIR.parents[1] / "artifacts" / "trot_pace_canter_pronk"


def _run(tmp_path: Path, **config_changes) -> Path:
    """A finished run directory of the shipped policy's run (its export and evaluation), as a sweep
    variant's would be: metrics.jsonl plain, a grid chunk beside the results. Its config is the full
    method's as configs.py defines it now (the shipped export may predate a departure; ship reads the
    config, not the export's layout)."""
    run = tmp_path / "runs" / "v0_base"
    (run / "policy").mkdir(parents=True)
    for name in ("policy.json", "policy.npz"):
        shutil.copy(SHIPPED / name, run / "policy" / name)
    config = configs.to_dict(configs.get("trot_pace_canter_pronk"))
    for dotted, value in config_changes.items():
        *path, leaf = dotted.split("__")
        node = config
        for key in path:
            node = node[key]
        node[leaf] = value
    (run / "config.json").write_text(json.dumps(config))
    shutil.copytree(ARTIFACTS / "evaluation", run / "evaluation")
    (run / "evaluation" / "chunks" / "fine").mkdir(parents=True)
    (run / "evaluation" / "chunks" / "fine" / "0000.npy").write_bytes(b"rollouts")
    (run / "sessions.jsonl").write_text('{"commit": "abc"}\n')
    (run / "metrics.jsonl").write_text('{"iteration": 1}\n')
    return run


def _ship(run: Path, tmp_path: Path, *args: str) -> dict:
    dirs = ["--policies-dir", str(tmp_path / "assets"), "--artifacts-dir", str(tmp_path / "artifacts")]
    return ship.main([str(run), "--no-reports", *dirs, *args])


def test_a_finished_evaluated_run_ships_whole_and_is_replaced_only_when_asked(tmp_path):
    run = _run(tmp_path)
    # Evaluated under its sweep's name: shipped, its results name the experiment (compare places rows so).
    results = json.loads((run / "evaluation" / "results.json").read_text())
    (run / "evaluation" / "results.json").write_text(json.dumps(results | {"experiment": "sweep_base"}))
    assert _ship(run, tmp_path, "--dry-run")["written"] is False
    assert not (tmp_path / "assets").exists() and not (tmp_path / "artifacts").exists()
    plan = _ship(run, tmp_path)
    policy, artifacts = plan["policy_dir"], plan["artifacts_dir"]
    assert policy == tmp_path / "assets" / "trot_pace_canter_pronk"
    assert sorted(p.name for p in policy.iterdir()) == ["config.json", "policy.json", "policy.npz"]
    assert (policy / "policy.npz").read_bytes() == (SHIPPED / "policy.npz").read_bytes()
    got = sorted(str(p.relative_to(artifacts)) for p in artifacts.rglob("*") if p.is_file())
    evaluation = sorted(f"evaluation/{p.name}" for p in (ARTIFACTS / "evaluation").iterdir() if p.is_file())
    assert got == sorted(["config.json", "metrics.jsonl.gz", "sessions.jsonl", *evaluation])  # no chunks
    assert gzip.decompress((artifacts / "metrics.jsonl.gz").read_bytes()) == b'{"iteration": 1}\n'
    assert json.loads((policy / "config.json").read_text())["name"] == "trot_pace_canter_pronk"
    shipped = json.loads((artifacts / "evaluation" / "results.json").read_text())
    assert shipped == results | {"experiment": "trot_pace_canter_pronk", "trained_as": "sweep_base"}
    with pytest.raises(SystemExit, match="exists: --replace replaces it"):
        _ship(run, tmp_path)
    (run / "sessions.jsonl").write_text('{"commit": "def"}\n')
    _ship(run, tmp_path, "--replace")
    assert (artifacts / "sessions.jsonl").read_text() == '{"commit": "def"}\n'
    leftovers = [p.name for p in (tmp_path / "artifacts").iterdir()]
    assert leftovers == ["trot_pace_canter_pronk"]  # no staging or replaced folder left behind


def test_a_run_that_is_not_the_experiments_is_refused_by_field(tmp_path):
    """Trained settings must be the experiment's as configs.py defines it; what a run keeps need not."""
    kept_more = _run(tmp_path / "a", policy_history_every=400, checkpoint_every=200)
    assert _ship(kept_more, tmp_path / "a", "--dry-run")["name"] == "trot_pace_canter_pronk"
    other = _run(tmp_path / "b", env__guidance__decay_base=0.95)
    decay = configs.get("trot_pace_canter_pronk").env.guidance.decay_base
    with pytest.raises(
        SystemExit, match=rf"env.guidance.decay_base \(run: 0.95, trot_pace_canter_pronk: {decay}\)"
    ):
        _ship(other, tmp_path / "b", "--dry-run")
    with pytest.raises(SystemExit, match=r"not apex_baseline's config"):
        _ship(_run(tmp_path / "c"), tmp_path / "c", "--dry-run", "--name", "apex_baseline")


def test_an_unfinished_or_partly_evaluated_run_is_refused(tmp_path):
    run = _run(tmp_path)
    results_path = run / "evaluation" / "results.json"
    results = json.loads(results_path.read_text())
    results_path.write_text(json.dumps({k: v for k, v in results.items() if k != "fine"}))
    with pytest.raises(SystemExit, match=r"results.json: lacks fine: python -m experiments.evaluate"):
        _ship(run, tmp_path)
    results_path.write_text(json.dumps(results | {"policy_iteration": 2000}))
    with pytest.raises(SystemExit, match="evaluates iteration 2000, the export is at 2400"):
        _ship(run, tmp_path)
    export = run / "policy" / "policy.json"
    export.write_text(json.dumps(json.loads(export.read_text()) | {"iteration": 1200}))
    with pytest.raises(SystemExit, match="iteration 1200 of 2400: train it to the end first"):
        _ship(run, tmp_path)
    assert not (tmp_path / "assets").exists()


def test_the_reports_run_on_the_shipped_folders(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(ship.subprocess, "run", lambda argv, check: calls.append(argv[2:]))
    ship.reports(tmp_path / "assets" / "x", tmp_path / "artifacts" / "x")
    policy, artifacts = str(tmp_path / "assets" / "x"), str(tmp_path / "artifacts" / "x")
    assert calls == [
        ["experiments.sim2sim", policy, "--out", str(Path(artifacts) / "sim2sim.json")],
        ["experiments.learning_report", artifacts, "--policy", policy],
        ["experiments.model_card", policy, "--artifacts", artifacts],
    ]
