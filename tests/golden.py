"""The golden runs of the architecture refactor (#47): a fixed-seed 3-iteration CPU run (4 envs) of the
full method, the APEX baseline and a tracking config, reduced to numbers a refactor must reproduce.

``python tests/golden.py BANK_DIR OUT.json`` writes them with the code it imports (first run at commit
6215463, before the library took over assembly and the env step became stages; again when the PPO KL
became cancellation-free, ``test_golden.py`` says why); ``test_golden.py`` compares the current code's
numbers with ``tests/data/golden_runs.json``. The full method's run with its departures
(``trot_pace_canter_pronk`` since #43 settled its default) was added then; the first three are the
paper's settings, as first recorded (``PAPER_BASED``).
"""

from __future__ import annotations

import dataclasses
import json
import sys

import jax
import numpy as np

GOLDEN_EXPERIMENTS = ("paper_literal", "apex_baseline", "tracking_trot", "trot_pace_canter_pronk")
# Recorded with the paper's settings, before the full method had departures (PAPER_DEPARTURES, #43): these
# are built on paper_literal, as they were (the full method's run is now paper_literal's; apex_baseline
# is paper_literal with its VARIANT_CHANGES), so a new departure does not move them. The full method with
# its departures (the clock, the gates) was recorded when they came, at its own name.
PAPER_BASED = ("paper_literal", "apex_baseline", "tracking_trot")
ITERATIONS = 3
METRICS = (
    "style_reward",
    "task_reward",
    "lin_vel_error",
    "yaw_rate_error",
    "kl",
    "learning_rate",
    "value_loss",
)


def _build_trainer(cfg):
    try:
        from omnimimic_jax.experiment.run import build_trainer
    except ImportError:  # the code before the refactor: assembly lived in the script
        from experiments.train import build_trainer
    return build_trainer(cfg)


def golden_run(name: str, bank_dir: str) -> dict:
    """Metrics of every iteration and per-leaf sums of the final parameters of ``name`` (4 envs)."""
    from experiments import configs

    if name in PAPER_BASED:
        changes = {**configs.VARIANT_CHANGES, **getattr(configs, "TRACKING_CHANGES", {})}.get(name, {})
        cfg = configs.replace_fields(configs.paper_literal(), **changes)
    else:
        cfg = configs.get(name)
    cfg = dataclasses.replace(cfg, num_envs=4, bank_dir=bank_dir, seed=0)
    trainer = _build_trainer(cfg)
    state = trainer.init(jax.random.PRNGKey(0))
    metrics = []
    for _ in range(ITERATIONS):
        state, m = trainer.train_iteration(state)
        metrics.append({k: float(getattr(m, k)) for k in METRICS})
    leaves = jax.tree_util.tree_flatten_with_path(jax.device_get(state.params))[0]
    params = {jax.tree_util.keystr(p): float(np.asarray(x, np.float64).sum()) for p, x in leaves}
    return {"metrics": metrics, "param_sums": params}


def main(argv: list[str]) -> None:
    bank_dir, out = argv
    runs = {name: golden_run(name, bank_dir) for name in GOLDEN_EXPERIMENTS}
    with open(out, "w") as fh:
        json.dump({"iterations": ITERATIONS, "num_envs": 4, "runs": runs}, fh, indent=1)


if __name__ == "__main__":
    main(sys.argv[1:])
