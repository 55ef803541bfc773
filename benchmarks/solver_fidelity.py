"""Physical fidelity of MJX solver settings: foot contact forces and states after one control step,
against MuJoCo C with its default (converged) solver, from the same reference states and torques.

    python -m benchmarks.solver_fidelity [--bank DIR] [--states 64] [--settings 1,4 4,8]

For each setting (iterations, ls_iterations) MJX runs 4 substeps of a PD law toward the reference
joints (Kp 20, Kd 0.5 plus APEX's prior Kp (q_ref - q)) from reference states of every gait and
condition; MuJoCo C runs the same from the same states with iterations 100, ls_iterations 50.
Prints the RMSE of the final-substep foot forces (N) and of qpos / qvel after the step.
"""

from __future__ import annotations

import argparse

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx
from mujoco.mjx._src import support

from omnimimic_jax.core import robot
from omnimimic_jax.labels import io
from omnimimic_jax.motion import load_motion_set


def torques(qpos, qvel, q_ref):
    q, qd = qpos[7:], qvel[6:]
    tau = robot.KP * (q_ref - q) - robot.KD * qd + robot.KP * (q_ref - q)
    return np.clip(tau, -robot.EFFORT_LIMIT, robot.EFFORT_LIMIT)


def c_step(m, qpos, qvel, q_ref):
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = qpos, qvel
    for _ in range(robot.SUBSTEPS):
        mujoco.mj_forward(m, d)
        d.ctrl[:] = torques(d.qpos, d.qvel, q_ref)
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)  # contact forces of the final state's constraint solve
    forces = np.zeros((4, 3))
    feet = [m.geom(s).id for s in robot.FOOT_SITES]
    for i in range(d.ncon):
        r = np.zeros(6)
        mujoco.mj_contactForce(m, d, i, r)
        forces[feet.index(d.contact[i].geom[1])] = r[:3] @ d.contact[i].frame.reshape(3, 3)
    return d.qpos.copy(), d.qvel.copy(), forces


def mjx_step_fn(m):
    mx = mjx.put_model(m)
    d0 = mjx.make_data(mx)
    feet = [m.geom(s).id for s in robot.FOOT_SITES]
    dd = mujoco.MjData(m)
    mujoco.mj_forward(m, dd)
    geoms = np.asarray(mjx.put_data(m, dd)._impl.contact.geom)
    slots = [int(np.flatnonzero(geoms[:, 1] == g)[0]) for g in feet]
    limit = jnp.asarray(robot.EFFORT_LIMIT)

    def one(qpos, qvel, q_ref):
        d = d0.replace(qpos=qpos, qvel=qvel)

        def sub(d, _):
            q, qd = d.qpos[7:], d.qvel[6:]
            tau = jnp.clip(2 * robot.KP * (q_ref - q) - robot.KD * qd, -limit, limit)
            return mjx.step(mx, d.replace(ctrl=tau)), None

        d = jax.lax.scan(sub, d, None, length=robot.SUBSTEPS)[0]
        d = mjx.forward(mx, d)
        forces = jnp.stack([support.contact_force(mx, d, s, to_world_frame=True)[:3] for s in slots])
        return d.qpos, d.qvel, forces

    return jax.jit(jax.vmap(one))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--bank", default=str(io.DEFAULT_DIR), help="label-bank directory of the reference states"
    )
    parser.add_argument("--states", type=int, default=64, help="reference states compared")
    parser.add_argument(
        "--settings",
        nargs="+",
        default=["1,4", "4,8"],
        help="MJX solver settings 'ITERATIONS,LS_ITERATIONS' to compare",
    )
    args = parser.parse_args(argv)
    fp = load_motion_set("trot_pace_canter_pronk").fingerprint()
    bank = io.load_device_bank(("trot", "pace", "canter", "pronk"), args.bank, robot.model_hash(), fp)
    rng = np.random.default_rng(0)
    g = rng.integers(0, 4, args.states)
    c = rng.integers(0, 4, args.states)
    f = rng.integers(0, 399, args.states)
    qpos = np.asarray(bank.frames.qpos, dtype=np.float64)[g, c, f]
    qvel = np.asarray(bank.frames.qvel, dtype=np.float64)[g, c, f]
    q_ref = np.asarray(bank.frames.qpos, dtype=np.float64)[g, c, np.minimum(f + 1, 399)][:, 7:]

    m_c = mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
    m_c.opt.iterations, m_c.opt.ls_iterations = 100, 50
    ref = [c_step(m_c, qpos[i], qvel[i], q_ref[i]) for i in range(args.states)]
    ref_qpos, ref_qvel, ref_f = (np.stack(x) for x in zip(*ref, strict=True))
    print(
        f"{args.states} reference states; MuJoCo C (iterations 100, ls 50): mean |f| "
        f"{np.linalg.norm(ref_f, axis=-1).mean():.1f} N"
    )
    for setting in args.settings:
        it, ls = (int(x) for x in setting.split(","))
        m = mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
        m.opt.iterations, m.opt.ls_iterations = it, ls
        out = mjx_step_fn(m)(
            jnp.asarray(qpos, jnp.float32), jnp.asarray(qvel, jnp.float32), jnp.asarray(q_ref, jnp.float32)
        )
        qp, qv, fo = (np.asarray(x, dtype=np.float64) for x in out)
        finite = np.isfinite(qp).all(1) & np.isfinite(qv).all(1)
        f_rmse = np.sqrt(np.mean(np.sum((fo - ref_f)[finite] ** 2, axis=-1)))
        fz_rmse = np.sqrt(np.mean(((fo - ref_f)[finite, :, 2]) ** 2))
        print(
            f"MJX iterations {it}, ls_iterations {ls}: foot force RMSE {f_rmse:.2f} N (f_z {fz_rmse:.2f} N), "
            f"qpos RMSE {np.sqrt(np.mean((qp - ref_qpos)[finite] ** 2)):.2e}, "
            f"qvel RMSE {np.sqrt(np.mean((qv - ref_qvel)[finite] ** 2)):.3f}, "
            f"non-finite {int((~finite).sum())}"
        )


if __name__ == "__main__":
    main()
