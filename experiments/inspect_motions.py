"""Print per-clip, per-condition statistics of a motion set and plot contact schedules and commands.

    python -m experiments.inspect_motions [SET] [--motion-dir DIR] [--out DIR]

Per clip and condition: frames, duration, mean command, duty factor per foot; per clip: the
forward-kinematics foot error against the file's heading-frame foot columns and the file's velocity
columns against the position-derived velocities. Writes ``contacts_<SET>.png`` (stance schedules,
forward condition) and ``commands_<SET>.png`` (per-frame command distributions of all four conditions,
the solid curves of the paper's Fig. 5) into ``--out`` (default ``runs/inspect``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from experiments import cli
from omnimimic_jax.core import robot
from omnimimic_jax.motion import augment, csv_format, load_set
from omnimimic_jax.motion import clip as clip_lib

CONDITION_NAMES = {(1, 1): "forward", (-1, 1): "reversed", (1, -1): "reflected", (-1, -1): "rev-refl"}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "set", nargs="?", default="trot_pace_canter_pronk", help="motion set of motion_bank/manifest.toml"
    )
    parser.add_argument(
        "--motion-dir", default=None, help="directory of the APEX clips (default: the usual search path)"
    )
    parser.add_argument("--out", default="runs/inspect", help="directory for the PNGs")
    args = parser.parse_args(argv)

    loaded = load_set(args.set, args.motion_dir)
    print(f"motion set {args.set}: {loaded.motion_set.description}")
    print(f"clips from {loaded.motion_dir}; checksums match: {all(loaded.checksums_ok.values())}")
    header = (
        f"{'gait':7s} {'condition':10s} {'frames':>6s} {'dur s':>6s} "
        f"{'vx':>6s} {'vy':>6s} {'wz':>6s}  duty FL/FR/RL/RR"
    )
    print(header)
    summary = {}
    for gait, clip in loaded.clips.items():
        for c in augment.four_conditions(clip):
            mean = c.command.mean(axis=0)
            duty = c.contact.mean(axis=0)
            print(
                f"{gait:7s} {CONDITION_NAMES[c.condition]:10s} {c.num_frames:6d} {c.duration:6.2f} "
                f"{mean[0]:6.2f} {mean[1]:6.2f} {mean[2]:6.2f}  " + " ".join(f"{d:.2f}" for d in duty)
            )
    print(
        f"\n{'gait':7s} {'foot FK RMSE m':>15s} {'lin vel RMSE':>13s} {'ang vel RMSE':>13s} {'ang max':>8s}"
    )
    for spec in loaded.motion_set.clips:
        rows = csv_format.read_rows(loaded.motion_dir / spec.file, spec.first_row, spec.last_row)
        clip = loaded.clips[spec.gait]
        vel = clip_lib.file_velocity_error(rows, clip)
        foot = clip_lib.file_foot_error(rows, clip)
        summary[spec.gait] = {"foot_fk_rmse": foot, **vel}
        print(
            f"{spec.gait:7s} {foot:15.4f} {vel['lin_rmse']:13.4f} {vel['ang_rmse']:13.4f} "
            f"{vel['ang_max']:8.3f}"
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _plot(loaded.clips, out, args.set)
    print(f"\nwrote {out / f'contacts_{args.set}.png'} and {out / f'commands_{args.set}.png'}")
    return summary


def _plot(clips, out: Path, set_name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(clips), 1, figsize=(9, 1.6 * len(clips)), sharex=True)
    for ax, (gait, clip) in zip(np.atleast_1d(axes), clips.items(), strict=True):
        t = np.arange(clip.num_frames) / clip.fps
        for j, _leg in enumerate(robot.LEGS):
            on = clip.contact[:, j]
            ax.fill_between(t, j - 0.4, j + 0.4, where=on, step="mid", color=f"C{j}", linewidth=0)
        ax.set_yticks(range(4), robot.LEGS)
        ax.set_ylim(-0.6, 3.6)
        ax.invert_yaxis()
        ax.set_title(f"{gait}: stance (filled)", fontsize=9, loc="left")
        ax.set_xlim(0, min(3.0, t[-1]))
    np.atleast_1d(axes)[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(out / f"contacts_{set_name}.png", dpi=110)
    plt.close(fig)

    labels = ("v_x (m/s)", "v_y (m/s)", "w_z (rad/s)")
    bounds = (2.0, 2.0, 1.5)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.2))
    for axis, ax in enumerate(axes):
        per_gait = {
            g: np.concatenate([c.command[:, axis] for c in augment.four_conditions(clip)])
            for g, clip in clips.items()
        }
        span = max(bounds[axis], max(np.abs(v).max() for v in per_gait.values()))
        bins = np.linspace(-span, span, 81)
        for k, (gait, values) in enumerate(per_gait.items()):
            hist, edges = np.histogram(values, bins=bins, density=True)
            ax.plot(0.5 * (edges[1:] + edges[:-1]), hist, color=f"C{k}", label=gait)
        ax.set_xlabel(labels[axis])
        ax.set_xlim(-span, span)
        for b in (-bounds[axis], bounds[axis]):
            ax.axvline(b, color="0.6", linewidth=0.8, linestyle=":")  # target command bounds
    axes[0].set_ylabel("density (all four conditions)")
    axes[0].legend(fontsize=8)
    fig.suptitle("reference command distributions", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / f"commands_{set_name}.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    cli.run(main)
