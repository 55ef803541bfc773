"""Report on tracked forward labels: the tracking policies' forward tracking RMSE per clip, the
tracked-vs-inverse-dynamics difference in forward forces and torques, and the effect on the completed
backward labels (Force / Load / TD of the reversed condition, each bank against the other).

    python -m experiments.tracking_report [--seed-dir motion_bank/tracked_seeds]
        [--id-bank motion_bank/labels] [--tracked-bank motion_bank/labels_tracked] [--out DIR]

Writes ``tracking_report.json`` and ``tracking_report.md`` into ``--out`` (default: the seed dir).
Force is compared on frames where both banks' labels are valid and the reference foot is in stance (N),
Load on the same frames (share of total vertical force), TD on touchdown windows valid in both (N s).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from omnimimic_jax import robot
from omnimimic_jax.labels import io as label_io
from omnimimic_jax.motion.sources import GAITS, REPO_ROOT

FORWARD, REVERSED = 0, 1


def _rmse(x, mask=None) -> float:
    x = np.asarray(x, np.float64)
    if mask is not None:
        x = x[mask]
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def gait_report(seeds: dict, id_bank: dict, tracked_bank: dict) -> dict:
    """The numbers of one gait (arrays as read by ``np.load`` / :func:`label_io.read_bank`)."""
    mg = robot.total_mass() * robot.GRAVITY
    rmse = np.asarray(seeds["tracking_rmse"])
    both = [
        np.asarray(id_bank["valid"][c]) & np.asarray(tracked_bank["valid"][c]) for c in (FORWARD, REVERSED)
    ]
    out = {
        "tracking_rmse": {
            "mean": float(rmse.mean()),
            "median": float(np.median(rmse)),
            "max": float(rmse.max()),
        },
        "forward": {},
        "backward": {},
    }
    f_id, f_tr = (np.asarray(b["foot_force"][FORWARD]) for b in (id_bank, tracked_bank))
    t_id, t_tr = (np.asarray(b["tau"][FORWARD]) for b in (id_bank, tracked_bank))
    out["forward"] = {
        "force_rmse_N": _rmse(np.linalg.norm(f_tr - f_id, axis=-1)),  # per foot, 3-D
        "torque_rmse_Nm": _rmse(t_tr - t_id),
        "mean_total_fz_over_mg": {
            "inverse_dynamics": float(f_id[..., 2].sum(-1).mean() / mg),
            "tracked": float(f_tr[..., 2].sum(-1).mean() / mg),
        },
        "valid_fraction": {
            "inverse_dynamics": float(np.mean(id_bank["valid"][FORWARD])),
            "tracked": float(np.mean(tracked_bank["valid"][FORWARD])),
        },
    }
    c = REVERSED
    stance = np.asarray(id_bank["contact"][c]).astype(bool) & both[1][:, None]  # [N, 4]
    f_diff = np.linalg.norm(
        np.asarray(tracked_bank["foot_force"][c]) - np.asarray(id_bank["foot_force"][c]), axis=-1
    )
    load_diff = np.asarray(tracked_bank["load_share"][c]) - np.asarray(id_bank["load_share"][c])
    td = np.asarray(id_bank["touchdown_valid"][c]).astype(bool) & np.asarray(
        tracked_bank["touchdown_valid"][c]
    ).astype(bool)
    td_diff = np.linalg.norm(
        np.asarray(tracked_bank["touchdown_impulse"][c]) - np.asarray(id_bank["touchdown_impulse"][c]),
        axis=-1,
    )
    out["backward"] = {
        "force_rmse_N": _rmse(f_diff, stance),
        "load_rmse": _rmse(load_diff, stance),
        "td_rmse_Ns": _rmse(td_diff, td),
        "frames_compared": int(both[1].sum()),
        "touchdowns_compared": int(td.sum()),
        "valid_fraction": {
            "inverse_dynamics": float(np.mean(id_bank["valid"][c])),
            "tracked": float(np.mean(tracked_bank["valid"][c])),
        },
        "mean_confidence": {
            "inverse_dynamics": float(np.mean(id_bank["confidence"][c])),
            "tracked": float(np.mean(tracked_bank["confidence"][c])),
        },
    }
    return out


def markdown(report: dict) -> str:
    lines = [
        "| gait | tracking RMSE mean / max (rad) | fwd force diff (N) | fwd torque diff (N m) | "
        "fwd sum fz / mg (ID, tracked) | bwd Force (N) | bwd Load | bwd TD (N s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for gait, r in report["gaits"].items():
        t, f, b = r["tracking_rmse"], r["forward"], r["backward"]
        mg = f["mean_total_fz_over_mg"]
        cells = [
            f"{t['mean']:.4f} / {t['max']:.4f}",
            f"{f['force_rmse_N']:.2f}",
            f"{f['torque_rmse_Nm']:.3f}",
            f"{mg['inverse_dynamics']:.3f}, {mg['tracked']:.3f}",
            f"{b['force_rmse_N']:.2f}",
            f"{b['load_rmse']:.4f}",
            f"{b['td_rmse_Ns']:.3f}",
        ]
        lines.append(f"| {gait} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Forward: tracked minus inverse-dynamics labels on every frame (per-foot force vector, joint "
        "torques). "
        "Backward: the completed reversed labels built from each seed source, compared on frames valid in "
        "both and reference stance feet (Force, Load) and on touchdown windows valid in both (TD).",
        "",
        "Seeds recorded from:",
    ]
    for gait, r in report["gaits"].items():
        m = r.get("seeds_from", {})
        lines.append(
            f"- {gait}: {m.get('policy', '?')} (iteration {m.get('policy_iteration', '?')} of "
            f"{m.get('policy_budget', '?')}, commit {m.get('policy_commit', '?')}), recorded at commit "
            f"{m.get('commit', '?')} on {m.get('device', '?')}"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed-dir", type=Path, default=REPO_ROOT / "motion_bank" / "tracked_seeds")
    parser.add_argument("--id-bank", type=Path, default=label_io.DEFAULT_DIR)
    parser.add_argument("--tracked-bank", type=Path, default=REPO_ROOT / "motion_bank" / "labels_tracked")
    parser.add_argument("--gaits", nargs="+", default=list(GAITS))
    parser.add_argument("--out", type=Path)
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
    (out / "tracking_report.json").write_text(json.dumps(report, indent=1))
    text = markdown(report)
    (out / "tracking_report.md").write_text(text)
    print(text)
    return report


if __name__ == "__main__":
    main()
