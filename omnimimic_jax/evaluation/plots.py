"""Figures of the evaluation: per-axis agreement radar (the paper's Fig. 6) and marginal agreement over
the reference velocity distributions (Fig. 5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from omnimimic_jax.evaluation import paper

AXES = ("vx", "vy", "wz")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def radar(per_gait: dict[str, list[float]], all_gaits: list[float], path: Path) -> None:
    """Per-axis agreement (%) of every gait and of all gaits on a three-axis radar chart."""
    plt = _pyplot()
    angles = np.linspace(0, 2 * np.pi, len(AXES), endpoint=False)
    closed = np.concatenate([angles, angles[:1]])
    fig, ax = plt.subplots(figsize=(5.5, 5.5), subplot_kw={"polar": True})
    series = {**per_gait, "all gaits": all_gaits, "paper (all gaits)": paper.FINE_AGREEMENT}
    for name, values in series.items():
        v = np.concatenate([values, values[:1]])
        style = {"lw": 2.5, "color": "k"} if name == "all gaits" else {"lw": 1.2}
        if name.startswith("paper"):
            style = {"lw": 1.2, "ls": "--", "color": "grey"}
        ax.plot(closed, v, label=name, **style)
    ax.set_xticks(angles, AXES)
    ax.set_ylim(0, 100)
    ax.set_title("per-axis agreement (%), fine grid")
    ax.legend(loc="lower left", bbox_to_anchor=(-0.15, -0.15), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def marginals(curves: list[dict], reference_commands: dict[str, np.ndarray], c_max, path: Path) -> None:
    """Per axis: the histogram of the reference clips' velocities (solid, per gait) and the marginal
    agreement (dashed, right axis)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for a, ax in enumerate(axes):
        bins = np.linspace(-c_max[a], c_max[a], 41)
        for gait, cmd in reference_commands.items():
            hist, edges = np.histogram(cmd[:, a], bins=bins, density=True)
            ax.step(edges[:-1], hist, where="post", label=f"{gait} reference")
        ax.set_xlabel(f"{AXES[a]} command")
        ax.set_ylabel("reference density")
        twin = ax.twinx()
        twin.plot(curves[a]["values"], curves[a]["agreement"], "k--", label="agreement (all gaits)")
        twin.set_ylim(0, 100)
        twin.set_ylabel("agreement (%)")
        if a == 0:
            ax.legend(fontsize=7, loc="upper left")
            twin.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
