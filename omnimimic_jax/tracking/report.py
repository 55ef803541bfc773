"""The tracked-labels report (``python -m experiments.tracking_report``): per gait, the tracking policy's
forward tracking RMSE, the tracked-vs-inverse-dynamics difference in forward forces and torques, and the
effect on the completed backward labels (Force / Load / TD of the reversed condition, each bank against
the other); the tracking runs' training curves; the report as Markdown.

Force is compared on frames where both banks' labels are valid and the reference foot is in stance (N),
Load on the same frames (share of total vertical force), TD on touchdown windows valid in both (N s).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from omnimimic_jax.core import robot
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.evaluation import metrics
from omnimimic_jax.experiment.config import ConfigError
from omnimimic_jax.labels import events

FORWARD, REVERSED = 0, 1


def _rmse(x, mask=None) -> float:
    """RMSE of the differences ``x`` over the leading positions where ``mask`` is true (all by default),
    the x, y, z of a force or impulse pooled as samples (:func:`metrics.masked_rmse`)."""
    x = np.asarray(x, np.float64)
    return metrics.masked_rmse(x**2, np.ones(x.shape[:1]) if mask is None else mask)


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
        "force_rmse_N": _rmse(f_tr - f_id),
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
    f_diff = np.asarray(tracked_bank["foot_force"][c]) - np.asarray(id_bank["foot_force"][c])
    load_diff = np.asarray(tracked_bank["load_share"][c]) - np.asarray(id_bank["load_share"][c])
    td = np.asarray(id_bank["touchdown_valid"][c]).astype(bool) & np.asarray(
        tracked_bank["touchdown_valid"][c]
    ).astype(bool)
    td_diff = np.asarray(tracked_bank["touchdown_impulse"][c]) - np.asarray(id_bank["touchdown_impulse"][c])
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
        # What the confidence is made of, on frames valid in both: the base and joint acceleration
        # corrections' factors (the rest: contact transitions of the reference, touchdown-impulse checks).
        "confidence_factors": {
            name: dict(
                zip(
                    ("base", "joint"),
                    (float(np.mean(f[both[1]])) for f in _correction_factors(bank, c)),
                    strict=True,
                )
            )
            for name, bank in (("inverse_dynamics", id_bank), ("tracked", tracked_bank))
        },
    }
    return out


def _correction_factors(bank: dict, condition: int) -> tuple[np.ndarray, np.ndarray]:
    """The completed labels' acceleration factors [N] of ``condition`` (solved minus kinematic qacc)."""
    correction = np.asarray(bank["qacc"][condition]) - np.asarray(bank["qacc_kinematic"][condition])
    return events.correction_factors(correction)


CURVES = (
    ("style_reward", "style reward per step (imitation group)"),
    ("style/joint_imitation", "joint imitation term per step"),
    ("task_reward", "task reward per step"),
    ("failures_per_100_steps", "failures per 100 env steps"),
)


def run_gait(run_dir: Path) -> str:
    """The one gait a tracking run was trained on (its ``config.json``)."""
    config = json.loads((run_dir / "config.json").read_text())
    gaits = config["env"]["gaits"]
    if len(gaits) != 1 or not config["env"]["reference_observation"]:
        raise ConfigError(f"{run_dir}/config.json: env.gaits = {gaits}; expected one tracking run per clip")
    return gaits[0]


def training_curves(rows: list[dict]) -> dict[str, np.ndarray]:
    """Per-iteration series of :data:`CURVES` from a run's metrics rows."""
    out = {"iteration": np.array([r["iteration"] for r in rows])}
    for key, _ in CURVES[:3]:
        out[key] = np.array([r[key] for r in rows])
    out["failures_per_100_steps"] = np.array([100 * r["terminations"] / r["env_steps"] for r in rows])
    return out


def plot_tracking_curves(curves: dict[str, dict], path: Path) -> None:
    """One panel per entry of :data:`CURVES`, one line per gait, against the iteration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(CURVES), figsize=(4.2 * len(CURVES), 3.6))
    for ax, (key, title) in zip(axes, CURVES, strict=True):
        for gait, c in curves.items():
            ax.plot(c["iteration"], c[key], label=gait, lw=1.2)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    write_atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=110))
    plt.close(fig)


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
        "Forward: tracked minus inverse-dynamics labels on every frame (foot forces, joint torques). "
        "Every RMSE pools the x, y, z of a force or impulse as samples. "
        "Backward: the completed reversed labels built from each seed source, compared on frames valid in "
        "both and reference stance feet (Force, Load) and on touchdown windows valid in both (TD).",
        "",
        "Backward (reversed) confidence, mean over the condition's frames, and its acceleration factors "
        "exp(-e_base / 0.5) and exp(-e_joint / 0.25) on frames valid in both (`omnimimic_jax.labels.events`; "
        "the rest is the events' factors: contact transitions, which come from the reference, and the "
        "touchdown-impulse checks):",
        "",
        "| gait | confidence (ID, tracked) | base factor (ID, tracked) | joint factor (ID, tracked) |",
        "|---|---|---|---|",
    ]
    for gait, r in report["gaits"].items():
        b = r["backward"]
        conf, fac = b["mean_confidence"], b["confidence_factors"]
        pairs = [
            (conf["inverse_dynamics"], conf["tracked"]),
            (fac["inverse_dynamics"]["base"], fac["tracked"]["base"]),
            (fac["inverse_dynamics"]["joint"], fac["tracked"]["joint"]),
        ]
        lines.append(f"| {gait} | " + " | ".join(f"{a:.3f}, {t:.3f}" for a, t in pairs) + " |")
    lines += ["", "Seeds recorded from:"]
    for gait, r in report["gaits"].items():
        m = r.get("seeds_from", {})
        lines.append(
            f"- {gait}: {m.get('policy', '?')} (iteration {m.get('policy_iteration', '?')} of "
            f"{m.get('policy_budget', '?')}, commit {m.get('policy_commit', '?')}), recorded at commit "
            f"{m.get('commit', '?')} on {m.get('device', '?')}"
        )
    if report.get("training"):
        lines += [
            "",
            "Training of the tracking policies (mean of the last tenth of iterations; curves in "
            "`tracking_curves.png`):",
            "",
            "| gait | iterations | style reward | joint imitation | task reward | run |",
            "|---|---|---|---|---|---|",
        ]
        for gait, t in report["training"].items():
            cells = [t["style_reward"], t["style/joint_imitation"]]
            lines.append(
                f"| {gait} | {t['iterations']} | "
                + " | ".join(f"{x:.4f}" for x in cells)
                + f" | {t['task_reward']:+.4f} | {t['run']} |"
            )
    return "\n".join(lines) + "\n"
