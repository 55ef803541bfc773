"""Plot a label bank and compare the naive-reversal (R2) and completed (R3) backward labels.

    python -m experiments.inspect_labels [--set SET] [--bank DIR] [--out DIR]

Reads the R3 bank from ``--bank`` (default ``motion_bank/labels``; build it with ``make labels``),
builds the R2 backward labels in memory, prints their Force / Load / TD differences per gait and writes
``labels_<gait>.png`` (vertical forces, calf torques, load shares and touchdown impulses per condition)
into ``--out`` (default ``runs/inspect``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from experiments import cli
from omnimimic_jax.core import robot
from omnimimic_jax.core.dynamics import Go2Dynamics
from omnimimic_jax.labels import bank as label_bank
from omnimimic_jax.labels import io as label_io
from omnimimic_jax.labels.bank_agreement import label_differences
from omnimimic_jax.motion import load_set


def main(argv: list[str] | None = None) -> dict[str, dict[str, float]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="trot_pace_canter_pronk", help="motion set the bank was built from")
    parser.add_argument("--bank", default=str(label_io.DEFAULT_DIR), help="R3 label-bank directory")
    parser.add_argument(
        "--motion-dir", default=None, help="directory of the APEX clips (default: the usual search path)"
    )
    parser.add_argument("--out", default="runs/inspect", help="directory for the PNGs")
    args = parser.parse_args(argv)

    dyn = Go2Dynamics()
    loaded = load_set(args.set, args.motion_dir, dyn)
    fingerprint = loaded.motion_set.fingerprint()
    # Every gait's bank is read and checked before anything is written: a bad file stops the run whole.
    banks = {}
    for gait in loaded.clips:
        path = label_io.bank_path(args.bank, gait)
        banks[gait] = label_io.read_bank(path, dyn.model_hash(), fingerprint)
        if str(banks[gait]["variant"]) != label_io.COMPLETED_VARIANT:
            raise label_io.LabelBankError(
                f"{path}: variant: holds {banks[gait]['variant']} labels, expected "
                f"{label_io.COMPLETED_VARIANT} (build them with `make labels`)"
            )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table = {}
    print(f"{'gait':7s} {'Force RMSE N':>13s} {'Load RMSE':>10s} {'TD RMSE N s':>12s}   (R2 vs R3, backward)")
    for gait, clip in loaded.clips.items():
        r3 = banks[gait]
        r2 = label_bank.build_gait_bank(dyn, clip, variant="R2")
        table[gait] = label_differences(r2, r3)
        d = table[gait]
        print(f"{gait:7s} {d['force_rmse']:13.3f} {d['load_rmse']:10.4f} {d['td_rmse']:12.4f}")
        _plot(gait, r3, r2, out / f"labels_{gait}.png")
    mean = {k: float(np.mean([t[k] for t in table.values()])) for k in next(iter(table.values()))}
    print(f"{'mean':7s} {mean['force_rmse']:13.3f} {mean['load_rmse']:10.4f} {mean['td_rmse']:12.4f}")
    print(f"wrote {out}/labels_<gait>.png")
    table["mean"] = mean
    return table


def _plot(gait: str, r3: dict, r2: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = label_figure(gait, r3, r2)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def label_figure(gait: str, r3: dict, r2: dict):
    """One gait's labels (bank arrays of :func:`omnimimic_jax.labels.io.read_bank`) over the first 2 s of
    each condition: vertical foot forces, calf torques, load shares and touchdown impulses (rows), R3 with
    the R2 naive reversal dotted in the reversed conditions. Returns the matplotlib figure."""
    import matplotlib.pyplot as plt

    names = ("forward", "reversed", "reflected", "reversed-reflected")
    fps = float(r3["fps"])
    fig, axes = plt.subplots(4, 4, figsize=(15, 9), sharex=True)
    n = r3["qpos"].shape[1]
    t = np.arange(n) / fps
    show = t <= 2.0
    for c in range(4):
        ax = axes[0, c]
        for j, leg in enumerate(robot.LEGS):
            ax.plot(t[show], r3["foot_force"][c, show, j, 2], color=f"C{j}", label=leg, lw=1)
        if c in (1, 3):
            ax.plot(t[show], r2["foot_force"][c, show, 0, 2], "k:", lw=1, label="FL, R2")
        ax.set_title(names[c], fontsize=9)
        axes[1, c].plot(t[show], r3["tau"][c, show][:, 2::3], lw=1)
        if c in (1, 3):
            axes[1, c].plot(t[show], r2["tau"][c, show, 2], "k:", lw=1)
        axes[2, c].stackplot(t[show], r3["load_share"][c, show].T, colors=[f"C{j}" for j in range(4)])
        imp = np.linalg.norm(r3["touchdown_impulse"][c], axis=-1)
        for j in range(4):
            k = np.flatnonzero(r3["touchdown_valid"][c, :, j] & show)
            axes[3, c].stem(t[k], imp[k, j], linefmt=f"C{j}-", markerfmt=f"C{j}o", basefmt=" ")
        axes[3, c].set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=7, ncol=2)
    for ax, label in zip(
        axes[:, 0], ("f_z (N)", "calf tau (N m)", "load share", "TD impulse (N s)"), strict=True
    ):
        ax.set_ylabel(label)
    fig.suptitle(f"{gait}: R3 labels (dotted: R2 naive reversal)", fontsize=10)
    fig.tight_layout()
    return fig


if __name__ == "__main__":
    cli.run(main)
