"""python artifacts/diagnostics/fig7_qualitative/amp_velocity_probe.py OUT.json AMP_RUN [POLICY] (CPU, 70 s).

Does AMP's discriminator score a velocity off the clips' own as less reference-like, whatever the gait
looks like? AMP_RUN is an ``amp_baseline`` run directory (its ``portable.npz`` holds the discriminator D and
its feature standardization); POLICY an export (default: the shipped full method) whose trot walks where
AMP's does not. The style reward r^S = max(0, 1 - (D - 1)^2 / 4) of trot transitions (gait code trot):

* ``reference``: every transition of the trot clip, forward and time-reversed (what D was trained to
  call 1), and the same transitions with only the base-velocity features moved (the base's linear
  velocity in its frame by dvx / dvy m/s, its yaw rate by dwz rad/s; the joints, feet and attitude
  stay the clip's): what the velocity entries alone cost.
* ``policy``: POLICY's trot from standing in the evaluation env (nominal, no guidance) for commands at
  the clip's speed and off it (steps 50-300, 4 starts each): real, physically consistent transitions
  at each velocity.
* ``amp_policy``: AMP's own trot (its export in AMP_RUN/policy) for the same commands.
"""

import json
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "lateral"))
import shipped

from omnimimic_jax.core.observation import ANG_VEL_OBS_SCALE, MOTION_FEATURE_TERMS, term_slice
from omnimimic_jax.env.state import Reference
from omnimimic_jax.evaluation.rollout import rollout
from omnimimic_jax.learn import amp
from omnimimic_jax.learn.checkpoint import PORTABLE_FILE

LIN_VEL = term_slice("base_lin_vel", MOTION_FEATURE_TERMS)  # m/s, base frame
YAW_RATE = term_slice("base_ang_vel", MOTION_FEATURE_TERMS).start + 2  # rad/s x ANG_VEL_OBS_SCALE
SHIFTS = {  # (dvx, dvy, dwz) of the reference transitions' base-velocity features
    "as recorded": (0.0, 0.0, 0.0),
    "vy +0.5 m/s": (0.0, 0.5, 0.0),
    "vy +1 m/s": (0.0, 1.0, 0.0),
    "wz +0.5 rad/s": (0.0, 0.0, 0.5),
    "wz +1 rad/s": (0.0, 0.0, 1.0),
    "vx -0.8 m/s": (-0.8, 0.0, 0.0),  # the forward clip to standing, the reversed one to -1.6 m/s
}
COMMANDS = {
    "(+0.8, 0, 0): the forward clip's speed": (0.8, 0.0, 0.0),
    "(-0.8, 0, 0): the reversed clip's": (-0.8, 0.0, 0.0),
    "(0, +1, 0): sideways": (0.0, 1.0, 0.0),
    "(0, -1, 0): sideways": (0.0, -1.0, 0.0),
    "(+0.5, 0, +1): turning": (0.5, 0.0, 1.0),
    "(0, 0, 0): standing": (0.0, 0.0, 0.0),
}
STARTS, STEPS, SETTLE = (0, 20, 40, 60), 300, 50


def discriminator(run_dir: Path, reference: amp.ReferenceTransitions):
    """r^S(s, s', gait index) as training scores it (:meth:`amp.AMP.scores`), with D's parameters and
    standardization from the run's portable state."""
    with np.load(run_dir / PORTABLE_FILE) as z:
        layers = sorted({k.split("['")[2].rstrip("']") for k in z.files if k.startswith(".amp.params")})
        params = {
            "params": {
                layer: {
                    p: jnp.asarray(z[f".amp.params['params']['{layer}']['{p}']"]) for p in ("bias", "kernel")
                }
                for layer in layers
            }
        }
        mean, std = jnp.asarray(z[".amp.feature_mean"]), jnp.asarray(z[".amp.feature_std"])
    hidden = tuple(int(params["params"][layer]["kernel"].shape[1]) for layer in layers[:-1])
    scorer = amp.AMP(amp.AMPConfig(hidden=hidden), reference, rollout_size=1)
    state = amp.AMPState(params=params, opt_state=None, feature_mean=mean, feature_std=std, buffer=None)

    def style(s, s_next, gait_code):
        code = jnp.broadcast_to(jnp.eye(4)[gait_code], (*s.shape[:-1], 4))
        return np.asarray(amp.style_reward(scorer.scores(state, s, s_next, code)))

    return style


def shifted(features, dvx, dvy, dwz):
    out = features.at[..., LIN_VEL.start].add(dvx).at[..., LIN_VEL.start + 1].add(dvy)
    return out.at[..., YAW_RATE].add(dwz * ANG_VEL_OBS_SCALE)


def stats(r):
    r = np.asarray(r).ravel()
    return {"mean": round(float(r.mean()), 4), "p10": round(float(np.percentile(r, 10)), 4), "n": int(r.size)}


def policy_scores(source, style, gait="trot"):
    probed = shipped.load(guidance=False, source=source)
    env, ev = probed.env, probed.env_config
    g = ev.gaits.index(gait)
    names, cmds = list(COMMANDS), np.repeat(np.array(list(COMMANDS.values()), np.float32), len(STARTS), 0)
    n = len(cmds)
    refs = Reference(
        gait=jnp.full(n, g, jnp.int32),
        condition=jnp.zeros(n, jnp.int32),
        frame=jnp.asarray(np.tile(STARTS, len(names)), jnp.int32),
    )

    def record(env, state, nxt):
        return nxt.motion_transition, nxt.base_velocity, nxt.done

    trans, vel, done = rollout(env, probed.actor, refs, jnp.asarray(cmds), STEPS, record=record)
    trans, vel, done = np.asarray(trans[SETTLE:]), np.asarray(vel[SETTLE:]), np.asarray(done[SETTLE:])
    r = style(jnp.asarray(trans[..., 0, :]), jnp.asarray(trans[..., 1, :]), g)  # [T, B]
    out = {}
    for k, name in enumerate(names):
        cols = slice(k * len(STARTS), (k + 1) * len(STARTS))
        alive = np.cumsum(done[:, cols], axis=0) == 0
        out[name] = stats(r[:, cols][alive]) | {
            "mean_velocity": np.round(vel[:, cols][alive].astype(np.float64).mean(axis=0), 3).tolist(),
            "fell": int((~alive[-1]).sum()),
        }
    return out


def main(out_path, amp_run, source=shipped.SOURCE):
    amp_run = Path(amp_run)
    probed = shipped.load(guidance=False, source=amp_run / "policy")
    ev, env = probed.env_config, probed.env
    g = ev.gaits.index("trot")
    ref = amp.reference_transitions(env.tables, ev.episode.conditions)
    style = discriminator(amp_run, ref)
    n = int(ref.num_frames[g])
    reference = {}
    for condition in (0, 1):
        s, s_next = ref.features[g, condition, : n - 1], ref.features[g, condition, 1:n]
        label = ("forward", "reversed")[condition]
        reference[label] = {
            shift: stats(style(shifted(s, *d), shifted(s_next, *d), g)) for shift, d in SHIFTS.items()
        }
    result = {
        "amp_run": str(amp_run),
        "amp_iteration": probed.iteration,
        "policy": str(source),
        "reference": reference,
        "policy_trot": policy_scores(source, style),
        "amp_policy_trot": policy_scores(amp_run / "policy", style),
    }
    Path(out_path).write_text(json.dumps(result, indent=1))
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main(*sys.argv[1:])
