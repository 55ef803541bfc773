"""python artifacts/diagnostics/lateral/guidance_probe.py OUT.json (CPU, about 80 s).

The shipped full-method policy in the training env's dynamics at iteration 2400 (d_t = 0.998^576 =
0.316, alpha = 0: only the kinematic prior d_t Kp (q_ref - q) is left), with and without the guidance,
for forward and lateral commands from the forward trot clip: does the prior hold the robot back?"""

import dataclasses
import json
import sys

import jax
import jax.numpy as jnp
import numpy as np
import shipped

from omnimimic_jax.env.state import Reference

probed = shipped.load(guidance=True)
ev = probed.env_config
commands = jnp.array([[0.8, 0.0, 0.0], [0.8, 1.0, 0.0], [0.0, 1.0, 0.0], [-0.8, 1.0, 0.0]], jnp.float32)
n = commands.shape[0] * 4
cmds = jnp.repeat(commands, 4, axis=0)
frames = jnp.tile(jnp.array([0, 20, 40, 60], jnp.int32), commands.shape[0])
cond = jnp.where(cmds[:, 0] < 0, 1, 0).astype(jnp.int32)  # the reversed clip for vx < 0 (DOCE's pairing)
refs = Reference(gait=jnp.zeros(n, jnp.int32), condition=cond, frame=frames)
steps = 300
run = shipped.guided_rollout(probed, refs, cmds, steps)

out = {}
for label, on in (("guidance on (d_t 0.316)", True), ("guidance off", False)):
    c = dataclasses.replace(ev, guidance=dataclasses.replace(ev.guidance, enabled=on))
    vel, guide, tau, done = jax.device_get(run(shipped.training_params_at(n, c, probed.iteration)))
    rows = []
    for k in range(commands.shape[0]):
        sl = slice(4 * k, 4 * k + 4)
        v = vel[50:, sl].mean(axis=(0, 1))
        rows.append(
            {
                "command": commands[k].tolist(),
                "mean_velocity": np.round(v, 3).tolist(),
                "guide_norm_Nm": round(float(guide[50:, sl].mean()), 2),
                "torque_norm_Nm": round(float(tau[50:, sl].mean()), 2),
                "falls": int(done[:, sl].sum()),
            }
        )
    out[label] = rows
    for r in rows:
        print(label, r, flush=True)
json.dump(out, open(sys.argv[1], "w"), indent=1)
