"""Ship a finished, fully evaluated run as a named experiment's policy and results.

    python -m experiments.ship RUN_DIR [--name NAME] [--replace] [--no-reports] [--dry-run]
                               [--policies-dir assets/policies] [--artifacts-dir artifacts]

What ``assets/policies/NAME/`` and ``artifacts/NAME/`` hold must be NAME's policy as
``experiments/configs.py`` defines NAME now, so the run is refused, naming what is wrong, unless:

* its ``config.json`` is NAME's config (default NAME: the run's own experiment) field for field, up to
  the settings of what a run keeps (``policy_history_every``, ``checkpoint_every``, ``keep_checkpoints``)
  and the label bank's directory: a sweep variant or a run made with ``--set`` ships under a name once
  ``configs.py`` makes its settings that name's (e.g. a new default's ``PAPER_DEPARTURES``);
* its policy export has reached the config's iterations;
* its ``evaluation/results.json`` holds every protocol of ``experiments.evaluate`` (reference, grid9,
  fine, qualitative), evaluated on that export's iteration.

Then it writes ``POLICIES/NAME/`` (``policy.npz``, ``policy.json``, ``config.json``) and ``ARTIFACTS/NAME/``
(``config.json``, ``sessions.jsonl``, ``metrics.jsonl.gz``, ``train.log.gz`` where the run has one, and
``evaluation/`` without the grids' chunks; the config's ``name`` and the results' ``experiment`` are NAME,
the run's own experiment kept as the results' ``trained_as``), each folder staged beside its place and
renamed into it, so a folder is whole or absent; an existing NAME is replaced only with ``--replace``
(git keeps the old one). Last, unless ``--no-reports``, it runs on the CPU what the shipped folders also
hold: the sim-to-sim report (``sim2sim.json``, about 4 min), the learning report (curves, contact
patterns, about 1 min) and the model card (``POLICIES/NAME/README.md``). ``--dry-run`` checks and lists,
writing nothing.
"""

from __future__ import annotations

import argparse
import gzip
import json
import subprocess
import sys
from pathlib import Path

from experiments import cli, configs
from omnimimic_jax.core.atomic import write_folder
from omnimimic_jax.experiment.run import NOT_TRAINED

PROTOCOLS = ("reference", "grid9", "fine", "qualitative")
POLICY_FILES = ("policy.npz", "policy.json")


def check_shippable(run: Path, name: str) -> tuple[dict, dict]:
    """The run's saved config and its evaluation's results (as dicts) once ``run`` is found to be
    ``name``'s finished, fully evaluated run; else SystemExit naming the file and what it lacks or where
    it differs."""
    saved_path = run / "config.json"
    if not saved_path.is_file():
        raise SystemExit(f"ship: {saved_path}: no such file (a run directory of experiments.train?)")
    saved = json.loads(saved_path.read_text())
    cfg = configs.from_dict(saved)
    wanted = configs.get(name)
    differ = [d for d in configs.config_differences(cfg, wanted) if d[0] not in (*NOT_TRAINED, "name")]
    if differ:
        shown = ", ".join(f"{k} (run: {a!r}, {name}: {b!r})" for k, a, b in differ)
        raise SystemExit(
            f"ship: {saved_path} is not {name}'s config as experiments/configs.py defines it: {shown}. Make "
            f"those settings {name}'s there first, or ship it under the experiment whose settings it has"
        )
    policy = run / "policy" / "policy.json"
    if not policy.is_file():
        raise SystemExit(f"ship: {policy}: no such file (the run has no policy export)")
    iteration = json.loads(policy.read_text())["iteration"]
    if iteration < cfg.iterations:
        raise SystemExit(
            f"ship: {policy}: iteration {iteration} of {cfg.iterations}: train it to the end first"
        )
    results_path = run / "evaluation" / "results.json"
    results = json.loads(results_path.read_text()) if results_path.is_file() else {}
    missing = [p for p in PROTOCOLS if p not in results]
    if missing:
        raise SystemExit(
            f"ship: {results_path}: lacks {', '.join(missing)}: python -m experiments.evaluate {run} "
            f"--protocols {' '.join(missing)} --out {run / 'evaluation'} (fine on a GPU)"
        )
    if results.get("policy_iteration") != iteration:
        raise SystemExit(
            f"ship: {results_path}: evaluates iteration {results.get('policy_iteration')}, the export is at "
            f"{iteration}: evaluate the final export again"
        )
    return saved, results


