"""Learning evidence of a training run: curves, per-gait contact patterns and a command-tracking check.

    python -m experiments.learning_report RUN_DIR [--policy DIR] [--out DIR] [--bank DIR]

RUN_DIR is a run directory of ``experiments.train`` (or a committed artifact with the same files):
``config.json``, ``metrics.jsonl`` (or ``metrics.jsonl.gz``) and ``policy/`` (the export; ``--policy``
names another export directory). Writes into
``--out`` (default RUN_DIR):

* ``curves.png``: style and task reward per step, every named term, velocity-tracking errors, the
  schedules (p, d_t, alpha, rho), episode ends, action std and learning rate, per iteration;
* ``contact_patterns.png`` and the ``contact`` part of ``learning_report.json``: each gait from its
  reference's first frame with its reference command for 3 s, foot contacts (f_z > 1 N) beside the
  reference schedule, the agreement, and the in-phase correlation of the diagonal, lateral and
  fore-aft foot pairs, which tell trot, pace, canter and pronk apart;
* ``command_tracking``: trot from standing for the 8 sign combinations of (+-1 m/s, +-1 m/s,
  +-1 rad/s), mean base-frame velocity over 1-6 s (before any fall; a fall is reported).

Rollouts are deterministic (the actor's mean), with guidance, domain randomization and noise off; they
run on whatever JAX device is present (a CPU is enough: 8 envs).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from experiments import cli, configs
from omnimimic_jax.core.observation import GAITS
from omnimimic_jax.env.config import evaluation_config
from omnimimic_jax.env.state import Reference
from omnimimic_jax.evaluation.qualitative import command_tracking
from omnimimic_jax.evaluation.rollout import export_actor, first_done, rollout
from omnimimic_jax.experiment.run import build_env, final_training_summary, read_metrics
from omnimimic_jax.learn import gait_metrics
from omnimimic_jax.policy import export_format

FEET = ("FL", "FR", "RL", "RR")
FOOT_PAIRS = {"diagonal FL-RR": (0, 3), "lateral FL-FR": (0, 1), "fore-aft FL-RL": (0, 2)}
CONTACT_FORCE_N = 1.0
CONTACT_STEPS = 150  # 3 s


def _running_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Trailing mean of the last ``n`` finite values at each index (NaN before the first)."""
    finite = np.isfinite(x)
    total = np.cumsum(np.where(finite, x, 0.0))
    count = np.cumsum(finite)
    total = total - np.concatenate([np.zeros(n), total[:-n]])[: len(x)]
    count = count - np.concatenate([np.zeros(n), count[:-n]])[: len(x)]
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def lateral_gain_lines(row: dict, gaits) -> tuple[tuple[str, str, str], ...]:
    """The per-gait lateral-gain curves to draw, as (metric suffix, line style, label suffix): forward clips
    solid and time-reversed dashed where the run logs the gain per clip direction (``row``: its last
    metrics row), else the all-clip gain (runs between 5394de2 and the split)."""
    if gaits and f"{gait_metrics.GROUP}/lateral_gain_forward/{gaits[0]}" in row:
        return (("_forward", "-", " fwd"), ("_reversed", "--", " rev"))
    return (("", "-", ""),)


