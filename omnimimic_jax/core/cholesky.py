"""MJX's small dense Cholesky factorizations on the GPU as fused JAX code instead of cuSOLVER (issue #44).

MJX factors an ``nv x nv`` matrix per env three times a physics step (``jax.scipy.linalg.cho_factor``: the
mass matrix in ``fwd_position``, the Newton solver's Hessian before and inside its loop; the Go2 has
``nv = 18``). On CUDA, JAX lowers each to cuSOLVER's batched ``potrf``, whose time grows with the batch:
on one H100 81 us for 4,096 matrices and 248 us for 16,384, where the same factorization written as
``n`` column updates that XLA fuses takes about 20 us at either size (``benchmarks/small_cholesky.py``).
In training that is 24 ms of a 4,096-env iteration's 193 ms of kernels and 87 ms of a 4-variant sweep's
526 ms (``benchmarks.kernel_time``), the part of the rollout that shared the GPU worst.

:func:`install` makes :func:`fused_cholesky` the CUDA lowering of ``lax.linalg.cholesky_p`` for real
matrices up to :data:`MAX_FUSED_N` and keeps JAX's own lowering for every other call. Only code
generation changes: the primitive, its derivative and batching rules, and the CPU's LAPACK lowering are
JAX's, and the factor equals cuSOLVER's to float32 rounding (``tests/test_cholesky.py``).
``OMNIMIMIC_LIBRARY_CHOLESKY=1`` in the environment leaves JAX's lowering in place (to compare, or should
a JAX release move the rule table this reads; ``install`` then says so by name). A run records which
lowering it trained with (:func:`lowering`, in ``sessions.jsonl``; "library" on the CPU).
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
LIBRARY_ENV = "OMNIMIMIC_LIBRARY_CHOLESKY"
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
            "cholesky_p in jax._src.interpreters.mlir._platform_specific_lowerings; set "
            f"{LIBRARY_ENV}=1 to train with JAX's own Cholesky"
        )
    return table


def install(platform: str = PLATFORM) -> str:
    """Make :func:`fused_cholesky` the ``platform`` lowering of ``cholesky_p`` for real matrices up to
    :data:`MAX_FUSED_N` (idempotent). Call it before the first trace of a program that should use it:
    JAX caches a program's lowering, so one lowered before keeps the library call. Returns
    :func:`lowering` for ``platform``: "fused", or "library" where ``$OMNIMIMIC_LIBRARY_CHOLESKY`` is
    set (nothing is changed then)."""
    if os.environ.get(LIBRARY_ENV, "") not in ("", "0"):
        return lowering(platform)
    if platform not in _installed:
        entry = _table(platform)[_lax_linalg.cholesky_p]
        mlir.register_lowering(
            _lax_linalg.cholesky_p, _dispatching_rule(entry.rule), platform=platform, inline=entry.inline
        )
        _installed[platform] = entry
    return lowering(platform)


def uninstall(platform: str = PLATFORM) -> None:
    """Put JAX's own ``platform`` lowering back (programs lowered before keep the fused rule)."""
    entry = _installed.pop(platform, None)
    if entry is not None:
        _table(platform)[_lax_linalg.cholesky_p] = entry


def lowering(platform: str | None = None) -> str:
    """ "fused" while :func:`install`'s rule is the ``platform`` lowering (default: the platform of JAX's
    default backend, so a CPU process says "library"), else "library"."""
    if platform is None:
        backend = jax.default_backend()
        platform = PLATFORM if backend == "gpu" else backend
    return "fused" if platform in _installed else "library"
