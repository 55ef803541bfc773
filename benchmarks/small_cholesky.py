"""The batched Cholesky factorizations MJX runs every physics step, timed alone (issue #44).

    python -m benchmarks.small_cholesky [--n 18] [--batch 4096 16384] [--repeats 200] [--out FILE]

MJX factors an ``nv x nv`` matrix per env three times a physics step with ``jax.scipy.linalg.cho_factor``
(the mass matrix in ``fwd_position``, the Newton solver's Hessian before and inside its loop); the Go2 has
``nv = 18``. On the GPU that is cuSOLVER's batched ``potrf``, which ``benchmarks.kernel_time`` found to be
the rollout's largest kernels and one that does not share the device across a sweep's variants (on one
H100 at 0a9c16e: 24.3 ms an iteration for one 4,096-env run, 86.9 ms, 3.57 x, for K = 4, where the
rest of the rollout costs 2.37 x). This times that factorization on ``[batch, n, n]`` SPD matrices, as
one run (4,096 envs) and four variants (16,384) present it, against the same factorization written as
``n`` column updates that XLA fuses (``omnimimic_jax.core.cholesky.fused_cholesky``, which training
installs as the CUDA lowering; this program installs nothing, so "library" is JAX's own lowering). Each
timing is ``--repeats`` factorizations in one jitted ``fori_loop`` (no host dispatch inside the window),
after a compile-and-run warm-up; the error is ``max |L L^T - A| / max |A|`` of the last factorization,
its product at full float32 precision (a GPU's default is TF32, whose rounding would hide the factor's).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks import program_header
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.core.cholesky import fused_cholesky


def spd_batch(batch: int, n: int, seed: int = 0) -> jax.Array:
    """``[batch, n, n]`` float32 SPD matrices, ``B B^T / n + I`` with standard-normal ``B``: condition
    numbers of tens, like a mass matrix plus the solver's regularized constraint Hessian."""
    b = np.random.default_rng(seed).standard_normal((batch, n, n)).astype(np.float32)
    return jnp.asarray(b @ np.swapaxes(b, -1, -2) / n + np.eye(n, dtype=np.float32))


def library_cholesky(a: jax.Array) -> jax.Array:
    """What MJX calls: ``jax.scipy.linalg.cho_factor(a)`` (lower=False), read as ``L = U^T`` with the
    unused triangle zeroed."""
    u, _ = jax.scipy.linalg.cho_factor(a)
    return jnp.tril(jnp.swapaxes(u, -1, -2))


def time_factorization(factor, a: jax.Array, repeats: int) -> tuple[float, float]:
    """Seconds per factorization of the whole batch, and the relative error of the last one. Every
    repeat factors a slightly shifted matrix (``a + 1e-6 i I``), so XLA cannot hoist it out of the loop."""
    eye = jnp.eye(a.shape[-1], dtype=a.dtype)

    @jax.jit
    def run(a):
        def body(i, acc):
            return acc + jnp.sum(factor(a + (1e-6 * i) * eye))  # all of L: nothing for XLA to drop

        total = jax.lax.fori_loop(0, repeats, body, jnp.zeros((), a.dtype))
        return total, factor(a)

    jax.block_until_ready(run(a))
    start = time.perf_counter()
    _, lower = jax.block_until_ready(run(a))
    seconds = (time.perf_counter() - start) / repeats
    product = jnp.matmul(lower, jnp.swapaxes(lower, -1, -2), precision=jax.lax.Precision.HIGHEST)
    error = jnp.max(jnp.abs(product - a)) / jnp.max(jnp.abs(a))
    return seconds, float(error)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--n", type=int, default=18, help="matrix size (the Go2's nv is 18)")
    parser.add_argument("--batch", type=int, nargs="+", default=[4096, 16384], help="matrices per call")
    parser.add_argument("--repeats", type=int, default=200, help="factorizations per timed window")
    parser.add_argument("--out", type=Path, help="write the rows as JSON here")
    args = parser.parse_args(argv)
    header = program_header("small_cholesky", [])
    print(f"{header['device']}, jax {header['jax']}, commit {header['commit']}, n = {args.n}")
    rows = []
    for batch in args.batch:
        a = spd_batch(batch, args.n)
        row = {"n": args.n, "batch": batch}
        for name, factor in (("library", library_cholesky), ("fused", fused_cholesky)):
            seconds, error = time_factorization(factor, a, args.repeats)
            row[f"{name}_us"] = seconds * 1e6
            row[f"{name}_error"] = error
        row["library_over_fused"] = row["library_us"] / row["fused_us"]
        rows.append(row)
        print(
            f"  batch {batch:6d}: library {row['library_us']:9.1f} us (error {row['library_error']:.1e}) | "
            f"fused {row['fused_us']:9.1f} us (error {row['fused_error']:.1e}) | "
            f"{row['library_over_fused']:.2f} x"
        )
    if args.out:
        result = {**header, "repeats": args.repeats, "rows": rows}
        write_atomic(args.out, lambda fh: fh.write(json.dumps(result, indent=1).encode()))


if __name__ == "__main__":
    main()
