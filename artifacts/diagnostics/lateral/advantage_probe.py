"""python artifacts/diagnostics/lateral/advantage_probe.py OUT.json [POLICY] [--command VX,VY] (CPU, 40-95 s).

What PPO's two reward groups say about stepping sideways, at the shipped full-method policy (or POLICY: an
export or a run directory, scored with its own config's rewards). The policy acts as it does in training
(mean + exp(log_std) * noise) in the training env's dynamics at its last iteration (the shipped one:
2,400, guidance on: d_t = 0.316, alpha = 0), nominal domain, for a +1 m/s lateral command with the
forward clip (vx +0.8, condition 0) and the reversed one (vx -0.8, condition 1) of every gait
(``--command VX,VY``: vx +-VX along the clip and VY sideways instead, e.g. the far commands that only
DOCE's last fifth draws, 1.5,2.0; a case's falls show as its windows short of 640, since an env's
windows count until its first fall). The rollout
is cut into PPO-sized windows (24 steps, after 48 settling steps); per window: the mean lateral velocity
toward the command v and each group's summed reward R_g (scaled, x dt, as the trainer adds them).

Across the windows of one case the exploration noise alone makes v vary. The slope dR_g/dv, divided by
the std sigma_g of R_g over every window of every case (PPO normalizes each group's advantage over the
whole batch, then weights them 0.5 / 0.5), is how strongly each group's advantage rewards the windows
that moved sideways more: the net 0.5 (dR_s/dv / sigma_s + dR_t/dv / sigma_t) > 0 favours stepping toward
the command, < 0 favours staying on the clip. A correlation over the policy's own noise, not an
intervention, and returns over a window, not GAE advantages (the export carries no critic).

The same windows scored with other kernel widths (exp(-e / s') = exp(-e / s)^(s / s'), so the recorded
kernels give them exactly where a term is one kernel; skipped where it is not): the lin-vel tracking
kernel 4x wider (sigma 1.0, the screening's task_kernel_x4) and the joint and feet imitation kernels
4x wider (sigma 0.04, imitation_x4). What the signal would be on these trajectories, not what training
with them would do. Under the paper's rewards each row also splits the two slopes by term
(``term_normalized_slope``: a term's slope over its group's sigma; a group's terms sum to its slope)."""

import argparse
import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import shipped

from omnimimic_jax.env import batch
from omnimimic_jax.env.state import StyleTerms, TaskTerms

parser = argparse.ArgumentParser(description="Each reward group's slope in the lateral velocity.")
parser.add_argument("out", help="the JSON to write")
parser.add_argument("policy", nargs="?", default=shipped.SOURCE, help="an export or a run directory")
parser.add_argument("--command", default="0.8,1.0", help="VX,VY (m/s): along the clip, sideways")
args = parser.parse_args()
along, lateral = (float(x) for x in args.command.split(","))
probed = shipped.load(guidance=True, source=args.policy)
ev, env, actor = probed.env_config, probed.env, probed.actor
std = jnp.exp(jnp.asarray(probed.arrays["log_std"], jnp.float32))

per_case, settle, window, windows = 64, 48, 24, 10
steps = settle + window * windows
cases, commands, cmds, refs = shipped.every_gait_and_clip(ev, np.arange(per_case) * 3, lateral, along)
n = len(cases) * per_case
params = shipped.training_params_at(n, ev, probed.iteration)
STYLE_TERMS = tuple(f.name for f in dataclasses.fields(StyleTerms))
TASK_TERMS = tuple(f.name for f in dataclasses.fields(TaskTerms))
reset_to, step = batch.batched_reset_to(env), batch.batched_step(env)


@jax.jit
def run(key):
    key_reset, key_noise = jax.random.split(key)
    s0 = reset_to(params, jax.random.split(key_reset, n), refs, cmds)

    def one(s, k):
        action = actor(s.obs) + std * jax.random.normal(k, (n, 12))
        nxt = step(params, s, action)
        kernels = jnp.stack([nxt.task.lin_vel_tracking, nxt.style.joint_imitation, nxt.style.feet_imitation])
        terms = [getattr(nxt.style, f) for f in STYLE_TERMS] + [getattr(nxt.task, f) for f in TASK_TERMS]
        return nxt, (nxt.base_velocity, nxt.reward, nxt.done, kernels.T, jnp.stack(terms, axis=-1))

    return jax.lax.scan(one, s0, jax.random.split(key_noise, steps))[1]


