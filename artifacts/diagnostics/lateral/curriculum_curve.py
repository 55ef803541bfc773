"""python artifacts/diagnostics/lateral/curriculum_curve.py OUT.json (CPU, about 20 s).

When, during training, does the policy stop following the lateral command? From committed training
metrics only (no rollout): each run's lin-vel error |c_xy - v_xy| (mean over the batch, m/s) at DOCE's
progress p, beside two floors computed from the same command distribution (Eq. 5 over the label bank's
reference commands c^E, every frame and condition alike, 200,000 draws per p):

- ``ignore_lateral``: E|c_y|, the error of a policy that tracks v_x exactly and never moves sideways;
- ``ignore_expansion``: E|c_xy - c^E_xy|, one that keeps the clip's own velocity whatever the command.

A run whose error lies on ``ignore_lateral`` ignores the lateral command (its v_x error adds to it, so
lying below the floor means the lateral command is partly followed). Runs: the shipped full method
(``artifacts/trot_pace_canter_pronk``, prior decay 0.998, 2,400 iterations) and the 600-iteration run with
APEX's decay 0.99 (``artifacts/diagnostics/prior_decay_099``), both 4,096 envs and DOCE's I_c = 2,000
iterations, so equal iterations are equal p; the two differ in the decay only (their configs, compared
field by field), at two commits (dd99fbe, 04b2e35) with the same env and PPO code."""

import gzip
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from omnimimic_jax.env import doce
from omnimimic_jax.env.go2 import CONDITION_SIGNS

ROOT = Path(__file__).resolve().parents[3]
BANK = ROOT / "motion_bank" / "labels"
RUNS = {
    "paper (decay 0.998)": ROOT / "artifacts" / "trot_pace_canter_pronk",
    "decay 0.99": ROOT / "artifacts" / "diagnostics" / "prior_decay_099",
}
DRAWS = 200_000
WINDOW = 10  # iterations averaged around each reported one


def reference_commands() -> np.ndarray:
    """c^E of every valid frame of every gait and condition of the bank, [N, 3], and its condition."""
    commands, conditions = [], []
    for path in sorted(BANK.glob("*.npz")):
        bank = np.load(path)
        for condition in range(bank["command"].shape[0]):
            valid = bank["valid"][condition].astype(bool)
            commands.append(bank["command"][condition][valid])
            conditions.append(np.full(valid.sum(), condition))
    if not commands:
        raise SystemExit(f"{BANK}: no label bank (*.npz); run `make labels` first")
    return np.concatenate(commands).astype(np.float32), np.concatenate(conditions)


def floors(p: float, c_ref: np.ndarray, condition: np.ndarray, key) -> dict:
    k_pick, k_draw = jax.random.split(key)
    pick = jax.random.randint(k_pick, (DRAWS,), 0, c_ref.shape[0])
    signs = jnp.asarray(CONDITION_SIGNS, jnp.float32)[jnp.asarray(condition)[pick]]
    c_e = jnp.asarray(c_ref)[pick]
    c = jax.vmap(doce.doce_command, in_axes=(0, 0, 0, 0, None))(
        jax.random.split(k_draw, DRAWS), c_e, signs[:, 0], signs[:, 1], p
    )
    return {
        "ignore_lateral": float(jnp.mean(jnp.abs(c[:, 1]))),
        "ignore_expansion": float(jnp.mean(jnp.linalg.norm(c[:, :2] - c_e[:, :2], axis=1))),
    }


def main(out: Path) -> None:
    c_ref, condition = reference_commands()
    curves = {}
    for name, run in RUNS.items():
        rows = [json.loads(line) for line in gzip.open(run / "metrics.jsonl.gz", "rt")]
        curves[name] = rows
    key = jax.random.PRNGKey(0)
    table = []
    for it in (100, 200, 300, 400, 500, 600, 800, 1200, 1600, 2000, 2400):
        lo = it - WINDOW
        row = {"iteration": it}
        for name, rows in curves.items():
            if it <= len(rows):
                window = rows[lo:it]
                row[name] = {
                    "p": round(float(np.mean([r["curriculum_p"] for r in window])), 3),
                    "lin_vel_error": round(float(np.mean([r["lin_vel_error"] for r in window])), 3),
                    "style_reward": round(float(np.mean([r["style_reward"] for r in window])), 4),
                    "d_t": round(float(np.mean([r["d_t"] for r in window])), 3),
                }
        p = row["paper (decay 0.998)"]["p"]
        key, sub = jax.random.split(key)
        row["floors"] = {k: round(v, 3) for k, v in floors(p, c_ref, condition, sub).items()}
        table.append(row)
        cells = [
            f"{it:5d} p {p:.3f}",
            f"floors {row['floors']['ignore_lateral']:.3f} / {row['floors']['ignore_expansion']:.3f}",
        ]
        for name in curves:
            if name in row:
                cells.append(
                    f"{name}: err {row[name]['lin_vel_error']:.3f} d_t {row[name]['d_t']:.3f} "
                    f"style {row[name]['style_reward']:.4f}"
                )
        print(" | ".join(cells), flush=True)
    out.write_text(
        json.dumps(
            {
                "runs": {k: str(v.relative_to(ROOT)) for k, v in RUNS.items()},
                "draws_per_p": DRAWS,
                "window_iterations": WINDOW,
                "rows": table,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main(Path(sys.argv[1]))
