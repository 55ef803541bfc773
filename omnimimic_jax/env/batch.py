"""The one place the single-env functions are batched: ``vmap`` over envs, with the domain parameters
batched and the training progress, settings and reference tables shared."""

from __future__ import annotations

import jax

from omnimimic_jax.env.config import DomainRandomizationConfig
from omnimimic_jax.env.go2 import Go2Env
from omnimimic_jax.env.randomize import sample_domain
from omnimimic_jax.env.state import EnvParams, Progress

PARAM_AXES = EnvParams(domain=0, progress=None, settings=None, tables=None)


def batched_reset(env: Go2Env):
    """``reset(params, keys [B]) -> EnvState [B]``."""
    return jax.vmap(env.reset, in_axes=(PARAM_AXES, 0))


def batched_reset_to(env: Go2Env):
    """``reset_to(params, keys [B], refs [B], commands [B, 3]) -> EnvState [B]``."""
    return jax.vmap(env.reset_to, in_axes=(PARAM_AXES, 0, 0, 0))


def batched_step(env: Go2Env):
    """``step(params, states [B], actions [B, 12]) -> EnvState [B]``."""
    return jax.vmap(env.step, in_axes=(PARAM_AXES, 0, 0))


def make_params(key, num_envs: int, config: DomainRandomizationConfig, progress: Progress) -> EnvParams:
    """Per-env domain parameters [B] and the shared progress."""
    domain = jax.vmap(lambda k: sample_domain(k, config))(jax.random.split(key, num_envs))
    return EnvParams(domain=domain, progress=progress)
