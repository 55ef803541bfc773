"""Label-bank build time on this machine (CPU): wall clock, frames/s and the QP solve-time distribution.

    python -m benchmarks.labels [--set SET] [--workers N] [--repeats R]

Builds the whole bank R times into a temporary directory (the first run included: a user's
`make labels` pays it too) and prints one line per run and the distribution of per-QP solve times.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

from omnimimic_jax.core import provenance


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="trot_pace_canter_pronk", help="motion set to label")
    parser.add_argument(
        "--workers", type=int, default=min(2, os.cpu_count() or 1), help="label-building processes"
    )
    parser.add_argument("--repeats", type=int, default=3, help="end-to-end runs (fresh interpreter each)")
    args = parser.parse_args(argv)
    commit = provenance.commit()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; commit {commit}")
    walls = []
    for r in range(args.repeats):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            # A fresh interpreter each time: the measured time includes imports, like `make labels`.
            proc = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "experiments.make_labels",
                    "--set",
                    args.set,
                    "--out",
                    out,
                    "--workers",
                    str(args.workers),
                ],
                capture_output=True,
                text=True,
                check=True,
            )
            walls.append(time.perf_counter() - start)
            times = []
            for name in os.listdir(out):
                with np.load(os.path.join(out, name)) as npz:
                    solved = npz["solver_status"][:2] > 0
                    times.append(npz["solve_time_s"][:2][solved])
            times_ms = 1e3 * np.concatenate(times)
            frames = 4 * sum(np.load(os.path.join(out, n))["valid"].shape[1] for n in os.listdir(out))
        print(
            f"run {r}: {walls[-1]:.2f} s end to end (process start to last file), {frames} labelled frames, "
            f"{frames / walls[-1]:.0f} frames/s, {times_ms.size} QPs"
        )
    p = np.percentile(times_ms, [50, 90, 99, 100])
    print(
        f"QP solve time (ProxSuite's own timer), ms: median {p[0]:.3f}, p90 {p[1]:.3f}, p99 {p[2]:.3f}, "
        f"max {p[3]:.3f}, mean {times_ms.mean():.3f}"
    )
    print(
        f"end-to-end wall: best {min(walls):.2f} s, median {np.median(walls):.2f} s ({args.workers} workers)"
    )
    print(proc.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    main()
