"""Data-parallel scaling of training over the local GPUs: end-to-end env steps per second at a fixed
per-device batch, and a learning check of N devices with N times the envs against one device.

    python -m benchmarks.scaling [--devices 1 2 4 8] [--envs-per-device 4096] [--iterations 100]
                                 [--experiment NAME] [--bank DIR] [--set key=value ...] [--seed S]
                                 [--out scaling.json] [--plot scaling.png] [--resume]

For each device count n (those above the local count are skipped, and said so) the experiment's
trainer is built over the first n local devices with ``n x --envs-per-device`` envs (the envs are
sharded over the devices, gradients and normalizer statistics averaged across them: see
:mod:`omnimimic_jax.learn.trainer`), and trained ``--iterations`` iterations from the same seed. The first
iteration carries the compile; throughput is the median of the others (env steps of one iteration over
its wall time, the metrics of each iteration fetched as the training CLI does). Every size records:

- env steps/s end to end, per device, and the scaling efficiency (per-device throughput over the
  one-device throughput of the same run),
- the wall-clock of the experiment's budget in iterations (``cfg.iterations``; each iteration then sees
  n times the samples) and of its budget in env steps (``cfg.iterations x cfg.num_envs x unroll``),
- the per-iteration style and task rewards, and whether n devices learn at least as well per iteration
  as one: the mean of each group's reward over the last quarter of the iterations is no more than
  ``--tolerance`` times the one-device curve's range (its progress over the run) below the one-device
  mean.

``--out`` is rewritten after every size, so a cut-off run keeps what it measured; ``--resume`` keeps the
sizes already in ``--out`` (same experiment, batch, iterations and overrides) and measures the rest.
``--plot`` draws both rewards against the iteration, one line per device count, in one PNG. NVLink
multicast stays off (``NCCL_NVLS_ENABLE=0`` unless already set): on shared hosts it can take the GPUs
out of service. On a CPU, ``XLA_FLAGS=--xla_force_host_platform_device_count=N`` gives N devices to try
the code path (its timings mean nothing).
"""

from __future__ import annotations

import os

os.environ.setdefault("NCCL_NVLS_ENABLE", "0")

import argparse
import json
import statistics
import time
from pathlib import Path

import jax
import numpy as np

from benchmarks.train_throughput import timing_row
from experiments import cli, configs
from omnimimic_jax.core import provenance
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.experiment.run import build_env
from omnimimic_jax.learn.trainer import Trainer

GROUPS = ("style_reward", "task_reward")


def final_window_mean(values, fraction: float = 0.25) -> float:
    """Mean of the last ``fraction`` of ``values`` (at least one value)."""
    values = list(values)
    count = max(1, round(len(values) * fraction))
    return float(np.mean(values[-count:]))


def learning_verdict(curves: dict, base: dict, tolerance: float) -> dict:
    """Per reward group: final-window means of ``curves`` and of the one-device ``base``, their difference
    over the one-device curve's range ``max - min`` (its learning progress; ``|mean|`` where the range is
    zero), so a reward that crosses zero is not judged by a ratio to a near-zero mean, and whether that
    relative difference is at least ``-tolerance``."""
    out = {"at_least_as_well": True}
    for group in GROUPS:
        mean, ref = final_window_mean(curves[group]), final_window_mean(base[group])
        scale = float(np.max(base[group]) - np.min(base[group])) or abs(ref)
        relative = (mean - ref) / max(scale, 1e-12)
        ok = relative >= -tolerance
        out[group] = {"final_mean": mean, "one_device_final_mean": ref, "relative": relative, "ok": ok}
        out["at_least_as_well"] = out["at_least_as_well"] and ok
    return out


def add_efficiency(rows: list[dict]) -> list[dict]:
    """Per-device throughput of each row over the one-device row's (``None`` without one)."""
    one = next((r for r in rows if r["devices"] == 1), None)
    for r in rows:
        r["efficiency"] = None if one is None else r["per_device_steps_per_s"] / one["per_device_steps_per_s"]
    return rows


def run_size(cfg, env, num_devices: int, envs_per_device: int, iterations: int, seed: int) -> dict:
    """Train ``iterations`` iterations on the first ``num_devices`` local devices with
    ``num_devices x envs_per_device`` envs; throughput and per-iteration rewards."""
    num_envs = num_devices * envs_per_device
    trainer = Trainer(env, cfg.learner, num_envs, devices=jax.local_devices()[:num_devices])
    state = trainer.init(jax.random.PRNGKey(seed))
    seconds, curves = [], {g: [] for g in GROUPS}
    for _ in range(iterations):
        t0 = time.perf_counter()
        state, metrics = trainer.train_iteration(state)
        fetched = jax.device_get(metrics)
        seconds.append(time.perf_counter() - t0)
        for g in GROUPS:
            curves[g].append(float(getattr(fetched, g)))
        if not all(np.isfinite(curves[g][-1]) for g in GROUPS):
            raise SystemExit(f"{num_devices} devices: iteration {len(seconds)} gave a non-finite reward")
    steady = seconds[1:] or seconds
    iteration_s = statistics.median(steady)
    steps = num_envs * cfg.learner.ppo.steps_per_env
    # The experiment's own budget in env steps (2400 x 4096 x 24 for the full method), at this throughput.
    sample_budget = cfg.iterations * cfg.num_envs * cfg.learner.ppo.steps_per_env
    row = timing_row(
        num_envs, steps, iteration_s, seconds[0] - iteration_s, cfg.iterations, devices=num_devices
    )
    return {
        **row,
        "per_device_steps_per_s": row["env_steps_per_s"] / num_devices,
        "sample_budget_steps": sample_budget,
        "sample_budget_min": sample_budget / row["env_steps_per_s"] / 60.0,
        "curves": curves,
    }


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, group in zip(axes, GROUPS, strict=True):
        for row in result["rows"]:
            ax.plot(
                np.arange(1, len(row["curves"][group]) + 1),
                row["curves"][group],
                label=(f"{row['devices']} x {result['envs_per_device']} envs"),
            )
        ax.set_xlabel("iteration")
        ax.set_ylabel(f"mean {group.replace('_', ' ')} per step")
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.suptitle(f"{result['experiment']} on {result['device_kind']}, commit {result['commit']}", fontsize=9)
    fig.tight_layout()
    write_atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=110))
    plt.close(fig)


