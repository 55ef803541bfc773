"""Training-progress schedules of the paper's Table I, as pure functions of the iteration i.

All take and return JAX or NumPy scalars/arrays, so they work inside jitted code.
"""

from __future__ import annotations

import jax.numpy as jnp


def half_cosine_ramp(i, start: float, stop: float):
    """0 before ``start``, 1 after ``stop``, ``(1 - cos(pi s)) / 2`` in between (s the fraction)."""
    s = jnp.clip((i - start) / (stop - start), 0.0, 1.0)
    return 0.5 * (1.0 - jnp.cos(jnp.pi * s))


def half_cosine_decay(i, start: float, stop: float):
    """1 before ``start``, 0 after ``stop``: ``1 - half_cosine_ramp``. alpha(i) uses [0, 2000]."""
    return 1.0 - half_cosine_ramp(i, start, stop)


def exponential_decay(n_steps, base: float = 0.998, per: float = 100.0):
    """``base ** (n_steps / per)`` over accumulated training control steps: d_t = 0.998^(n_t / 100)."""
    return jnp.power(base, n_steps / per)


def linear_progress(i, horizon: float):
    """DOCE progress p = min(i / I_c, 1)."""
    return jnp.clip(i / horizon, 0.0, 1.0)
