"""A policy export and its env as the lateral probes load them (imported by the probes, which run as
``python artifacts/diagnostics/lateral/NAME.py``, so this folder is on their path). Default: the
shipped full-method policy; a screening variant's run directory works the same way."""

import dataclasses
import sys
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from omnimimic_jax.core import settings
from omnimimic_jax.env import batch
from omnimimic_jax.env.config import EnvConfig, evaluation_config
from omnimimic_jax.env.go2 import Go2Env
from omnimimic_jax.env.randomize import nominal_domain
from omnimimic_jax.env.state import EnvParams, Progress, Reference
from omnimimic_jax.evaluation.rollout import export_actor
from omnimimic_jax.experiment.config import find_config
from omnimimic_jax.experiment.run import build_env
from omnimimic_jax.policy import export_format

SOURCE = "assets/policies/trot_pace_canter_pronk"


@dataclasses.dataclass(frozen=True)
class Probed:
    """An export, its experiment's evaluation env (nominal dynamics, no noise, fixed commands) and its
    deterministic actor ``obs [B, 49] -> action [B, 12]``."""

    source: str
    env_config: EnvConfig
    env: Go2Env
    actor: object
    arrays: dict
    iteration: int  # the export's training iteration: the schedules (d_t, alpha, rho) stand there


def source_argument() -> str:
    """The probe's POLICY argument (``NAME.py OUT.json [POLICY]``), the shipped policy when it is left out."""
    return sys.argv[2] if len(sys.argv) > 2 else SOURCE


def load(guidance: bool, source: str | Path = SOURCE, env_config=evaluation_config) -> Probed:
    """The export in ``source`` (an export or a run directory) with the env of the config saved beside it
    (its own reward settings) as ``env_config`` makes it (default: the evaluation env), the guidance
    torque on or off."""
    policy_dir = export_format.export_dir(source)
    description, arrays = export_format.read_export(policy_dir)
    cfg = find_config(policy_dir)
    ev = env_config(cfg.env)
    ev = dataclasses.replace(ev, guidance=dataclasses.replace(ev.guidance, enabled=guidance))
    env = build_env(dataclasses.replace(cfg, env=ev))
    actor = export_actor(description, arrays)
    return Probed(str(source), ev, env, actor, arrays, int(description["iteration"]))


class Cases(NamedTuple):
    """Every gait from its forward (condition 0) and reversed (1) clip, a few envs a case."""

    cases: list  # (gait index, condition), gait-major
    commands: np.ndarray  # [cases, 3] (vx +along forward / -along reversed, vy lateral, 0)
    env_commands: jnp.ndarray  # [B, 3], each case's command for each of its envs
    refs: Reference  # [B], each case's envs from its start frames


def every_gait_and_clip(env_config: EnvConfig, frames, lateral: float, along: float = 0.8) -> Cases:
    """The probes' cases: every gait of ``env_config`` walking at ``along`` m/s along its clip (forward:
    +along, reversed: -along) with ``lateral`` m/s sideways, one env per start frame of ``frames``."""
    cases = [(g, c) for g in range(len(env_config.gaits)) for c in (0, 1)]
    commands = np.array([[along if c == 0 else -along, lateral, 0.0] for _, c in cases], np.float32)
    per_case = len(frames)
    refs = Reference(
        gait=jnp.asarray(np.repeat([g for g, _ in cases], per_case), jnp.int32),
        condition=jnp.asarray(np.repeat([c for _, c in cases], per_case), jnp.int32),
        frame=jnp.asarray(np.tile(frames, len(cases)), jnp.int32),
    )
    return Cases(cases, commands, jnp.asarray(np.repeat(commands, per_case, axis=0)), refs)


def training_params_at(num_envs: int, env_config: EnvConfig, iteration: int) -> EnvParams:
    """Nominal domain for every env, progress at ``iteration`` (24 control steps an env and iteration)."""
    domain = jax.tree.map(lambda x: jnp.broadcast_to(x, (num_envs, *x.shape)), nominal_domain())
    progress = Progress.at(float(iteration), float(iteration) * 24)
    return EnvParams(domain=domain, progress=progress, settings=settings.as_arrays(env_config))


def guided_rollout(probed: Probed, refs: Reference, commands: jnp.ndarray, steps: int):
    """A jitted ``params -> (base_velocity [T, B, 3], guide_norm [T, B], torque_norm [T, B] (N m),
    done [T, B])``: the deterministic actor from ``refs`` with fixed ``commands`` [B, 3] for ``steps``
    control steps in ``probed``'s env under ``params`` (its schedules, guidance on or off)."""
    reset_to, step = batch.batched_reset_to(probed.env), batch.batched_step(probed.env)
    n = commands.shape[0]

    @jax.jit
    def run(params):
        s0 = reset_to(params, jax.random.split(jax.random.PRNGKey(0), n), refs, commands)

        def one(s, _):
            nxt = step(params, s, probed.actor(s.obs))
            torque = jnp.linalg.norm(nxt.joint_torque, axis=-1)
            return nxt, (nxt.base_velocity, nxt.physics.guide_norm, torque, nxt.done)

        return jax.lax.scan(one, s0, None, length=steps)[1]

    return run
