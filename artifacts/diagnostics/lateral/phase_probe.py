"""python artifacts/diagnostics/lateral/phase_probe.py OUT.json POLICY [POLICY ...]

On the CPU, about 2 min a policy.

How much of a policy's reference-protocol q, h and x_ee is phase? Each policy runs the protocol's rollouts
of every gait and clip (the evaluation env following the clip's own command, 16 start frames over the
clip, one clip length; the env loops the clip at its end) and, window by window of one stride, the offset
(within half a stride) at which its joint angles best match the clip is found
(:mod:`omnimimic_jax.evaluation.phase_lag`). Per gait and clip it writes:

* ``q`` / ``x_ee`` / ``h``: the RMSEs at the frame the protocol compares with (offset 0), and ``*_aligned``
  at each window's best offset (chosen on q; x_ee and h at the same offset): what is left when the policy's
  phase is forgiven. The difference is what a policy that moved like the clip but off its clock pays;
* ``before_wrap`` / ``after_wrap``: the same split at the clip's first wrap, whose own phase jumps by
  ``reference_wrap_jump_steps`` (its cycle progress across the seam against one frame's advance);
* ``lag_s``: the mean best offset before the wrap (< 0: behind the clip), ``drift``: its median change a
  step (the policy's stride period is the clip's over 1 + drift), ``stride_period_s``: that period;
  ``wrap_lag_change_steps``: the median change of the best offset across the wrap.

It asks whether the fidelity a policy misses #43's bars by is its cadence (drift), the clip's seam
(after_wrap against before_wrap), or its motion (the aligned errors)."""

import argparse
import json

import jax
import jax.numpy as jnp
import numpy as np
import shipped

from omnimimic_jax.env import reference
from omnimimic_jax.env.state import Reference
from omnimimic_jax.evaluation import metrics, phase_lag
from omnimimic_jax.evaluation.reference_protocol import (
    DIRECTIONS,
    measured_pose,
    reference_tracking_config,
    start_frames,
)
from omnimimic_jax.evaluation.rollout import rollout

TRAJECTORIES = 16
QUANTITIES = ("q", "x_ee", "h")


def pose_record(env, state, nxt):
    return (*measured_pose(nxt), state.ref.frame, nxt.done)


def reference_quantities(tables, gait: int, condition: int) -> dict[str, np.ndarray]:
    n = int(tables.num_frames[gait])
    qpos = np.asarray(tables.qpos[gait, condition, :n])
    return {"q": qpos[:, 7:], "x_ee": np.asarray(tables.feet_heading[gait, condition, :n]), "h": qpos[:, 2]}


def wrap_jump_steps(tables, gait: int, condition: int, stride: int) -> float:
    """The clip's cycle progress across its seam (last frame to frame 0) less one frame's mean advance, in
    steps of a ``stride``-step cycle, wrapped into [-stride / 2, stride / 2)."""
    n = int(tables.num_frames[gait])
    p = np.asarray(tables.phase[gait, condition, :n], np.float64)
    advance = np.mod(np.diff(p), 1.0).mean()
    jump = np.mod(p[0] - p[-1] - advance + 0.5, 1.0) - 0.5
    return round(float(jump * stride), 2)


class Sums:
    """Squared-error sums and sample counts of each quantity, at offset 0 and aligned."""

    def __init__(self):
        self.sq = {f"{k}{s}": 0.0 for k in QUANTITIES for s in ("", "_aligned")}
        self.count = dict.fromkeys(QUANTITIES, 0)

    def add(self, errors: dict, zero: int, best: int, a: int, b: int, width: dict):
        for k, e in errors.items():
            self.sq[k] += float(e[zero, a:b].sum())
            self.sq[f"{k}_aligned"] += float(e[best, a:b].sum())
            self.count[k] += (b - a) * width[k]

    def rmse(self) -> dict:
        return {
            name: round(float(np.sqrt(v / self.count[name.removesuffix("_aligned")])), 4)
            if self.count[name.removesuffix("_aligned")]
            else float("nan")
            for name, v in self.sq.items()
        }


