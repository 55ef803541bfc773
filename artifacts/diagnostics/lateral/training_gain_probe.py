"""python artifacts/diagnostics/lateral/training_gain_probe.py OUT.json POLICY [POLICY ...] (CPU, 35 s each).

What the per-clip training metrics would have logged at a kept export: the planar gain sum(c . v) /
sum(|c|^2) (the signal of ``env.command.expansion_gate``) and the lateral gain sum(c_y v_y) / sum(c_y^2)
of each gait's forward and time-reversed clips, in the training env of the export's own config at its
iteration (guidance on, domain randomization and pushes, observation noise, DOCE's commands at that
iteration's p, episodes that end and restart as in training), the policy acting as it does in training
(mean + exp(log_std) * noise). A run trained before these metrics existed logged neither from its
start: this gives their values at its kept exports, to choose the gate's TAU (and signal) from.

256 envs for 600 control steps (6 command draws an env, 25 PPO rollouts' worth), after 100 settling
steps; the gains are over all of them, with the planar gain's standard error over 8 blocks of envs."""

import json
import sys

import jax
import jax.numpy as jnp
import numpy as np
import shipped

from omnimimic_jax.core import settings
from omnimimic_jax.core.observation import GAITS, term_slice
from omnimimic_jax.env import batch
from omnimimic_jax.env.go2 import condition_signs
from omnimimic_jax.env.state import Progress
from omnimimic_jax.learn import gait_metrics

ENVS, SETTLE, STEPS, BLOCKS = 256, 100, 600, 8


def probe(source: str) -> dict:
    probed = shipped.load(guidance=True, source=source, env_config=lambda c: c)
    env, ev, actor = probed.env, probed.env_config, probed.actor
    std = jnp.exp(jnp.asarray(probed.arrays["log_std"], jnp.float32))
    progress = Progress.at(float(probed.iteration), float(probed.iteration) * 24)
    params = batch.make_params(jax.random.PRNGKey(1), ENVS, ev.domain, progress)
    params = params.replace(settings=settings.as_arrays(ev))
    reset, step = batch.batched_reset(env), batch.batched_step(env)
    gait_code = term_slice("gait_one_hot", env.actor_obs_terms)

    @jax.jit
    def run(key):
        k_reset, k_noise = jax.random.split(key)
        s0 = reset(params, jax.random.split(k_reset, ENVS))

        def one(s, k):
            nxt = step(params, s, actor(s.obs) + std * jax.random.normal(k, (ENVS, 12)))
            code = s.obs[:, gait_code]
            direction = condition_signs(s.ref.condition)[:, 0]
            return nxt, (s.command[:, :2], nxt.base_velocity[:, :2], direction, code)

        return jax.lax.scan(one, s0, jax.random.split(k_noise, SETTLE + STEPS))[1]

    command, velocity, direction, code = (x[SETTLE:] for x in run(jax.random.PRNGKey(0)))
    planar = gait_metrics.by_direction(gait_metrics.planar_gain, command, velocity, direction, code)
    lateral = gait_metrics.by_direction(
        gait_metrics.lateral_gain, command[..., 1], velocity[..., 1], direction, code
    )
    per_block = ((x[:, b::BLOCKS] for x in (command, velocity, direction, code)) for b in range(BLOCKS))
    blocks = [np.asarray(gait_metrics.by_direction(gait_metrics.planar_gain, *xs)) for xs in per_block]
    se = np.std(blocks, axis=0, ddof=1) / np.sqrt(BLOCKS)
    gaits = [g for g in GAITS if g in ev.gaits]
    rows = []
    for g in gaits:
        i = GAITS.index(g)
        for d, clip in enumerate(("forward", "reversed")):
            rows.append(
                {
                    "gait": g,
                    "clip": clip,
                    "planar_gain": round(float(planar[i, d]), 3),
                    "planar_gain_se": round(float(se[i, d]), 3),
                    "lateral_gain": round(float(lateral[i, d]), 3),
                }
            )
    p = float(jnp.clip(progress.iteration / ev.command.curriculum_iterations, 0.0, 1.0))
    return {"policy": source, "iteration": probed.iteration, "curriculum_p": round(p, 3), "rows": rows}


if __name__ == "__main__":
    out = {"envs": ENVS, "settle_steps": SETTLE, "steps": STEPS, "policies": []}
    for source in sys.argv[2:]:
        out["policies"].append(probe(source))
        print(json.dumps(out["policies"][-1]), flush=True)
    with open(sys.argv[1], "w") as f:
        json.dump(out, f, indent=1)