def plot_curves(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    it = np.array([r["iteration"] for r in rows])

    def series(key):  # NaN where a row lacks the key (per-gait metrics before 5394de2)
        return np.array([r.get(key, np.nan) for r in rows], dtype=float)

    by_gait = [g for g in GAITS if f"{gait_metrics.GROUP}/lateral_gain/{g}" in rows[-1]]
    # DOCE per clip (planar gain and p of each gait's forward and reversed clips), where the run logs it.
    per_clip = bool(by_gait) and f"{gait_metrics.GROUP}/planar_gain_forward/{by_gait[0]}" in rows[-1]
    n_rows = 2 + bool(by_gait) + per_clip
    fig, axes = plt.subplots(n_rows, 3, figsize=(16, 4.25 * n_rows))
    ax = axes[0, 0]
    ax.plot(it, series("style_reward"), label="style group")
    ax.plot(it, series("task_reward"), label="task group")
    ax.set_title("reward per control step")
    ax = axes[0, 1]
    for k in sorted(k for k in rows[0] if k.startswith("style/")):
        ax.plot(it, series(k), label=k.split("/")[1])
    ax.set_title("style terms (per step, scaled)")
    ax = axes[0, 2]
    for k in sorted(k for k in rows[0] if k.startswith("task/")):
        ax.plot(it, series(k), label=k.split("/")[1], lw=1)
    ax.set_yscale("symlog", linthresh=1e-4)
    ax.set_title("task terms (per step, scaled)")
    ax = axes[1, 0]
    ax.plot(it, series("lin_vel_error"), label="|c_xy - v_xy| (m/s)")
    ax.plot(it, series("yaw_rate_error"), label="|c_wz - w_z| (rad/s)")
    ax.set_title("velocity-tracking error (training commands)")
    ax = axes[1, 1]
    for k in ("curriculum_p", "d_t", "alpha", "rho", "gate"):
        ax.plot(it, series(k), label=k)
    ax.set_title("schedules")
    ax = axes[1, 2]
    ax.plot(it, series("action_std"), label="action std")
    ax.plot(it, series("learning_rate") * 1e3, label="learning rate x 1e3")
    ax.plot(it, series("episode_ends") / series("env_steps") * 100, label="episode ends per 100 steps")
    ax.plot(it, series("terminations") / series("env_steps") * 100, label="failures per 100 steps")
    ax.set_title("optimisation and episodes")
    per_gait_panels = (
        (
            "lateral_gain",
            lateral_gain_lines(rows[-1], by_gait),
            "lateral gain sum(c_y v_y) / sum(c_y^2), 25-iteration mean",
        ),
        ("lin_vel_error", (("", "-", ""),), "|c_xy - v_xy| (m/s) per gait, 25-iteration mean"),
        ("yaw_rate_error", (("", "-", ""),), "|c_wz - w_z| (rad/s) per gait, 25-iteration mean"),
    )
    directions = (("_forward", "-", " fwd"), ("_reversed", "--", " rev"))
    per_clip_panels = (
        ("planar_gain", directions, "planar gain sum(c . v) / sum(|c|^2), 25-iteration mean"),
        ("expansion_p", directions, "DOCE's p per clip (env.command.expansion_gate)"),
        ("failures_per_1000", (("", "-", ""),), "failures per 1,000 steps per gait, 25-iteration mean"),
    )
    panel_rows = [(axes[2], per_gait_panels)] if by_gait else []
    panel_rows += [(axes[3], per_clip_panels)] if per_clip else []
    for panel_axes, panels in panel_rows:
        for ax, (metric, lines, title) in zip(panel_axes, panels, strict=True):
            for colour, g in enumerate(by_gait):
                for suffix, style, tag in lines:
                    key = f"{gait_metrics.GROUP}/{metric}{suffix}/{g}"
                    y = series(key) if metric == "expansion_p" else _running_mean(series(key), 25)
                    ax.plot(it, y, style, color=f"C{colour}", label=g + tag)
            ax.set_title(title)
            ax.set_xlim(it[0], it[-1])  # where the run began logging them shows against its whole length
    for ax in axes.flat:
        ax.set_xlabel("iteration")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def contact_patterns(env, actor) -> tuple[dict, dict]:
    """Per gait: policy and reference contacts [T, 4], agreement and pair correlations."""
    gaits = env.config.gaits
    n = len(gaits)
    refs = Reference(
        gait=jnp.arange(n, dtype=jnp.int32), condition=jnp.zeros(n, jnp.int32), frame=jnp.zeros(n, jnp.int32)
    )
    commands = env.tables.command[jnp.arange(n), 0, 0]
    rec = rollout(env, actor, refs, commands, CONTACT_STEPS)
    contact = np.asarray(rec.foot_force_z) > CONTACT_FORCE_N
    ref_contact = np.asarray(rec.ref_contact) > 0.5
    ends = first_done(rec.done)
    summary, traces = {}, {}
    for g, gait in enumerate(gaits):
        t_end = int(ends[g])
        c, r = contact[:t_end, g], ref_contact[:t_end, g]

        def corr(x, i, j):
            a, b = x[:, i].astype(float), x[:, j].astype(float)
            if a.std() == 0 or b.std() == 0:
                return float("nan")
            return float(np.corrcoef(a, b)[0, 1])

        summary[gait] = {
            "steps_before_end": t_end,
            "agreement": float((c == r).mean()) if t_end else float("nan"),
            "duty_factor": c.mean(axis=0).round(3).tolist() if t_end else [],
            "reference_duty_factor": r.mean(axis=0).round(3).tolist() if t_end else [],
            "pair_correlation": {k: round(corr(c, *p), 3) for k, p in FOOT_PAIRS.items()},
            "reference_pair_correlation": {k: round(corr(r, *p), 3) for k, p in FOOT_PAIRS.items()},
            "command": np.asarray(commands[g]).round(3).tolist(),
            "mean_velocity": np.asarray(rec.base_velocity[:t_end, g], np.float64).mean(0).round(3).tolist(),
        }
        traces[gait] = (c, r)
    return summary, traces


def plot_contacts(traces: dict, summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(traces), 1, figsize=(12, 2.1 * len(traces)), sharex=True)
    for ax, (gait, (c, r)) in zip(np.atleast_1d(axes), traces.items(), strict=True):
        t = np.arange(len(c)) * 0.02
        for k in range(4):
            y = 3 - k
            ax.fill_between(t, y - 0.4, y + 0.4, where=r[:, k], color="tab:orange", alpha=0.35, step="post")
            ax.fill_between(t, y - 0.2, y + 0.2, where=c[:, k], color="k", step="post")
        ax.set_yticks(range(4), FEET[::-1])
        s = summary[gait]
        ax.set_title(
            f"{gait}: policy contacts (black) over the reference schedule (orange), agreement "
            f"{100 * s['agreement']:.0f} %",
            fontsize=9,
        )
    np.atleast_1d(axes)[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="run directory of experiments.train")
    parser.add_argument("--policy", type=Path, help="export directory (default: RUN_DIR/policy)")
    parser.add_argument("--out", type=Path, help="output directory (default: RUN_DIR)")
    parser.add_argument("--bank", help="label-bank directory (default: the run config's)")
    args = parser.parse_args(argv)
    out = args.out or args.run_dir
    out.mkdir(parents=True, exist_ok=True)
    cfg = configs.from_dict(json.loads((args.run_dir / "config.json").read_text()))
    if args.bank:
        cfg = dataclasses.replace(cfg, bank_dir=args.bank)
    rows = read_metrics(args.run_dir)
    plot_curves(rows, out / "curves.png")
    description, arrays = export_format.read_export(args.policy or args.run_dir / "policy")
    actor = export_actor(description, arrays)

    ref_env = build_env(cfg, evaluation_config(cfg.env))
    contact, traces = contact_patterns(ref_env, actor)
    plot_contacts(traces, contact, out / "contact_patterns.png")
    tracking = command_tracking(build_env(cfg, evaluation_config(cfg.env, start="standing")), actor)
    report = {
        "run": str(args.run_dir),
        "policy_iteration": description["iteration"],
        "policy_commit": description["commit"],
        "training": final_training_summary(rows),
        "contact": contact,
        "command_tracking": tracking,
    }
    (out / "learning_report.json").write_text(json.dumps(report, indent=1))
    print(f"training, mean of the last {report['training']['last']} iterations:")
    for k in ("style_reward", "task_reward", "lin_vel_error", "yaw_rate_error"):
        print(f"  {k:16s} {report['training'][k]:.4f}")
    print("contact patterns (policy | reference), in-phase correlation of foot pairs:")
    for gait, s in contact.items():
        pairs = " ".join(
            f"{k.split()[0]} {s['pair_correlation'][k]:+.2f}|{s['reference_pair_correlation'][k]:+.2f}"
            for k in FOOT_PAIRS
        )
        agreement = f"agreement {100 * s['agreement']:5.1f} %"
        print(f"  {gait:7s} {agreement} | {pairs} | steps {s['steps_before_end']}")
    print("trot from standing, mean base-frame velocity over 1-6 s:")
    for row in tracking:
        fell = f" fell at step {row['fell_at_step']}" if row["fell_at_step"] is not None else ""
        print(f"  command {row['command']} -> {row['mean_velocity']}  |error| {row['abs_error']}{fell}")
    return report


if __name__ == "__main__":
    cli.run(main)
