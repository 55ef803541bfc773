"""python artifacts/diagnostics/lateral/curriculum_curve.py OUT.json [RUN_DIR ...] (CPU, about 7 s).

When, during training, does a policy stop (or start) following the lateral command? From training metrics
only (no rollout): each run's lin-vel error |c_xy - v_xy| (mean over the batch, m/s, averaged over the 10
iterations up to each reported one) at DOCE's progress p, beside two floors computed from the same command
distribution (Eq. 5 over the label bank's reference commands c^E, every frame and condition alike, 200,000
draws per p, with the c_max of the run's config):

- ``never_sideways``: E|c_y|, the error of a policy that tracks v_x exactly and never moves sideways;
- ``ignore_expansion``: E|c_xy - c^E_xy|, one that keeps the clip's own velocity whatever the command.

A run whose error lies on ``never_sideways`` ignores the lateral command (its v_x error adds to it, so
lying below the line means the lateral command is partly followed). Runs: RUN_DIR ... (run directories
with ``config.json`` and ``metrics.jsonl`` or ``metrics.jsonl.gz``, read by
``experiment.run.read_metrics``: a screening variant's, say), default the full method shipped until
2026-12-25 (``artifacts/paper_literal/trot_pace_canter_pronk``, prior decay 0.998, 2,400 iterations) and
the 600-iteration run with APEX's decay 0.99 (``artifacts/diagnostics/prior_decay_099``), both 4,096
envs and DOCE's I_c = 2,000, so equal iterations are equal p; the two differ in the decay only (their
configs, compared field by field), at two commits (dd99fbe, 04b2e35) with the same env and PPO code."""

import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from omnimimic_jax.env import doce
from omnimimic_jax.env.go2 import CONDITION_SIGNS
from omnimimic_jax.experiment.run import read_metrics

ROOT = Path(__file__).resolve().parents[3]
BANK = ROOT / "motion_bank" / "labels"
DEFAULT_RUNS = (
    ROOT / "artifacts" / "paper_literal" / "trot_pace_canter_pronk",
    ROOT / "artifacts" / "diagnostics" / "prior_decay_099",
)
ITERATIONS = (100, 200, 300, 400, 500, 600, 800, 1200, 1600, 2000, 2400)
DRAWS = 200_000
WINDOW = 10  # iterations averaged up to each reported one


def reference_commands() -> tuple[np.ndarray, np.ndarray]:
    """c^E of every valid frame of every gait and condition of the bank, [N, 3], and its condition [N]."""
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


def floors(p: float, c_max, c_ref: np.ndarray, condition: np.ndarray) -> dict:
    """The two floors at progress ``p`` (one key per p, so equal p gives equal floors)."""
    k_pick, k_draw = jax.random.split(jax.random.fold_in(jax.random.PRNGKey(0), round(p * 1000)))
    pick = jax.random.randint(k_pick, (DRAWS,), 0, c_ref.shape[0])
    signs = jnp.asarray(CONDITION_SIGNS, jnp.float32)[jnp.asarray(condition)[pick]]
    c_e = jnp.asarray(c_ref)[pick]
    c = jax.vmap(doce.doce_command, in_axes=(0, 0, 0, 0, None, None))(
        jax.random.split(k_draw, DRAWS), c_e, signs[:, 0], signs[:, 1], p, jnp.asarray(c_max)
    )
    return {
        "never_sideways": round(float(jnp.mean(jnp.abs(c[:, 1]))), 3),
        "ignore_expansion": round(float(jnp.mean(jnp.linalg.norm(c[:, :2] - c_e[:, :2], axis=1))), 3),
    }


def curve(run: Path, c_ref: np.ndarray, condition: np.ndarray) -> list[dict]:
    rows = read_metrics(run)
    c_max = json.loads((run / "config.json").read_text())["env"]["command"]["c_max"]
    out = []
    reported = [i for i in ITERATIONS if i < len(rows)] + [len(rows)]  # and always the last one
    for it in reported:
        window = rows[max(it - WINDOW, 0) : it]
        mean = {
            k: float(np.mean([r[k] for r in window]))
            for k in ("curriculum_p", "lin_vel_error", "style_reward", "d_t")
        }
        out.append(
            {
                "iteration": it,
                "p": round(mean["curriculum_p"], 3),
                "lin_vel_error": round(mean["lin_vel_error"], 3),
                "style_reward": round(mean["style_reward"], 4),
                "d_t": round(mean["d_t"], 3),
                **floors(round(mean["curriculum_p"], 3), c_max, c_ref, condition),
            }
        )
    return out


def main(out: Path, runs: list[Path]) -> None:
    c_ref, condition = reference_commands()
    result = {"draws_per_p": DRAWS, "window_iterations": WINDOW, "runs": {}}
    for run in runs:
        rows = curve(run, c_ref, condition)
        name = str(run.resolve().relative_to(ROOT)) if run.resolve().is_relative_to(ROOT) else str(run)
        result["runs"][name] = rows
        for r in rows:
            print(
                f"{name} {r['iteration']:5d} p {r['p']:.3f} | error {r['lin_vel_error']:.3f} | "
                f"never sideways {r['never_sideways']:.3f} | ignore expansion {r['ignore_expansion']:.3f} | "
                f"d_t {r['d_t']:.3f} | style {r['style_reward']:.4f}",
                flush=True,
            )
    out.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main(Path(sys.argv[1]), [Path(a) for a in sys.argv[2:]] or list(DEFAULT_RUNS))
