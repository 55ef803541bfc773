"""python artifacts/diagnostics/lateral/pronk_height_probe.py OUT.json POLICY [...] [--prior D] [--gait G]

On the CPU, about 40 s a policy and setting.

Why does a policy's pronk score a large base-height RMSE (h) in the reference protocol? Each policy runs
the protocol's pronk rollouts (the evaluation env following the clip's own command, 16 start frames over
the clip, forward and reversed clip, one clip length) and the base height is split into what an RMSE
mixes: the mean offset from the reference, the jump amplitude (std over time) of each, their in-phase
correlation, and the hop period (the first peak of the height's autocorrelation, s). A policy that hops
lower, crouches, or hops at another rate than the clip shows it here; a phase drift shows as a small
correlation with matching amplitude and period.

``--prior D`` runs the same rollouts again with the kinematic prior d_t Kp (q_ref - q) held at d_t = D
(the guidance on, past every schedule's end, so alpha = 0: no physical residual), which the evaluation
protocols leave off: does the prior, at a strength training could keep (the paper's schedule ends at
0.32), pull a drifting hop back onto the clip's clock?

``--gait canter`` (or any gait of the policy) asks the same of another gait's clips: its base height
rises and falls once a stride, so a cadence that drifts from the clip's shows the same way."""

import argparse
import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import shipped

from omnimimic_jax.env.state import Reference
from omnimimic_jax.evaluation.reference_protocol import reference_tracking_config, start_frames
from omnimimic_jax.evaluation.rollout import rollout

TRAJECTORIES = 16


def height_record(env, state, nxt):
    idx = (state.ref.gait, state.ref.condition, state.ref.frame)
    return nxt.data.qpos[:, 2], env.tables.qpos[idx][:, 2], nxt.done


def hop_period(h: np.ndarray, dt: float) -> float:
    """Lag (s) of the first local maximum of the mean autocorrelation of ``h`` [T, B] (mean removed)."""
    x = h - h.mean(axis=0, keepdims=True)
    n = x.shape[0]
    ac = np.array([np.mean(x[: n - lag] * x[lag:]) for lag in range(n // 2)])
    ac = ac / max(ac[0], 1e-12)
    peaks = [k for k in range(2, len(ac) - 1) if ac[k] > ac[k - 1] and ac[k] >= ac[k + 1] and ac[k] > 0.2]
    return round(float(peaks[0] * dt), 3) if peaks else float("nan")


def probe(source: str, prior: float | None = None, gait_name: str = "pronk") -> list[dict]:
    """Rows of the ``gait_name`` rollouts of the export in ``source``: guidance off (the protocol), or with
    the kinematic prior held at d_t = ``prior`` (the decay's floor, reached past the schedules' end)."""

    def tracking_env(env_config):
        ev = reference_tracking_config(env_config)
        return dataclasses.replace(ev, guidance=dataclasses.replace(ev.guidance, decay_floor=prior or 0.0))

    probed = shipped.load(guidance=prior is not None, source=source, env_config=tracking_env)
    env, actor = probed.env, probed.actor
    gait = list(probed.env_config.gaits).index(gait_name)
    frames = int(env.tables.num_frames[gait])
    rows = []
    for condition, clip in ((0, "forward"), (1, "reversed")):
        refs = Reference(
            gait=jnp.full((TRAJECTORIES,), gait, jnp.int32),
            condition=jnp.full((TRAJECTORIES,), condition, jnp.int32),
            frame=jnp.asarray(start_frames(frames, TRAJECTORIES), jnp.int32),
        )
        h, ref, done = jax.device_get(
            rollout(env, actor, refs, jnp.zeros((TRAJECTORIES, 3)), frames, record=height_record)
        )
        alive = np.cumsum(done, axis=0) == 0
        err = (h - ref)[alive]
        rows.append(
            {
                "policy": source,
                "gait": gait_name,
                "prior_d_t": prior or 0.0,
                "clip": clip,
                "alive_fraction": round(float(alive.mean()), 3),
                "rmse_h": round(float(np.sqrt(np.mean(err**2))), 4),
                "mean_h": round(float(h[alive].mean()), 4),
                "mean_ref_h": round(float(ref[alive].mean()), 4),
                "offset": round(float(err.mean()), 4),
                "rmse_h_offset_removed": round(float(err.std()), 4),
                "std_h": round(float(h.std(axis=0).mean()), 4),
                "std_ref_h": round(float(ref.std(axis=0).mean()), 4),
                "correlation": round(float(np.corrcoef(h.ravel(), ref.ravel())[0, 1]), 3),
                "hop_period_s": hop_period(h, env.config.control_dt),
                "ref_hop_period_s": hop_period(ref, env.config.control_dt),
            }
        )
        print(rows[-1], flush=True)
    return rows


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("policies", nargs="+")
    parser.add_argument("--prior", type=float, action="append", default=[], help="also with the prior at d_t")
    parser.add_argument("--gait", default="pronk", help="the gait whose clips are probed (default pronk)")
    args = parser.parse_args()
    rows = [
        row
        for source in args.policies
        for prior in (None, *args.prior)
        for row in probe(source, prior, args.gait)
    ]
    with open(args.out, "w") as fh:
        json.dump(
            {"trajectories": TRAJECTORIES, "gait": args.gait, "prior": args.prior, "rows": rows}, fh, indent=1
        )
