"""python artifacts/diagnostics/lateral/command_sensitivity_probe.py OUT.json [POLICY] (CPU, about 60 s).

Does the shipped policy (or POLICY: an export or a run directory) respond to the lateral command at all
where it does not step sideways? The actor (mean action) in the evaluation env (nominal, no guidance)
walks each gait straight, from its forward clip at (+0.8, 0, 0) and from its reversed clip at (-0.8, 0,
0), 4 starts, 250 steps, the first 50 dropped. On every visited observation the command entry alone is
changed, counterfactually (the state stays), and the action change |a(o') - a(o)| is measured (the 12
joints' norm, and the 4 hip-abduction joints' alone): lateral +1 m/s, forward +0.5 m/s in the clip's
direction, yaw +1 rad/s. Where the policy steps sideways (reversed pace and canter) the lateral change
should be large; where it does not, a lateral change as large as the forward one would mean that it
answers the command with actions that do not move it sideways, a small one that it has learned to ignore
the input."""

import json
import sys

import jax
import jax.numpy as jnp
import numpy as np
import shipped

from omnimimic_jax.core.observation import COMMAND_OBS_SCALE, term_slice
from omnimimic_jax.core.robot import JOINT_NAMES
from omnimimic_jax.evaluation.rollout import rollout

probed = shipped.load(guidance=False, source=shipped.source_argument())
ev, env, actor = probed.env_config, probed.env, probed.actor
starts, steps, settle = np.array([0, 20, 40, 60]), 250, 50
cases, _, cmds, refs = shipped.every_gait_and_clip(ev, starts, lateral=0.0)
n = len(cases) * len(starts)
COMMAND = term_slice("command")
HIPS = [i for i, name in enumerate(JOINT_NAMES) if "_hip_" in name]


def obs_record(env, state, nxt):
    return state.obs, nxt.base_velocity, nxt.done


obs, vel, done = jax.device_get(rollout(env, actor, refs, cmds, steps, record=obs_record))
obs = jnp.asarray(obs[settle:])  # [T, B, 49]
base_action = actor(obs.reshape(-1, obs.shape[-1]))
sign_x = jnp.repeat(jnp.asarray([1.0 if c == 0 else -1.0 for _, c in cases]), len(starts))  # [B]
changes = {
    "lateral +1 m/s": jnp.array([0.0, 1.0, 0.0]),
    "forward +0.5 m/s": None,  # +0.5 along the clip's own direction, per env
    "yaw +1 rad/s": jnp.array([0.0, 0.0, 1.0]),
}
rows = []
deltas = {}
for label, delta in changes.items():
    d = (
        jnp.stack([0.5 * sign_x, 0 * sign_x, 0 * sign_x], -1)
        if delta is None
        else jnp.broadcast_to(delta, (n, 3))
    )
    moved = obs.at[..., COMMAND].add(d[None] * jnp.asarray(COMMAND_OBS_SCALE))
    change = actor(moved.reshape(-1, obs.shape[-1])) - base_action  # [T * B, 12]
    deltas[label] = np.asarray(change).reshape(obs.shape[0], n, 12)
for k, (g, c) in enumerate(cases):
    sl = slice(len(starts) * k, len(starts) * (k + 1))
    row = {
        "gait": ev.gaits[g],
        "clip": ("forward", "reversed")[c],
        "mean_velocity": np.round(vel[settle:, sl].mean(axis=(0, 1)), 3).tolist(),
        "episode_ends": int(done[:, sl].sum()),
    }
    for label, change in deltas.items():
        row[f"{label}: |da|"] = round(float(np.linalg.norm(change[:, sl], axis=-1).mean()), 3)
        row[f"{label}: |da| hips"] = round(float(np.linalg.norm(change[:, sl][..., HIPS], axis=-1).mean()), 3)
    rows.append(row)
    print(row, flush=True)
json.dump(
    {"policy": probed.source, "steps": steps, "settle": settle, "rows": rows},
    open(sys.argv[1], "w"),
    indent=1,
)
