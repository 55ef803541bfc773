"""MJX's small dense Cholesky factorizations on the GPU as fused JAX code instead of cuSOLVER (issue #44).

MJX factors an ``nv x nv`` matrix per env three times a physics step (``jax.scipy.linalg.cho_factor``: the
mass matrix in ``fwd_position``, the Newton solver's Hessian before and inside its loop; the Go2 has
``nv = 18``). On CUDA, JAX lowers each to cuSOLVER's batched ``potrf``: ``benchmarks.kernel_time`` found
these the rollout's largest kernels and the part that shared the GPU worst across a sweep's variants (one
H100, 0a9c16e: 24.3 ms of a 4,096-env iteration's 193 ms of kernels, 86.9 ms, 3.57 x, of a 4-variant
sweep's 526 ms, where the rest of the rollout cost 2.37 x).

:func:`install` makes :func:`fused_cholesky` (``n`` column updates that XLA fuses) the CUDA lowering of
``lax.linalg.cholesky_p`` for real matrices up to :data:`MAX_FUSED_N` and keeps JAX's own lowering for
every other call. Only code generation changes: the primitive, its derivative and batching rules, and the
CPU's LAPACK lowering stay JAX's, and the factor equals the library's to float32 rounding
(``tests/test_cholesky.py``; ``benchmarks.solver_fidelity --cholesky fused library``). It is opt-in:
``Go2Env`` installs it only where ``$OMNIMIMIC_FUSED_CHOLESKY=1`` (:func:`install_if_requested`), until
``benchmarks.small_cholesky`` and ``train_throughput --sweep 4`` under both lowerings say it pays (one
H100, 2080bb7: one 4,096-env run 0.213 s an iteration fused against 0.215 s library, the K = 4 row
not yet measured). A run records which lowering it trained with (:func:`lowering`, in
``sessions.jsonl``; "library" on the CPU).
"""

from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import numpy as np
from jax._src.interpreters import mlir as _mlir_internal  # the rule table: JAX keeps no public getter
from jax._src.lax import linalg as _lax_linalg
from jax.interpreters import mlir

MAX_FUSED_N = 32
"""Largest ``n`` lowered as fused code: the unrolled graph grows as ``n^2`` operations, and past a few
dozen a library factorization is the better kernel."""
REQUEST_ENV = "OMNIMIMIC_FUSED_CHOLESKY"
PLATFORM = "cuda"
_installed: dict[str, object] = {}  # platform -> JAX's own rule entry, while the fused rule is installed


def fused_cholesky(a: jax.Array) -> jax.Array:
    """Lower Cholesky factor ``L`` (``L L^T = a``) of ``[..., n, n]`` real SPD ``a`` from its lower
    triangle, one column at a time: ``L[:, j] = (a[:, j] - sum_{k<j} L[:, k] L[j, k]) / L[j, j]``,
    zero above the diagonal. A matrix that is not positive definite (some pivot <= 0 or NaN) comes
    back all NaN, as ``lax.linalg.cholesky`` returns it."""
    n = a.shape[-1]
    rows = jnp.arange(n)
    columns: list[jax.Array] = []
    pivots: list[jax.Array] = []
    for j in range(n):
        v = a[..., :, j]
        for c in columns:
            v = v - c * c[..., j : j + 1]
        v = jnp.where(rows >= j, v, 0.0)
        pivot = v[..., j : j + 1]
        pivots.append(pivot)
        columns.append(v * jax.lax.rsqrt(pivot))
    lower = jnp.stack(columns, axis=-1)
    ok = jnp.all(jnp.concatenate(pivots, axis=-1) > 0, axis=-1)
    return jnp.where(ok[..., None, None], lower, jnp.nan)


def _dispatching_rule(library_rule):
    fused = mlir.lower_fun(fused_cholesky, multiple_results=False)

    def rule(ctx, operand, **params):
        (aval,) = ctx.avals_in
        if aval.shape[-1] <= MAX_FUSED_N and np.issubdtype(aval.dtype, np.floating):
            return fused(ctx, operand)
        return library_rule(ctx, operand, **params)

    return rule


def _table(platform: str) -> dict:
    table = getattr(_mlir_internal, "_platform_specific_lowerings", {}).get(platform)
    if table is None or _lax_linalg.cholesky_p not in table:
        raise RuntimeError(
            f"omnimimic_jax.core.cholesky: JAX {jax.__version__} keeps no {platform} lowering of "
            "cholesky_p in jax._src.interpreters.mlir._platform_specific_lowerings; unset "
            f"{REQUEST_ENV} to train with JAX's own Cholesky"
        )
    return table


def install(platform: str = PLATFORM) -> str:
    """Make :func:`fused_cholesky` the ``platform`` lowering of ``cholesky_p`` for real matrices up to
    :data:`MAX_FUSED_N` (idempotent) and return :func:`lowering` for it ("fused"). Call it before the
    first trace of a program that should use it: JAX caches a program's lowering, so one lowered before
    keeps the library call."""
    if platform not in _installed:
        entry = _table(platform)[_lax_linalg.cholesky_p]
        mlir.register_lowering(
            _lax_linalg.cholesky_p, _dispatching_rule(entry.rule), platform=platform, inline=entry.inline
        )
        _installed[platform] = entry
    return lowering(platform)


def install_if_requested(platform: str = PLATFORM) -> str:
    """:func:`install` where ``$OMNIMIMIC_FUSED_CHOLESKY`` is set (not "0"); :func:`lowering` either way."""
    if os.environ.get(REQUEST_ENV, "") not in ("", "0"):
        return install(platform)
    return lowering(platform)


def uninstall(platform: str = PLATFORM) -> None:
    """Put JAX's own ``platform`` lowering back (programs lowered before keep the fused rule)."""
    entry = _installed.pop(platform, None)
    if entry is not None:
        _table(platform)[_lax_linalg.cholesky_p] = entry


def current_platform() -> str:
    """The lowering platform of JAX's default backend: "cuda" for a GPU, else the backend's name."""
    backend = jax.default_backend()
    return PLATFORM if backend == "gpu" else backend


def lowering(platform: str | None = None) -> str:
    """ "fused" while :func:`install`'s rule is the ``platform`` lowering (default:
    :func:`current_platform`, so a CPU process says "library"), else "library"."""
    return "fused" if (platform or current_platform()) in _installed else "library"