def write_json(result: dict, path: Path) -> None:
    write_atomic(path, lambda fh: fh.write(json.dumps(result, indent=1).encode()))


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--devices", type=int, nargs="+", default=[1, 2, 4, 8], help="device counts to measure"
    )
    parser.add_argument("--envs-per-device", type=int, default=4096, help="envs on each device")
    parser.add_argument("--iterations", type=int, default=100, help="training iterations per device count")
    parser.add_argument(
        "--experiment",
        default="trot_pace_canter_pronk",
        choices=sorted(configs.EXPERIMENTS),
        help="named experiment to train",
    )
    cli.add_config_options(parser, "the timed runs")
    parser.add_argument("--seed", type=int, default=0, help="training seed")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=0.05,
        help="allowed learning-curve shortfall of N devices against one",
    )
    parser.add_argument("--out", type=Path, default=None, help="write the measurements as JSON here")
    parser.add_argument("--plot", type=Path, default=None, help="write the learning curves as a PNG here")
    parser.add_argument("--resume", action="store_true", help="keep the device counts already in --out")
    args = parser.parse_args(argv)
    if args.iterations < 2:
        parser.error("--iterations: at least 2 (the first carries the compile)")
    if 1 not in args.devices:
        parser.error("--devices: include 1, the baseline of the efficiency and of the learning check")
    if args.resume and args.out is None:
        parser.error("--resume needs --out")

    cfg = configs.requested(args.experiment, args.set, bank_dir=args.bank)
    local = jax.local_devices()
    result = {
        "device_kind": local[0].device_kind,
        "local_devices": len(local),
        "commit": provenance.commit(),
        "jax": jax.__version__,
        "experiment": args.experiment,
        "overrides": args.set,
        "envs_per_device": args.envs_per_device,
        "iterations": args.iterations,
        "seed": args.seed,
        "tolerance": args.tolerance,
        "rows": [],
    }
    same_run = ("experiment", "overrides", "envs_per_device", "iterations", "seed")
    if args.resume and args.out.is_file():
        previous = json.loads(args.out.read_text())
        if all(previous.get(k) == result[k] for k in same_run):
            result["rows"] = previous["rows"]
        else:
            print(f"{args.out}: measured with other settings; measuring every size again", flush=True)
    print(
        f"{result['device_kind']} x {len(local)}, jax {jax.__version__}, commit {result['commit']}, "
        f"{args.experiment}, {args.envs_per_device} envs per device, {args.iterations} iterations",
        flush=True,
    )
    env = build_env(cfg)
    for n in sorted(set(args.devices)):
        if any(r["devices"] == n for r in result["rows"]):
            print(f"{n} devices: kept from {args.out}", flush=True)
            continue
        if n > len(local):
            print(f"{n} devices: skipped, this host has {len(local)}", flush=True)
            continue
        row = run_size(cfg, env, n, args.envs_per_device, args.iterations, args.seed)
        result["rows"] = sorted([*result["rows"], row], key=lambda r: r["devices"])
        add_efficiency(result["rows"])
        print(
            f"{n} devices, {row['envs']} envs: {row['env_steps_per_s']:,.0f} env steps/s "
            f"({row['per_device_steps_per_s']:,.0f} per device), iteration {row['iteration_s']:.3f} s, "
            f"{row['budget_iterations']} iterations {row['budget_min']:.1f} min, "
            f"its env steps {row['sample_budget_min']:.1f} min, compile {row['compile_s']:.0f} s",
            flush=True,
        )
        if args.out:
            write_json(result, args.out)
    base = next(r for r in result["rows"] if r["devices"] == 1)
    for row in result["rows"]:
        row["learning"] = learning_verdict(row["curves"], base["curves"], args.tolerance)
        eff = "-" if row["efficiency"] is None else f"{100 * row['efficiency']:.1f} %"
        lv = row["learning"]
        print(
            f"{row['devices']} devices: efficiency {eff}; final-quarter style "
            f"{lv['style_reward']['relative']:+.1%}, task {lv['task_reward']['relative']:+.1%} vs one device"
            f" ({'at least as well' if lv['at_least_as_well'] else 'WORSE'})",
            flush=True,
        )
    if args.out:
        write_json(result, args.out)
    if args.plot:
        plot(result, args.plot)
    return result


if __name__ == "__main__":
    main()