def group_row(env, data, columns, gait: int, condition: int) -> dict:
    """One gait and clip's row from the recorded (q, h, feet, frame, done) of its trajectories."""
    q, h, feet, frame, done = data
    tables, dt = env.tables, env.config.control_dt
    period_s = reference.stride_periods(tables, dt)[tables.gaits[gait]]
    stride = max(round(float(tables.stride_frames[gait])), 2)
    offsets = np.arange(-(stride // 2), stride - stride // 2)
    zero = int(np.flatnonzero(offsets == 0)[0])
    ref = reference_quantities(tables, gait, condition)
    x = {"q": q, "x_ee": feet, "h": h[..., None]}
    ref["h"] = ref["h"][:, None]
    width = {k: int(np.prod(ref[k].shape[1:])) for k in QUANTITIES}
    sums = {"all": Sums(), "before_wrap": Sums(), "after_wrap": Sums()}
    first_lags, drifts, wrap_changes = [], [], []
    alive = metrics.alive_mask(done[:, columns]).sum(axis=0).astype(int)
    for j, b in enumerate(columns):
        spans = phase_lag.segments(frame[:, b], alive[j])
        errors = {k: phase_lag.offset_errors(x[k][:, b], ref[k], frame[:, b], offsets) for k in QUANTITIES}
        lags = phase_lag.window_lags(errors["q"], spans, stride)
        for s, ((a, _), span_lags) in enumerate(zip(spans, lags, strict=True)):
            for w, best in enumerate(span_lags):
                lo, hi = a + w * stride, a + (w + 1) * stride
                for key in ("all", "before_wrap" if s == 0 else "after_wrap"):
                    sums[key].add(errors, zero, int(best), lo, hi, width)
        if lags and lags[0].size:
            first_lags.extend(offsets[lags[0]].tolist())
            drifts.append(phase_lag.drift_rate(offsets[lags[0]], stride, stride))
        if len(lags) > 1 and lags[0].size and lags[1].size:
            change = offsets[lags[1][0]] - offsets[lags[0][-1]]
            wrap_changes.append(float(np.mod(change + stride / 2, stride) - stride / 2))
    drift = float(np.nanmedian(drifts)) if np.isfinite(drifts).any() else float("nan")
    return {
        "gait": tables.gaits[gait],
        "clip": "forward" if condition == 0 else "reversed",
        "stride_steps": stride,
        "alive_fraction": round(float(alive.mean() / frame.shape[0]), 3),
        **{
            f"{key}_{name}" if key != "all" else name: v
            for key, s in sums.items()
            for name, v in s.rmse().items()
        },
        "lag_s": round(float(np.mean(first_lags)) * dt, 4) if first_lags else float("nan"),
        "abs_lag_s": round(float(np.mean(np.abs(first_lags))) * dt, 4) if first_lags else float("nan"),
        "drift": round(drift, 4),
        "clip_stride_period_s": round(period_s, 3),
        "stride_period_s": round(period_s / (1.0 + drift), 3) if np.isfinite(drift) else float("nan"),
        "wrap_lag_change_steps": round(float(np.median(wrap_changes)), 2) if wrap_changes else float("nan"),
        "reference_wrap_jump_steps": wrap_jump_steps(tables, gait, condition, stride),
    }


def protocol_rollouts(probed) -> tuple[list, list[int], list[np.ndarray]]:
    """The reference protocol's rollouts of ``probed`` (``shipped.load`` with the protocol's env): the
    groups (gait index, condition) of every gait's forward and reversed clip, each clip's length (the
    steps its group is scored over) and :func:`pose_record`'s (q, h, feet, frame, done) [T, B, ...],
    group k's trajectories in columns k * TRAJECTORIES onward."""
    env = probed.env
    groups = [(g, c) for g in range(len(probed.env_config.gaits)) for c in DIRECTIONS.values()]
    lengths = [int(env.tables.num_frames[g]) for g, _ in groups]
    start = np.concatenate([start_frames(n, TRAJECTORIES) for n in lengths])
    refs = Reference(
        gait=jnp.asarray(np.repeat([g for g, _ in groups], TRAJECTORIES), jnp.int32),
        condition=jnp.asarray(np.repeat([c for _, c in groups], TRAJECTORIES), jnp.int32),
        frame=jnp.asarray(start, jnp.int32),
    )
    data = jax.device_get(
        rollout(env, probed.actor, refs, jnp.zeros((len(start), 3)), max(lengths), record=pose_record)
    )
    return groups, lengths, [np.asarray(a) for a in data]


def probe(source: str) -> dict:
    probed = shipped.load(guidance=False, source=source, env_config=reference_tracking_config)
    env = probed.env
    groups, lengths, data = protocol_rollouts(probed)
    rows = []
    for k, ((g, c), n) in enumerate(zip(groups, lengths, strict=True)):
        columns = list(range(k * TRAJECTORIES, (k + 1) * TRAJECTORIES))
        clipped = [a[:n] for a in data]
        rows.append({"policy": source, **group_row(env, clipped, columns, g, c)})
        print(rows[-1], flush=True)
    names = [f"{k}{s}" for k in QUANTITIES for s in ("", "_aligned")]
    mean = {
        name: round(
            metrics.mean_directions_then_gaits(
                {g: {r["clip"]: r[name] for r in rows if r["gait"] == g} for g in probed.env_config.gaits}
            ),
            4,
        )
        for name in names
    }
    return {"policy": source, "iteration": probed.iteration, "mean": mean, "rows": rows}


def write_probes(probe_one, description: str) -> None:
    """The probes' command line, ``OUT.json POLICY [POLICY ...]``: ``probe_one(policy)`` of each policy,
    written to OUT.json with the trajectories per group (this probe's and reflection_probe's)."""
    parser = argparse.ArgumentParser(description=description.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("policies", nargs="+")
    args = parser.parse_args()
    results = [probe_one(source) for source in args.policies]
    with open(args.out, "w") as fh:
        json.dump({"trajectories": TRAJECTORIES, "policies": results}, fh, indent=1)


if __name__ == "__main__":
    write_probes(probe, __doc__)
