"""The shipped full-method policy and its env as the lateral probes load them (imported by the probes,
which run as ``python artifacts/diagnostics/lateral/NAME.py``, so this folder is on their path)."""

import dataclasses

import jax
import jax.numpy as jnp

from experiments import configs
from omnimimic_jax.core import settings
from omnimimic_jax.env.config import EnvConfig, evaluation_config
from omnimimic_jax.env.randomize import nominal_domain
from omnimimic_jax.env.state import EnvParams, Progress
from omnimimic_jax.evaluation.rollout import export_actor
from omnimimic_jax.experiment.run import build_env
from omnimimic_jax.policy import export_format

SOURCE = "assets/policies/trot_pace_canter_pronk"
ITERATION = 2400.0  # the shipped policy's last iteration: the schedules (d_t, alpha, rho) stand there


def load(guidance: bool):
    """``(env config, env, actor, export arrays)``: the evaluation env of the shipped policy's experiment
    (nominal dynamics, no noise, fixed commands) with the guidance torque on or off, and its exported
    deterministic actor ``obs [B, 49] -> action [B, 12]``."""
    description, arrays = export_format.read_export(SOURCE)
    cfg = configs.get("trot_pace_canter_pronk")
    ev = evaluation_config(cfg.env)
    ev = dataclasses.replace(ev, guidance=dataclasses.replace(ev.guidance, enabled=guidance))
    return ev, build_env(dataclasses.replace(cfg, env=ev)), export_actor(description, arrays), arrays


def params_at_the_end_of_training(num_envs: int, env_config: EnvConfig) -> EnvParams:
    """Nominal domain for every env, progress at the shipped policy's last iteration (24 steps an env)."""
    domain = jax.tree.map(lambda x: jnp.broadcast_to(x, (num_envs, *x.shape)), nominal_domain())
    progress = Progress.at(ITERATION, ITERATION * 24)
    return EnvParams(domain=domain, progress=progress, settings=settings.as_arrays(env_config))
