"""Running mean / variance normalization of observations (pure, mergeable batch statistics)."""

from __future__ import annotations

import jax.numpy as jnp
from flax import struct

CLIP = 5.0  # normalized observations are clipped to +-5
EPS = 1e-8


@struct.dataclass
class RunningStats:
    mean: jnp.ndarray
    var: jnp.ndarray
    count: jnp.ndarray


def init_stats(size: int) -> RunningStats:
    return RunningStats(mean=jnp.zeros(size), var=jnp.ones(size), count=jnp.asarray(1e-4, jnp.float32))


def update_stats(stats: RunningStats, batch: jnp.ndarray) -> RunningStats:
    """Merge the moments of ``batch`` [..., size] into ``stats`` (Chan et al.'s parallel update)."""
    x = batch.reshape(-1, batch.shape[-1])
    n = x.shape[0]
    b_mean = x.mean(axis=0)
    b_var = x.var(axis=0)
    total = stats.count + n
    delta = b_mean - stats.mean
    mean = stats.mean + delta * n / total
    m2 = stats.var * stats.count + b_var * n + delta**2 * stats.count * n / total
    return RunningStats(mean=mean, var=m2 / total, count=total)


def normalize(stats: RunningStats, x: jnp.ndarray) -> jnp.ndarray:
    return jnp.clip((x - stats.mean) / jnp.sqrt(stats.var + EPS), -CLIP, CLIP)
