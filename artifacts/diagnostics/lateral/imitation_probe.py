"""python artifacts/diagnostics/lateral/imitation_probe.py OUT.json (CPU, 80-110 s).

The shipped full-method policy in the evaluation env (nominal dynamics, no guidance), every gait, from
its forward and its time-reversed clip: at the clip's own mean command, and with +-1 m/s added
laterally. Per case: the mean body velocity, and the raw joint and feet imitation kernels
exp(-e / sigma) (1 = on the clip). Question: the policy steps sideways only when moving backward;
does it imitate the reversed clips less well, so that leaving them costs less style reward?"""

import json
import sys

import jax
import jax.numpy as jnp
import numpy as np
import shipped

from omnimimic_jax.env.state import Reference
from omnimimic_jax.evaluation.rollout import rollout

probed = shipped.load(guidance=False)
ev, env, actor = probed.env_config, probed.env, probed.actor
starts = np.array([0, 20, 40, 60])
offsets = (("clip", 0.0), ("+1 lateral", 1.0), ("-1 lateral", -1.0))
cases = []  # (gait index, condition, offset label, command [3])
for g, _ in enumerate(ev.gaits):
    for condition in (0, 1):
        clip_command = np.asarray(env.tables.command[g, condition]).mean(axis=0)
        for label, vy in offsets:
            cases.append((g, condition, label, clip_command + np.array([0.0, vy, 0.0])))
cmds = jnp.asarray(np.repeat([c[3] for c in cases], len(starts), axis=0), jnp.float32)
refs = Reference(
    gait=jnp.asarray(np.repeat([c[0] for c in cases], len(starts)), jnp.int32),
    condition=jnp.asarray(np.repeat([c[1] for c in cases], len(starts)), jnp.int32),
    frame=jnp.asarray(np.tile(starts, len(cases)), jnp.int32),
)
steps, settle = 250, 50
scale = {k: getattr(ev.rewards, k) * ev.control_dt for k in ("joint_imitation", "feet_imitation")}


def imitation_record(env, state, nxt):
    return nxt.base_velocity, nxt.style.joint_imitation, nxt.style.feet_imitation, nxt.done


vel, joint, feet, done = jax.device_get(rollout(env, actor, refs, cmds, steps, record=imitation_record))
rows = []
for k, (g, condition, label, command) in enumerate(cases):
    sl = slice(len(starts) * k, len(starts) * (k + 1))
    row = {
        "gait": ev.gaits[g],
        "clip": ("forward", "reversed")[condition],
        "case": label,
        "command": np.round(command, 2).tolist(),
        "mean_velocity": np.round(vel[settle:, sl].mean(axis=(0, 1)), 2).tolist(),
        "joint_imitation": round(float(joint[settle:, sl].mean() / scale["joint_imitation"]), 3),
        "feet_imitation": round(float(feet[settle:, sl].mean() / scale["feet_imitation"]), 3),
        "episode_ends": int(done[:, sl].sum()),
    }
    rows.append(row)
    print(row, flush=True)
out = {"policy": shipped.SOURCE, "steps": steps, "settle": settle, "rows": rows}
json.dump(out, open(sys.argv[1], "w"), indent=1)
