"""Sim-to-sim report: the command-grid RMSE of an exported policy in MJX and in native MuJoCo, per gait.

    python -m experiments.sim2sim POLICY_DIR [--subset 2,4,6] [--steps 1602] [--out FILE.json]

Commands: the Grid-9^3 values (nine per axis, vx, vy in [-2, 2] m/s, wz in [-1.5, 1.5] rad/s) at the
indices ``--subset`` of each axis (default 2,4,6: vx, vy in {-1, 0, 1} m/s, wz in {-0.75, 0, 0.75} rad/s,
27 commands per gait; ``--subset 0,1,2,3,4,5,6,7,8`` is the whole grid). Each command: one rollout from
standing, the first 50 steps not scored, the terminal velocity held after a fall; the score is the
three-component RMSE. MJX runs our evaluation environment (its 2-iteration solver), native MuJoCo the
same MJCF with a converged solver (:mod:`omnimimic_jax.policy.native`). The experiment config is read from
``POLICY_DIR/config.json`` or the directory above it. The MJX side reads the common R3 labels, as
``experiments.evaluate`` does (the run's own bank if it holds R3 labels, else ``motion_bank/labels``);
``--bank DIR`` names another.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from experiments import cli, configs
from omnimimic_jax.env.config import evaluation_config
from omnimimic_jax.evaluation import grid
from omnimimic_jax.evaluation.rollout import export_actor, grid_velocities
from omnimimic_jax.experiment.config import common_reference_labels
from omnimimic_jax.experiment.run import build_env
from omnimimic_jax.policy import export_format
from omnimimic_jax.policy.deploy import NumpyPolicy
from omnimimic_jax.policy.native import NativeSim


def subset_commands(indices: list[int]) -> np.ndarray:
    axes = [np.linspace(-c, c, 9)[indices] for c in grid.C_MAX]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T


def native_velocities(policy: NumpyPolicy, gait: str, commands: np.ndarray, steps: int):
    sim = NativeSim(policy)
    velocity = np.zeros((steps, len(commands), 3))
    end = np.full(len(commands), steps)
    for b, command in enumerate(commands):
        sim.reset()
        for t in range(steps):
            sim.control_step(command, gait)
            velocity[t, b] = sim.base_velocity()
            if sim.fallen():
                end[b] = t + 1  # the falling step is recorded, as the env records its last step
                break
    return velocity, end


def score(velocity, end, commands) -> dict:
    sq = grid.squared_errors(velocity, commands, end)
    return {
        "rmse": grid.three_component_rmse(sq),
        "rmse_per_axis": np.sqrt(sq.mean(axis=(0, 1))).round(4).tolist(),
        "falls": int((end < velocity.shape[0]).sum()),
    }


def markdown(result: dict) -> str:
    """The report as a markdown table: per gait, three-component RMSE and per-axis RMSE, both engines."""
    lines = [
        f"Sim-to-sim, {result['policy']} (iteration {result['policy_iteration']}, "
        f"commit {result['policy_commit']}): {len(result['commands'])} commands of Grid-9^3 per gait, "
        f"{result['steps']} control steps each from standing, first {grid.DISCARD_STEPS} not scored.",
        "",
        "| gait | MJX RMSE | MJX vx / vy / wz | MJX falls "
        "| native RMSE | native vx / vy / wz | native falls |",
        "|---|---|---|---|---|---|---|",
    ]
    for gait, g in result["gaits"].items():
        m, n = g["mjx"], g["native"]
        axes = lambda x: " / ".join(f"{v:.3f}" for v in x["rmse_per_axis"])  # noqa: E731
        mjx_cells = f"{m['rmse']:.4f} | {axes(m)} | {m['falls']}"
        lines.append(f"| {gait} | {mjx_cells} | {n['rmse']:.4f} | {axes(n)} | {n['falls']} |")
    lines.append(f"| mean | {result['mjx_mean_rmse']:.4f} | | | {result['native_mean_rmse']:.4f} | | |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy_dir", type=Path, help="export directory or a run directory")
    parser.add_argument("--subset", default="2,4,6", help="indices (0-8) of each axis's nine grid values")
    parser.add_argument("--steps", type=int, default=grid.GRID_STEPS, help="control steps per rollout")
    parser.add_argument("--gaits", nargs="+", help="gaits to compare (default: all of the policy's)")
    parser.add_argument("--out", type=Path, help="write the report here as JSON, its table beside it as .md")
    parser.add_argument("--bank", help="R3 label-bank directory (default: as experiments.evaluate's --bank)")
    args = parser.parse_args(argv)
    policy_dir = export_format.export_dir(args.policy_dir)  # a run directory's policy/, or the export
    cfg = common_reference_labels(configs.find_config(policy_dir), args.bank)
    description, arrays = export_format.read_export(policy_dir)
    policy = NumpyPolicy(description, arrays, str(policy_dir))
    env = build_env(cfg, evaluation_config(cfg.env, start="standing"))
    actor = export_actor(description, arrays)
    commands = subset_commands([int(i) for i in args.subset.split(",")])
    result = {
        "policy": str(policy_dir),
        "policy_iteration": policy.description["iteration"],
        "policy_commit": policy.description["commit"],
        "commands": commands.tolist(),
        "steps": args.steps,
        "gaits": {},
    }
    print(f"{len(commands)} commands x {args.steps} steps per gait (subset {args.subset} of Grid-9^3)")
    for gait in args.gaits or policy.gaits:
        t0 = time.perf_counter()
        gait_index = env.config.gaits.index(gait)
        mjx_score = score(*grid_velocities(env, actor, gait_index, commands, args.steps), commands)
        t1 = time.perf_counter()
        native_score = score(*native_velocities(policy, gait, commands, args.steps), commands)
        t2 = time.perf_counter()
        result["gaits"][gait] = {"mjx": mjx_score, "native": native_score}
        m, n = mjx_score, native_score
        print(
            f"{gait:7s} MJX RMSE {m['rmse']:.4f} {m['rmse_per_axis']} falls {m['falls']} | "
            f"native MuJoCo RMSE {n['rmse']:.4f} {n['rmse_per_axis']} falls {n['falls']} | "
            f"{t1 - t0:.0f} s + {t2 - t1:.0f} s",
            flush=True,
        )
    for engine in ("mjx", "native"):
        result[f"{engine}_mean_rmse"] = float(np.mean([g[engine]["rmse"] for g in result["gaits"].values()]))
    means = f"MJX {result['mjx_mean_rmse']:.4f}, native MuJoCo {result['native_mean_rmse']:.4f}"
    print(f"mean over gaits: {means}")
    if args.out:
        args.out.write_text(json.dumps(result, indent=1))
        args.out.with_suffix(".md").write_text(markdown(result))
    return result


if __name__ == "__main__":
    cli.run(main)
