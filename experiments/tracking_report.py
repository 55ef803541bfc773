"""Report on tracked forward labels: the tracking policies' forward tracking RMSE per clip, the
tracked-vs-inverse-dynamics difference in forward forces and torques, and the effect on the completed
backward labels (Force / Load / TD of the reversed condition, each bank against the other).

    python -m experiments.tracking_report [--seed-dir motion_bank/tracked_seeds]
        [--id-bank motion_bank/labels] [--tracked-bank motion_bank/labels_tracked] [--out DIR]
        [--runs RUN_DIR ...]

Writes ``tracking_report.json`` and ``tracking_report.md`` into ``--out`` (default: the seed dir).
``--runs`` names the tracking policies' run directories (``config.json`` and ``metrics.jsonl(.gz)``):
their training curves go into ``tracking_curves.png``, one line per gait, and the means of their last
tenth of iterations into the report. The numbers are :mod:`omnimimic_jax.tracking.report`'s.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from experiments import cli
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.experiment.run import final_training_summary, read_metrics
from omnimimic_jax.labels import io as label_io
from omnimimic_jax.motion.sources import GAITS, REPO_ROOT
from omnimimic_jax.tracking.report import (
    gait_report,
    markdown,
    plot_tracking_curves,
    run_gait,
    training_curves,
)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seed-dir",
        type=Path,
        default=REPO_ROOT / "motion_bank" / "tracked_seeds",
        help="directory of the tracked seeds",
    )
    parser.add_argument(
        "--id-bank", type=Path, default=label_io.DEFAULT_DIR, help="bank built from inverse-dynamics seeds"
    )
    parser.add_argument(
        "--tracked-bank",
        type=Path,
        default=REPO_ROOT / "motion_bank" / "labels_tracked",
        help="bank built from tracked seeds",
    )
    parser.add_argument("--gaits", nargs="+", default=list(GAITS), help="gaits to report")
    parser.add_argument("--out", type=Path, help="output directory (default: artifacts/tracking)")
    parser.add_argument("--runs", type=Path, nargs="*", default=[], help="tracking runs' directories")
    args = parser.parse_args(argv)
    report = {
        "seed_dir": str(args.seed_dir),
        "id_bank": str(args.id_bank),
        "tracked_bank": str(args.tracked_bank),
    }
    report["gaits"] = {}
    for gait in args.gaits:
        seed_path = args.seed_dir / f"{gait}.npz"
        if not seed_path.is_file():
            raise SystemExit(f"{seed_path}: no tracked seeds (python -m experiments.record_tracking ...)")
        with np.load(seed_path) as npz:
            seeds = {k: npz[k] for k in npz.files}
        id_bank = label_io.read_bank(label_io.bank_path(args.id_bank, gait))
        tracked = label_io.read_bank(label_io.bank_path(args.tracked_bank, gait))
        if str(tracked["seed_source"]) != "tracked" or str(id_bank["seed_source"]) != "inverse_dynamics":
            raise SystemExit(
                f"{args.tracked_bank} / {args.id_bank}: seed sources are '{tracked['seed_source']}' and "
                f"'{id_bank['seed_source']}', expected 'tracked' and 'inverse_dynamics'"
            )
        report["gaits"][gait] = gait_report(seeds, id_bank, tracked)
        # Which policy recorded the seeds, trained how far, where (record_tracking's meta_* fields).
        report["gaits"][gait]["seeds_from"] = {
            k[5:]: str(v) for k, v in seeds.items() if k.startswith("meta_")
        }
    out = args.out or args.seed_dir
    out.mkdir(parents=True, exist_ok=True)
    curves = {}
    for run in args.runs:
        gait, rows = run_gait(run), read_metrics(run)
        curves[gait] = training_curves(rows)
        summary = final_training_summary(rows, last=max(1, len(rows) // 10))
        report.setdefault("training", {})[gait] = {"run": str(run)} | summary
    if curves:
        plot_tracking_curves(curves, out / "tracking_curves.png")
    write_atomic(out / "tracking_report.json", lambda fh: fh.write(json.dumps(report, indent=1).encode()))
    text = markdown(report)
    write_atomic(out / "tracking_report.md", lambda fh: fh.write(text.encode()))
    print(text)
    return report


if __name__ == "__main__":
    cli.run(main)
