"""How far a run has trained, asked without building anything (no MJX is imported, so the jobs in
``experiments/jobs`` ask it a second cheaper than ``experiments.train`` would answer).

A run saves its state (Orbax checkpoints, ``portable.npz``) and exports its policy at every save; a
finished sweep variant comes back from a device call with its export but without its state
(``experiments/jobs/sweep.sh``), so the export is the second witness of its progress.
"""

from __future__ import annotations

import json
from pathlib import Path

from omnimimic_jax.learn.checkpoint import latest_run, saved_iteration
from omnimimic_jax.policy.export_format import exported_iteration


def trained_iteration(run_dir: Path | str) -> int | None:
    """How far ``run_dir`` has trained: where its resume starts (its checkpoint or portable state), else
    its policy export's iteration; None when it holds neither."""
    saved = saved_iteration(run_dir)
    return saved if saved is not None else exported_iteration(run_dir)


def target_iterations(run_dir: Path | str) -> int:
    """The iterations ``run_dir`` is to train: its own ``config.json``'s."""
    return json.loads((Path(run_dir) / "config.json").read_text())["iterations"]


def finished(runs_dir: Path | str, *names: str) -> bool:
    """True when the latest run (:func:`~omnimimic_jax.learn.checkpoint.latest_run`) of every experiment
    in ``names`` under ``runs_dir`` has trained the iterations of its own ``config.json``."""
    for name in names:
        run = latest_run(Path(runs_dir) / name)
        if run is None:
            return False
        if (trained_iteration(run) or 0) < target_iterations(run):
            return False
    return True
