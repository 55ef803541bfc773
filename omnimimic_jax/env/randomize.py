"""Domain randomization: per-env parameters sampled once into :class:`DomainParams` (explicit arguments
of ``step``), plus the nominal parameters used when randomization is off (evaluation)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from omnimimic_jax.env.config import DomainRandomizationConfig
from omnimimic_jax.env.state import DomainParams


def nominal_domain() -> DomainParams:
    """The model as written: friction 1, no added mass, unit gains, no motor offsets."""
    return DomainParams(
        friction=jnp.asarray(1.0, jnp.float32),
        added_mass=jnp.asarray(0.0, jnp.float32),
        com_offset=jnp.zeros(3),
        kp_factor=jnp.asarray(1.0, jnp.float32),
        kd_factor=jnp.asarray(1.0, jnp.float32),
        motor_offset=jnp.zeros(12),
    )


def sample_domain(key, config: DomainRandomizationConfig) -> DomainParams:
    """One env's parameters: friction U(0.3, 1.25), base mass + U(-1, 2) kg at a CoM offset of
    U(+-0.05, +-0.03, +-0.03) m, Kp and Kd factors U(0.9, 1.1), motor offsets U(+-0.035) rad; the
    nominal ones where ``config.enabled`` is off (a Python or a traced switch)."""
    k = jax.random.split(key, 6)
    offset = jnp.asarray(config.com_offset)
    sampled = DomainParams(
        friction=jax.random.uniform(k[0], (), minval=config.friction[0], maxval=config.friction[1]),
        added_mass=jax.random.uniform(k[1], (), minval=config.added_mass[0], maxval=config.added_mass[1]),
        com_offset=jax.random.uniform(k[2], (3,), minval=-offset, maxval=offset),
        kp_factor=jax.random.uniform(k[3], (), minval=config.kp_factor[0], maxval=config.kp_factor[1]),
        kd_factor=jax.random.uniform(k[4], (), minval=config.kd_factor[0], maxval=config.kd_factor[1]),
        motor_offset=jax.random.uniform(k[5], (12,), minval=-config.motor_offset, maxval=config.motor_offset),
    )
    return jax.tree.map(lambda a, b: jnp.where(config.enabled, a, b), sampled, nominal_domain())
