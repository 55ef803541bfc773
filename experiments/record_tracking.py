"""Record tracked forward seeds from trained tracking policies (``tracking_<gait>`` experiments).

    python -m experiments.record_tracking RUN_OR_POLICY_DIR [...] [--out motion_bank/tracked_seeds]
                                          [--starts 8] [--settle 25]

Each policy is rolled out deterministically in its own env with guidance, randomization and noise off
and foot forces averaged over each step's substeps
(``omnimimic_jax.tracking.tracked_seeds.record_tracking``); the seeds are written to ``OUT/<gait>.npz``. Then
``make labels SEEDS=tracked SEED_DIR=OUT OUT=motion_bank/labels_tracked`` builds the bank from them.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import jax
import numpy as np

from experiments import cli
from omnimimic_jax.core import provenance
from omnimimic_jax.evaluation.rollout import export_actor
from omnimimic_jax.experiment.config import find_config
from omnimimic_jax.experiment.run import build_env
from omnimimic_jax.motion.sources import REPO_ROOT
from omnimimic_jax.policy import export_format
from omnimimic_jax.tracking import tracked_seeds


def record_one(source: Path, out: Path, starts: int, settle: int) -> dict:
    policy_dir = export_format.export_dir(source)
    description, arrays = export_format.read_export(policy_dir)
    cfg = find_config(policy_dir)
    if not cfg.env.reference_observation or len(cfg.env.gaits) != 1:
        raise SystemExit(
            f"{policy_dir}: experiment '{cfg.name}' is not a tracking policy (expected one gait and "
            "env.reference_observation = true: the tracking_<gait> experiments)"
        )
    gait = cfg.env.gaits[0]
    t0 = time.perf_counter()
    env = build_env(cfg, tracked_seeds.recording_config(cfg.env))
    seeds = tracked_seeds.record_tracking(env, export_actor(description, arrays), gait, starts, settle)
    meta = {
        "policy": policy_dir,
        "policy_commit": description["commit"],
        "policy_iteration": description["iteration"],
        "policy_budget": f"{cfg.iterations} iterations x {cfg.num_envs} envs",
        "commit": provenance.commit(),
        "device": jax.devices()[0].device_kind,
    }
    path = tracked_seeds.write_seeds(out, gait, seeds, meta)
    rmse = seeds["tracking_rmse"]
    total_fz = seeds["force"][..., 2].sum(-1)
    print(
        f"{gait}: {path} | tracking RMSE mean {rmse.mean():.4f} rad, max {rmse.max():.4f} | "
        f"mean total fz {total_fz.mean():.1f} N | {len(np.unique(seeds['start_frame']))} starts used | "
        f"{time.perf_counter() - t0:.1f} s",
        flush=True,
    )
    return {"gait": gait, "path": str(path), "tracking_rmse_mean": float(rmse.mean())}


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sources", type=Path, nargs="+", help="run or export directories")
    parser.add_argument(
        "--out",
        type=Path,
        default=REPO_ROOT / "motion_bank" / "tracked_seeds",
        help="directory for the tracked seeds <gait>.npz",
    )
    parser.add_argument("--starts", type=int, default=8, help="rollouts per clip, evenly spaced starts")
    parser.add_argument("--settle", type=int, default=25, help="frames after a start before it is used")
    args = parser.parse_args(argv)
    return [record_one(source, args.out, args.starts, args.settle) for source in args.sources]


if __name__ == "__main__":
    cli.run(main)
