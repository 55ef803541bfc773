"""Sim-to-sim report: the command-grid RMSE of an exported policy in MJX and in native MuJoCo, per gait.

    python -m experiments.sim2sim POLICY_DIR [--subset 2,4,6] [--steps 1602] [--out FILE.json]
                                             [--native-solver 100,50]

Commands: the Grid-9^3 values (nine per axis, vx, vy in [-2, 2] m/s, wz in [-1.5, 1.5] rad/s) at the
indices ``--subset`` of each axis (default 2,4,6: vx, vy in {-1, 0, 1} m/s, wz in {-0.75, 0, 0.75} rad/s,
27 commands per gait; ``--subset 0,1,2,3,4,5,6,7,8`` is the whole grid). Each command: one rollout from
standing, the first 50 steps not scored, the terminal velocity held after a fall; the score is the
three-component RMSE. MJX runs our evaluation environment (its 2-iteration solver), native MuJoCo the
same MJCF with a converged solver (:mod:`omnimimic_jax.policy.native`); ``--native-solver 2,4`` gives native
MuJoCo MJX's iterations and line-search iterations instead, which separates what the converged contact
solver changes from the rest (float64, MuJoCo C's own collision and constraint code). Each engine's report
names the commands that fell and the step they fell at. The experiment config is read from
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
from omnimimic_jax.policy.native import CONVERGED_ITERATIONS, CONVERGED_LS_ITERATIONS, NativeSim


def subset_commands(indices: list[int]) -> np.ndarray:
    axes = [np.linspace(-c, c, 9)[indices] for c in grid.C_MAX]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T


def native_velocities(
    policy: NumpyPolicy,
    gait: str,
    commands: np.ndarray,
    steps: int,
    iterations: int = CONVERGED_ITERATIONS,
    ls_iterations: int = CONVERGED_LS_ITERATIONS,
):
    """Base velocities [steps, commands, 3] and end steps [commands] of one rollout per command from
    standing in native MuJoCo with the given solver iterations."""
    sim = NativeSim(policy, iterations=iterations, ls_iterations=ls_iterations)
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
    """Three-component and per-axis RMSE of the rollouts, their falls, and each fall's command and step."""
    sq = grid.squared_errors(velocity, commands, end)
    fell = np.flatnonzero(end < velocity.shape[0])
    return {
        "rmse": grid.three_component_rmse(sq),
        "rmse_per_axis": np.sqrt(sq.mean(axis=(0, 1))).round(4).tolist(),
        "falls": len(fell),
        "fallen": [{"command": np.asarray(commands[b]).tolist(), "step": int(end[b])} for b in fell],
    }


def solver_setting(text: str) -> tuple[int, int]:
    """``ITERATIONS,LS_ITERATIONS`` (positive integers) of ``--native-solver``."""
    try:
        iterations, ls_iterations = (int(x) for x in text.split(","))
    except ValueError:
        iterations = ls_iterations = 0
    if iterations < 1 or ls_iterations < 1:
        raise argparse.ArgumentTypeError(
            f"--native-solver {text!r}: expected ITERATIONS,LS_ITERATIONS, two positive integers (e.g. 2,4)"
        )
    return iterations, ls_iterations


def native_solver_text(result: dict) -> str:
    """The native solver's setting as the report's header states it (reports before the option: converged)."""
    converged_setting = {"iterations": CONVERGED_ITERATIONS, "ls_iterations": CONVERGED_LS_ITERATIONS}
    solver = result.get("native_solver", converged_setting)
    converged = solver == converged_setting
    setting = f"{solver['iterations']} iterations, {solver['ls_iterations']} line-search iterations"
    return setting + (" (converged)" if converged else "")


def markdown(result: dict) -> str:
    """The report as a markdown table: per gait, three-component RMSE and per-axis RMSE, both engines."""
    lines = [
        f"Sim-to-sim, {result['policy']} (iteration {result['policy_iteration']}, "
        f"commit {result['policy_commit']}): {len(result['commands'])} commands of Grid-9^3 per gait, "
        f"{result['steps']} control steps each from standing, first {grid.DISCARD_STEPS} not scored; "
        f"native solver {native_solver_text(result)}.",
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
    parser.add_argument(
        "--native-solver",
        type=solver_setting,
        default=(CONVERGED_ITERATIONS, CONVERGED_LS_ITERATIONS),
        metavar="ITERATIONS,LS_ITERATIONS",
        help=f"native MuJoCo's solver iterations (default {CONVERGED_ITERATIONS},{CONVERGED_LS_ITERATIONS}: "
        "converged; MJX's are 2,4)",
    )
    args = parser.parse_args(argv)
    iterations, ls_iterations = args.native_solver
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
        "native_solver": {"iterations": iterations, "ls_iterations": ls_iterations},
        "gaits": {},
    }
    print(f"{len(commands)} commands x {args.steps} steps per gait (subset {args.subset} of Grid-9^3)")
    for gait in args.gaits or policy.gaits:
        t0 = time.perf_counter()
        gait_index = env.config.gaits.index(gait)
        mjx_score = score(*grid_velocities(env, actor, gait_index, commands, args.steps), commands)
        t1 = time.perf_counter()
        native = native_velocities(policy, gait, commands, args.steps, iterations, ls_iterations)
        native_score = score(*native, commands)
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