vel, reward, done, kernels, terms = jax.device_get(run(jax.random.PRNGKey(0)))
dt, scales = ev.control_dt, ev.rewards
# The env keeps each term scaled (scale x dt x kernel): back to the kernels exp(-e / sigma) [T, B].
lin, joint, feet = (
    x / (getattr(scales, name) * dt)
    for x, name in zip(
        np.moveaxis(kernels, -1, 0), ("lin_vel_tracking", "joint_imitation", "feet_imitation"), strict=True
    )
)
# (style, task) per step under each reward setting; the trainer's own sums for "paper".
wider_task = scales.lin_vel_tracking * dt * (lin**0.25 - lin)
wider_style = dt * (
    scales.joint_imitation * (joint**0.25 - joint) + scales.feet_imitation * (feet**0.25 - feet)
)
settings_rewards = {"paper": reward}
# Exact only where a recorded term is one kernel: not the two-scale lin-vel kernel, not gated imitation.
if ev.sigmas.lin_vel_tracking_wide == 0:
    settings_rewards["task_kernel_x4"] = reward + np.stack([0 * lin, wider_task], -1)
else:
    print("task_kernel_x4 skipped: the lin-vel term is two-scale (env.sigmas.lin_vel_tracking_wide > 0)")
if ev.imitation_command_gate == 0:
    settings_rewards["imitation_x4"] = reward + np.stack([wider_style, 0 * lin], -1)
else:
    print("imitation_x4 skipped: this config weights imitation by command compatibility")


def windowed(x):  # [T, B, ...] -> [windows, B, ...] sums over each window after the settling steps
    x = x[settle:]
    return x.reshape(windows, window, *x.shape[1:]).sum(axis=1)


v = windowed(vel[..., 1]) / window  # mean lateral velocity per window (the command's +1 direction)
v_x = windowed(vel[..., 0]) / window  # and forward: how far exploration moves each axis
# Windows before the env's first episode end: an env that falls restarts from a fresh reference with a
# command its sampler draws, so its later windows belong to another case.
clean = np.cumsum(windowed(done), axis=0) == 0


def slope(x, y):
    """Least-squares dy/dx and its standard error."""
    b = np.cov(x, y)[0, 1] / np.var(x, ddof=1)
    resid = y - y.mean() - b * (x - x.mean())
    return float(b), float(np.sqrt(resid.var(ddof=2) / ((len(x) - 1) * np.var(x, ddof=1))))


# Per-term window returns under the paper's rewards, [windows, B, terms]; each group's terms sum to it.
term_returns = windowed(terms)
group_of_term = [0] * len(STYLE_TERMS) + [1] * len(TASK_TERMS)
paper_returns = windowed(reward)
term_sum_error = [
    float(np.abs(term_returns[..., [g == j for g in group_of_term]].sum(-1) - paper_returns[..., j]).max())
    for j in range(2)
]
print(f"per-term window returns sum to the groups' within {term_sum_error} (style, task)")

rows, sigmas = [], {}
for name, rewards in settings_rewards.items():
    returns = windowed(rewards)  # [windows, B, 2] (style, task)
    sigma = returns[clean].std(axis=0)  # [2] over every clean window of every case
    sigmas[name] = [round(float(x), 4) for x in sigma]
    for k, (g, c) in enumerate(cases):
        sl = slice(per_case * k, per_case * (k + 1))
        m = clean[:, sl]
        vk, rk = v[:, sl][m], returns[:, sl][m]
        fits = [slope(vk, rk[:, j]) for j in range(2)]
        normalized = [b / float(sigma[j]) for j, (b, _) in enumerate(fits)]
        rows.append(
            {
                "rewards": name,
                "gait": ev.gaits[g],
                "clip": ("forward", "reversed")[c],
                "command": commands[k].tolist(),
                "windows": int(m.sum()),
                "mean_vy": round(float(vk.mean()), 3),
                "std_vy": round(float(vk.std()), 3),
                "mean_vx": round(float(v_x[:, sl][m].mean()), 3),
                "std_vx": round(float(v_x[:, sl][m].std()), 3),
                "mean_return": [round(float(x), 4) for x in rk.mean(axis=0)],
                "slope_per_mps": [round(b, 4) for b, _ in fits],  # dR_g / dv, (style, task)
                "slope_se": [round(se, 4) for _, se in fits],
                "normalized_slope": [round(b, 3) for b in normalized],  # dR_g / dv / sigma_g
                "net": round(0.5 * sum(normalized), 3),
            }
        )
        if name == "paper":  # which terms make each group's slope (they sum to it), over the same sigma
            names = [f"style/{f}" for f in STYLE_TERMS] + [f"task/{f}" for f in TASK_TERMS]
            rows[-1]["term_normalized_slope"] = {
                t: round(slope(vk, term_returns[:, sl][m][:, i])[0] / float(sigma[group_of_term[i]]), 3)
                for i, t in enumerate(names)
            }
        print(rows[-1], flush=True)
out = {
    "policy": probed.source,
    "iteration": probed.iteration,
    "windows": {"settle": settle, "length": window, "count": windows, "per_case_envs": per_case},
    "sigma_return": sigmas,  # (style, task) over all clean windows, per reward setting
    "term_sum_error": [round(x, 6) for x in term_sum_error],  # |sum of a group's terms - its return|, max
    "rows": rows,
}
json.dump(out, open(args.out, "w"), indent=1)
