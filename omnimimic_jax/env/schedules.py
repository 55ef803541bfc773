"""Training-progress schedules of the paper's Table I, as pure functions of the iteration i.

All take and return JAX or NumPy scalars/arrays, so they work inside jitted code.
"""

from __future__ import annotations

import jax.numpy as jnp
from flax import struct


def half_cosine_ramp(i, start: float, stop: float):
    """0 before ``start``, 1 after ``stop``, ``(1 - cos(pi s)) / 2`` in between (s the fraction)."""
    s = jnp.clip((i - start) / (stop - start), 0.0, 1.0)
    return 0.5 * (1.0 - jnp.cos(jnp.pi * s))


def half_cosine_decay(i, start: float, stop: float):
    """1 before ``start``, 0 after ``stop``: ``1 - half_cosine_ramp``. alpha(i) uses [0, 2000]."""
    return 1.0 - half_cosine_ramp(i, start, stop)


def exponential_decay(n_steps, base: float = 0.998, per: float = 100.0, floor: float = 0.0):
    """``floor + (1 - floor) base ** (n_steps / per)`` over accumulated training control steps: the
    paper's d_t = 0.998^(n_t / 100) with ``floor`` 0; it falls from 1 toward ``floor``, never below."""
    return floor + (1.0 - floor) * jnp.power(base, n_steps / per)


def linear_progress(i, horizon: float):
    """DOCE progress p = min(i / I_c, 1)."""
    return jnp.clip(i / horizon, 0.0, 1.0)


@struct.dataclass
class Schedules:
    """Every training schedule of Table I at one point of training (the env applies them, the trainer
    logs them: one computation for both)."""

    curriculum_p: jnp.ndarray  # DOCE's p = min(i / I_c, 1)
    expansion_p: jnp.ndarray  # [G, 2] the p each gait and clip direction draws at: min(e / I_c, 1)
    d_t: jnp.ndarray  # the prior's decay (floor + (1 - floor) 0.998^(n_t / 100)): 0 where guidance is off
    alpha: jnp.ndarray  # alpha(i): the physical residual's half-cosine decay
    rho: jnp.ndarray  # rho(i): the physics reward's half-cosine ramp
    change_weight: jnp.ndarray  # beta_change(i) / beta_change: the signed-contact-change ramp (canter)


def at(config, progress) -> Schedules:
    """The schedules of an :class:`~omnimimic_jax.env.config.EnvConfig` (Python or traced settings) at
    ``progress`` (an :class:`~omnimimic_jax.env.state.Progress`: iteration i and control steps n_t)."""
    g, pr, i = config.guidance, config.physics_reward, progress.iteration
    return Schedules(
        curriculum_p=linear_progress(i, config.command.curriculum_iterations),
        expansion_p=linear_progress(progress.expansion, config.command.curriculum_iterations),
        d_t=exponential_decay(progress.control_steps, g.decay_base, g.decay_per, g.decay_floor)
        * jnp.asarray(g.enabled, jnp.float32),
        alpha=half_cosine_decay(i, 0.0, g.alpha_stop),
        rho=half_cosine_ramp(i, pr.rho_start, pr.rho_stop),
        change_weight=half_cosine_ramp(i, pr.change_start, pr.change_stop),
    )
