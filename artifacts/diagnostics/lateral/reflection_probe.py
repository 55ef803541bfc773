"""python artifacts/diagnostics/lateral/reflection_probe.py OUT.json POLICY [POLICY ...]

On the CPU, about 2 min a policy. Issue #48, not #43: it shares this folder's loaders.

Does a policy trained on the sagittal reflections (conditions 2 and 3) move like the reflected clip where
the reference protocol asks for the clip itself? The actor sees its gait code, command and clip clock,
not the condition, and the clock is anchored at FL's touchdown in every condition, so where a gait's
reflection puts the other feet elsewhere in the cycle (canter's lead), the two conditions ask different
poses of one observation. Each policy runs the protocol's rollouts (every gait's forward and reversed
clip, the env following the clip's command, 16 start frames, one clip length) and, window by window of
one stride, its joint angles are matched against the clip (condition 0 / 1) and against its reflection
(2 / 3), each at its best offset within half a stride (:mod:`omnimimic_jax.evaluation.phase_lag`, so a
shift of the cycle is forgiven). Per gait and clip it writes:

* ``q_own`` / ``q_reflected``: the aligned q RMSE against the clip and against its reflection;
* ``reflected_closer``: the fraction of windows in which the reflection matches better;
* ``clips_apart``: the aligned q RMSE of the clip against its own reflection (how far apart the two
  conditions' poses are: near 0 for a gait whose reflection is its own half-cycle shift).
"""

import numpy as np
import shipped
from phase_probe import TRAJECTORIES, protocol_rollouts, write_probes

from omnimimic_jax.evaluation import metrics, phase_lag
from omnimimic_jax.evaluation.reference_protocol import reference_tracking_config

REFLECTION = {0: 2, 1: 3}  # the bank's conditions: forward, reversed, reflected, reversed reflected


def window_errors(q, ref_q, frames, spans, stride, offsets) -> np.ndarray:
    """The least mean squared q error over ``offsets`` of each whole stride window of ``spans`` [W]."""
    errors = phase_lag.offset_errors(q, ref_q, frames, offsets)
    means = phase_lag.window_means(errors, spans, stride)
    return np.concatenate([m.min(axis=0) for m in means]) if means else np.zeros(0)


def clips_apart(tables, gait: int, condition: int, stride: int, offsets) -> float:
    """Aligned q RMSE of the clip (its own frames in order) against its reflection."""
    n = int(tables.num_frames[gait])
    own = np.asarray(tables.qpos[gait, condition, :n, 7:])
    other = np.asarray(tables.qpos[gait, REFLECTION[condition], :n, 7:])
    e = window_errors(own, other, np.arange(n), [(0, n)], stride, offsets)
    return round(float(np.sqrt(e.mean() / 12)), 4) if e.size else float("nan")


def probe(source: str) -> dict:
    probed = shipped.load(guidance=False, source=source, env_config=reference_tracking_config)
    tables = probed.env.tables
    groups, lengths, (q, _, _, frame, done) = protocol_rollouts(probed)
    rows = []
    for k, ((g, c), n) in enumerate(zip(groups, lengths, strict=True)):
        stride = max(round(float(tables.stride_frames[g])), 2)
        offsets = np.arange(-(stride // 2), stride - stride // 2)
        ref_own = np.asarray(tables.qpos[g, c, :n, 7:])
        ref_reflected = np.asarray(tables.qpos[g, REFLECTION[c], :n, 7:])
        columns = range(k * TRAJECTORIES, (k + 1) * TRAJECTORIES)
        alive = metrics.alive_mask(done[:n, list(columns)]).sum(axis=0).astype(int)
        own, reflected = [], []
        for j, b in enumerate(columns):
            spans = phase_lag.segments(frame[:n, b], alive[j])
            own.append(window_errors(q[:n, b], ref_own, frame[:n, b], spans, stride, offsets))
            reflected.append(window_errors(q[:n, b], ref_reflected, frame[:n, b], spans, stride, offsets))
        own, reflected = np.concatenate(own), np.concatenate(reflected)
        rows.append(
            {
                "gait": tables.gaits[g],
                "clip": "forward" if c == 0 else "reversed",
                "windows": int(own.size),
                "q_own": round(float(np.sqrt(own.mean() / 12)), 4),
                "q_reflected": round(float(np.sqrt(reflected.mean() / 12)), 4),
                "reflected_closer": round(float((reflected < own).mean()), 3),
                "clips_apart": clips_apart(tables, g, c, stride, offsets),
            }
        )
        print(source, rows[-1], flush=True)
    return {"policy": source, "iteration": probed.iteration, "rows": rows}


if __name__ == "__main__":
    write_probes(probe, __doc__)
