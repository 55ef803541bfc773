"""Build the physical label bank (DMA) on the CPU: ``motion_bank/labels/<gait>.npz``.

    python -m experiments.make_labels [--set SET] [--variant R1|R2|R3] [--seeds inverse_dynamics|tracked]
                                      [--seed-dir DIR] [--motion-dir DIR] [--out DIR] [--workers N]

Per gait: forward seeds (Eq. 1 inverse dynamics on the clip, or tracked-policy rollouts read from
``--seed-dir/<gait>.npz`` with arrays qacc [N,18], force [N,4,3], tau [N,12], tracking_rmse [N]),
dynamics completion of the reversed clip, reflection, validity checks, confidence and events. Each
bank is written atomically; a summary table ends the run. A failed solve aborts with its clip,
condition and frame.
"""

from __future__ import annotations

import argparse
import concurrent.futures as futures
import multiprocessing
import os
import time
from pathlib import Path

import numpy as np

from experiments import cli
from omnimimic_jax.core.dynamics import Go2Dynamics
from omnimimic_jax.labels import bank as label_bank
from omnimimic_jax.labels import io as label_io
from omnimimic_jax.motion import load_set

_WORKER_DYNAMICS: Go2Dynamics | None = None


def read_tracked_seeds(path: Path, num_frames: int) -> label_bank.ForwardSeeds:
    """Forward seeds recorded from tracking-policy rollouts (see the module docstring for the keys)."""
    if not path.is_file():
        raise FileNotFoundError(f"{path}: tracked seeds not found (expected one .npz per gait)")
    with np.load(path, allow_pickle=False) as npz:
        for key in ("qacc", "force", "tau", "tracking_rmse"):
            if key not in npz.files:
                raise ValueError(f"{path}: field '{key}' is missing")
        seeds = label_bank.ForwardSeeds(
            qacc=npz["qacc"].astype(np.float64),
            force=npz["force"].astype(np.float64),
            tau=npz["tau"].astype(np.float64),
            tracking_rmse=npz["tracking_rmse"].astype(np.float64),
            source="tracked",
            solve_time_s=np.zeros(num_frames),
            iterations=np.zeros(num_frames, dtype=np.int32),
        )
    seeds.check(num_frames, str(path))
    return seeds


def _init_worker() -> None:
    global _WORKER_DYNAMICS
    _WORKER_DYNAMICS = Go2Dynamics()


def _build(job):
    gait, clip, seeds, variant = job
    dyn = _WORKER_DYNAMICS or Go2Dynamics()
    return gait, label_bank.build_gait_bank(dyn, clip, seeds, variant, name=f"{gait}")


def summarize(results: dict[str, dict], seconds: float) -> str:
    head = (
        f"{'gait':7s} {'frames':>7s} {'valid':>6s} {'conf':>5s} {'resid max':>10s} "
        f"{'viol max':>9s} {'QP ms p50/p95/max':>18s} {'build s':>8s}"
    )
    lines = [head]
    all_times, total_frames = [], 0
    for gait, arrays in results.items():
        valid = arrays["valid"]
        # QPs are solved for the forward and reversed conditions; the reflected ones are mapped.
        solved = arrays["solver_status"][:2] > 0
        times_ms = 1e3 * arrays["solve_time_s"][:2][solved]
        all_times.append(times_ms)
        total_frames += valid.size
        resid = arrays["dynamics_residual"][valid].max(initial=0.0)
        viol = arrays["constraint_violation"][valid].max(initial=0.0)
        pct = np.percentile(times_ms, [50, 95, 100]) if times_ms.size else np.zeros(3)
        lines.append(
            f"{gait:7s} {valid.size:7d} {valid.mean():6.3f} {arrays['confidence'].mean():5.2f} "
            f"{resid:10.2e} {viol:9.2e} {pct[0]:6.3f}/{pct[1]:5.3f}/{pct[2]:5.2f} "
            f"{float(arrays['build_time_s']):8.2f}"
        )
    times = np.concatenate(all_times) if all_times else np.zeros(0)
    lines.append(
        f"total: {total_frames} labelled frames ({len(results)} gaits x 4 conditions), "
        f"{times.size} QPs, {seconds:.2f} s wall, {total_frames / seconds:.0f} frames/s"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict[str, dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--set", default="trot_pace_canter_pronk", help="motion set of motion_bank/manifest.toml"
    )
    parser.add_argument(
        "--variant",
        default=label_io.COMPLETED_VARIANT,
        choices=label_io.VARIANTS,
        help="label variant: R1 masks backward labels, R2 naive reversal, R3 completed (DMA)",
    )
    parser.add_argument(
        "--seeds",
        default="inverse_dynamics",
        choices=label_bank.SEED_SOURCES,
        help="forward seeds: inverse dynamics on the clip, or tracked-policy rollouts",
    )
    parser.add_argument("--seed-dir", default=None, help="tracked seeds: <seed-dir>/<gait>.npz")
    parser.add_argument(
        "--motion-dir",
        default=None,
        help="directory of the APEX clips, and only it (default: the usual search path)",
    )
    parser.add_argument(
        "--out", default=str(label_io.DEFAULT_DIR), help="bank directory to write <gait>.npz into"
    )
    parser.add_argument(
        "--workers", type=int, default=min(2, os.cpu_count() or 1), help="label-building processes"
    )
    args = parser.parse_args(argv)
    if args.seeds == "tracked" and args.seed_dir is None:
        parser.error("--seeds tracked needs --seed-dir")

    start = time.perf_counter()
    dyn = Go2Dynamics()
    loaded = load_set(args.set, args.motion_dir, dyn)
    print(
        f"label bank: set {args.set} ({len(loaded.clips)} gaits) from {loaded.motion_dir}, "
        f"variant {args.variant}, seeds {args.seeds}, {args.workers} worker(s)",
        flush=True,
    )
    jobs = []
    for gait, clip in loaded.clips.items():
        seeds = None
        if args.seeds == "tracked":
            seeds = read_tracked_seeds(Path(args.seed_dir) / f"{gait}.npz", clip.num_frames)
        jobs.append((gait, clip, seeds, args.variant))

    results: dict[str, dict] = {}

    def finish(gait: str, arrays: dict) -> None:
        meta = label_io.bank_metadata(
            gait,
            args.set,
            loaded.motion_set.fingerprint(),
            dyn.model_hash(),
            loaded.motion_set.fps,
            args.variant,
            args.seeds,
        )
        path = label_io.write_bank(label_io.bank_path(args.out, gait), arrays, meta)
        results[gait] = arrays
        print(
            f"[{len(results)}/{len(jobs)}] {gait}: {arrays['valid'].size} frames, "
            f"{float(arrays['build_time_s']):.2f} s -> {path}",
            flush=True,
        )

    if args.workers > 1:
        ctx = multiprocessing.get_context("forkserver")
        with futures.ProcessPoolExecutor(args.workers, mp_context=ctx, initializer=_init_worker) as pool:
            for gait, arrays in pool.map(_build, jobs):
                finish(gait, arrays)
    else:
        for job in jobs:
            finish(*_build(job))
    seconds = time.perf_counter() - start
    print(summarize({g: results[g] for g in loaded.clips}, seconds))
    return results


if __name__ == "__main__":
    cli.run(main)
