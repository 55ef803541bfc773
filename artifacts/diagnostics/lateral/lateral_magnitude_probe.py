"""python artifacts/diagnostics/lateral/lateral_magnitude_probe.py OUT.json [POLICY ...] (CPU, ~40 s each).

How much of a lateral command does a policy follow, as the command grows? DOCE's box grows from the
clips' own commands (c_y = 0) outward, so a policy first meets small lateral commands; one that follows
0.25 m/s but not 1 m/s has a lateral response that did not scale, one that follows none has none. Each
policy (default: the shipped full method; or exports / run directories) walks every gait from its forward
clip (vx +0.8) and its reversed clip (vx -0.8) with c_y = +0.25, +0.5, +1.0 and +1.5 m/s, in the
evaluation env (nominal, no guidance, mean action), 2 starts, 250 steps, the first 50 dropped. Per case:
the mean lateral velocity v_y and its ratio to c_y (1 follows, 0 ignores), and the episode ends."""

import json
import sys

import jax
import numpy as np
import shipped

from omnimimic_jax.evaluation.rollout import rollout, velocity_record

LATERAL = (0.25, 0.5, 1.0, 1.5)
STARTS, STEPS, SETTLE = np.array([0, 40]), 250, 50


def probe(source: str) -> dict:
    probed = shipped.load(guidance=False, source=source)
    per_magnitude = [shipped.every_gait_and_clip(probed.env_config, STARTS, lateral=c) for c in LATERAL]
    cases = per_magnitude[0].cases
    refs = jax.tree.map(lambda *x: np.concatenate(x), *[m.refs for m in per_magnitude])
    commands = np.concatenate([np.asarray(m.env_commands) for m in per_magnitude])
    vel, done = jax.device_get(
        rollout(probed.env, probed.actor, refs, commands, STEPS, record=velocity_record)
    )
    vy = vel[SETTLE:, :, 1].mean(axis=0).reshape(len(LATERAL), len(cases), len(STARTS)).mean(axis=-1)
    ends = done.reshape(STEPS, len(LATERAL), len(cases), len(STARTS)).sum(axis=(0, 3))
    rows = []
    for k, (g, c) in enumerate(cases):
        row = {"gait": probed.env_config.gaits[g], "clip": ("forward", "reversed")[c]}
        row["vy"] = [round(float(vy[m, k]), 3) for m in range(len(LATERAL))]
        row["ratio"] = [round(float(vy[m, k]) / LATERAL[m], 2) for m in range(len(LATERAL))]
        row["episode_ends"] = [int(ends[m, k]) for m in range(len(LATERAL))]
        rows.append(row)
        print(source, row, flush=True)
    mean_ratio = [round(float(np.mean([r["ratio"][m] for r in rows])), 2) for m in range(len(LATERAL))]
    print(source, "mean ratio per c_y", dict(zip(LATERAL, mean_ratio, strict=True)), flush=True)
    return {"policy": source, "iteration": probed.iteration, "rows": rows, "mean_ratio": mean_ratio}


if __name__ == "__main__":
    sources = sys.argv[2:] or [shipped.SOURCE]
    out = {"lateral": LATERAL, "starts": STARTS.tolist(), "steps": STEPS, "settle": SETTLE}
    out["policies"] = [probe(s) for s in sources]
    json.dump(out, open(sys.argv[1], "w"), indent=1)
