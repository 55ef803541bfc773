"""Export a run's actor: ``policy.npz`` + ``policy.json`` (see :mod:`omnimimic_jax.policy.export_format`).

    python -m experiments.export RUN_DIR OUT_DIR [--step N]

Restores the run's latest (or ``--step``) checkpoint onto a freshly built train state of the run's saved
config, then writes the export, stamped with the commit of the training session that reached that step
(from ``RUN_DIR/sessions.jsonl``; the working tree's only where the run has no session log). Training
already keeps the latest checkpoint's export in ``RUN_DIR/policy/``; this re-exports any kept checkpoint.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax

from experiments import cli, configs
from omnimimic_jax.experiment.run import build_trainer, export_policy, session_commit
from omnimimic_jax.learn.checkpoint import RunCheckpoints


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="run directory of experiments.train")
    parser.add_argument("out_dir", type=Path, help="directory to write policy.json and policy.npz into")
    parser.add_argument("--step", type=int, help="checkpoint step (default: the latest)")
    args = parser.parse_args(argv)
    config_path = args.run_dir / "config.json"
    if not config_path.is_file():
        raise SystemExit(f"{config_path}: missing; RUN_DIR must be a directory made by experiments.train")
    cfg = configs.from_dict(json.loads(config_path.read_text()))
    trainer = build_trainer(cfg)
    checkpoints = RunCheckpoints(args.run_dir / "checkpoints", cfg.keep_checkpoints, cfg.checkpoint_every)
    state, _ = checkpoints.restore(trainer.init(jax.random.PRNGKey(cfg.seed)), args.step)
    checkpoints.close()
    out = export_policy(state, cfg, args.out_dir, session_commit(args.run_dir, int(state.iteration)))
    print(f"exported iteration {int(state.iteration)} of {args.run_dir} to {out}")
    return out


if __name__ == "__main__":
    cli.run(main)