def _artifact_files(run: Path) -> dict[str, Path | bytes]:
    """What ``ARTIFACTS/NAME/`` gets from the run: relative path -> source file (or gzipped content)."""
    files: dict[str, Path | bytes] = {"config.json": run / "config.json"}
    for name in ("sessions.jsonl", "train.log.gz", "metrics.jsonl.gz"):
        if (run / name).is_file():
            files[name] = run / name
    if "metrics.jsonl.gz" not in files and (run / "metrics.jsonl").is_file():
        files["metrics.jsonl.gz"] = gzip.compress((run / "metrics.jsonl").read_bytes(), mtime=0)
    for path in sorted((run / "evaluation").rglob("*")):
        inner = path.relative_to(run)
        if path.is_file() and "chunks" not in inner.parts:
            files[str(inner)] = path
    return files


def _refuse_existing(dests: tuple[Path, ...], replace: bool) -> None:
    """Refuse, before either is written, folders that exist where ``--replace`` was not given."""
    for dest in dests:
        if dest.exists() and not replace:
            raise SystemExit(f"ship: {dest} exists: --replace replaces it (git keeps the old one)")


def reports(policy_dir: Path, artifacts_dir: Path) -> None:
    """The shipped folders' CPU reports, each in its own process: sim2sim, learning report, model card."""
    python = [sys.executable, "-m"]
    subprocess.run(
        [*python, "experiments.sim2sim", str(policy_dir), "--out", str(artifacts_dir / "sim2sim.json")],
        check=True,
    )
    subprocess.run(
        [*python, "experiments.learning_report", str(artifacts_dir), "--policy", str(policy_dir)], check=True
    )
    card = [*python, "experiments.model_card", str(policy_dir), "--artifacts", str(artifacts_dir)]
    subprocess.run(card, check=True)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a finished run directory (or an unpacked sweep variant)")
    parser.add_argument("--name", help="the experiment to ship it as (default: the run's own)")
    parser.add_argument("--replace", action="store_true", help="replace NAME's shipped folders")
    parser.add_argument("--no-reports", action="store_true", help="skip sim2sim, learning report, model card")
    parser.add_argument("--dry-run", action="store_true", help="check and list, write nothing")
    parser.add_argument("--policies-dir", type=Path, default=Path("assets/policies"))
    parser.add_argument("--artifacts-dir", type=Path, default=Path("artifacts"))
    args = parser.parse_args(argv)
    run = args.run_dir
    saved_name = (
        json.loads((run / "config.json").read_text()).get("name") if (run / "config.json").is_file() else None
    )
    name = args.name or saved_name
    saved, results = check_shippable(run, name)
    policy_dir, artifacts_dir = args.policies_dir / name, args.artifacts_dir / name
    policy_files: dict[str, Path | bytes] = {f: run / "policy" / f for f in POLICY_FILES}
    # The shipped config names the experiment it is (a sweep variant's holds the sweep's base name).
    config = json.dumps(saved | {"name": name}, indent=1).encode()
    policy_files["config.json"] = config
    artifact_files = _artifact_files(run) | {"config.json": config}
    # Its results name the experiment too (experiments.compare places a row by it), and keep the run's own.
    if results.get("experiment") != name:
        results |= {"experiment": name, "trained_as": results.get("experiment")}
        artifact_files["evaluation/results.json"] = json.dumps(results, indent=1).encode()
    plan = {"name": name, "policy_dir": policy_dir, "artifacts_dir": artifacts_dir}
    print(f"ship {run} as {name}: {policy_dir}/ ({', '.join(policy_files)}), ", end="")
    print(f"{artifacts_dir}/ ({len(artifact_files)} files)")
    if args.dry_run:
        return plan | {"written": False}
    _refuse_existing((policy_dir, artifacts_dir), args.replace)
    write_folder(policy_dir, policy_files)
    write_folder(artifacts_dir, artifact_files)
    if not args.no_reports:
        reports(policy_dir, artifacts_dir)
    print(f"shipped: commit {policy_dir} and {artifacts_dir}; regenerate artifacts/comparison.md")
    return plan | {"written": True}


if __name__ == "__main__":
    cli.run(main)
