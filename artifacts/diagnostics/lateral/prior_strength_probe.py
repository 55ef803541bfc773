"""python artifacts/diagnostics/lateral/prior_strength_probe.py OUT.json (CPU, about 2 min).

Does the guidance torque, at the strength it had while DOCE expanded the command range, stop a policy
that can step sideways from doing so? The shipped full-method policy steps sideways from the reversed pace
and canter clips (vy ~ 1 m/s for a +1 m/s command, advantage probe) and not from the forward ones. Here it
acts (its mean action) in the training env's dynamics with the guidance schedules (d_t, alpha, rho) set
to where they stood at iterations 200, 600, 1200 and 2400 of the paper's run (d_t = 0.998^(24 i / 100):
0.91, 0.75, 0.56, 0.32), and with the guidance off: every gait, forward clip (vx +0.8) and reversed clip
(vx -0.8), +1 m/s lateral, 4 start frames, 300 steps, the first 50 dropped. Per case the mean lateral
velocity, the guidance torque's norm and the joint torque's norm (N m), and falls.

A probe of the finished policy, not of training: were the prior strong enough to pull a sideways-stepping
gait back onto the clip's footfalls, a policy learning under it would find little lateral motion to
reward while the range grew (curriculum_curve.py: the decay-0.99 run leaves the never-sideways line once
d_t ~ 0.3)."""

import dataclasses
import json
import sys

import jax
import numpy as np
import shipped

from omnimimic_jax.env import schedules

probed = shipped.load(guidance=True)
ev = probed.env_config
starts, steps, settle = 4, 300, 50
cases, _, cmds, refs = shipped.every_gait_and_clip(ev, np.arange(starts) * 20, lateral=1.0)
n = len(cases) * starts
run = shipped.guided_rollout(probed, refs, cmds, steps)

settings = [(f"iteration {i}", True, i) for i in (200, 600, 1200, 2400)] + [("guidance off", False, 2400)]
out = {"policy": shipped.SOURCE, "command_lateral": 1.0, "starts": starts, "steps": steps, "rows": []}
for label, on, iteration in settings:
    c = dataclasses.replace(ev, guidance=dataclasses.replace(ev.guidance, enabled=on))
    params = shipped.training_params_at(n, c, iteration)
    decay = c.guidance  # d_t as the env's schedule computes it at this iteration's control steps
    d_t = float(schedules.exponential_decay(params.progress.control_steps, decay.decay_base, decay.decay_per))
    vel, guide, tau, done = jax.device_get(run(params))
    for k, (g, cond) in enumerate(cases):
        sl = slice(starts * k, starts * (k + 1))
        row = {
            "setting": label,
            "d_t": round(d_t, 3) if on else 0.0,
            "gait": ev.gaits[g],
            "clip": ("forward", "reversed")[cond],
            "mean_vy": round(float(vel[settle:, sl, 1].mean()), 3),
            "guide_norm_Nm": round(float(guide[settle:, sl].mean()), 2),
            "torque_norm_Nm": round(float(tau[settle:, sl].mean()), 2),
            "falls": int(done[:, sl].sum()),
        }
        out["rows"].append(row)
        print(row, flush=True)
json.dump(out, open(sys.argv[1], "w"), indent=1)
