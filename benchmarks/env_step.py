"""Environment throughput: the full control step (physics, reference lookup, guidance, every reward,
resets) beside bare ``mjx.step`` of the same model, at several batch sizes.

    python -m benchmarks.env_step [--envs 1024 4096 8192 16384] [--steps 100] [--bank DIR]
                                  [--iterations 1] [--ls-iterations 4] [--unroll 1] [--out FILE]

Both are timed over ``--steps`` control steps inside one jitted ``lax.scan`` after a warm-up call;
bare physics is 4 substeps of ``mjx.step`` with a PD torque towards random targets (no rewards, no
reference). Prints env control steps per second and our overhead over bare physics; with ``--out``
also writes the figures as JSON. Needs the label bank (``make labels``; ``--bank``).
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import jax
import jax.numpy as jnp
from mujoco import mjx

from omnimimic_jax.core import provenance, robot
from omnimimic_jax.env import batch, config, go2, reference
from omnimimic_jax.env.state import Progress
from omnimimic_jax.labels import io
from omnimimic_jax.motion import load_motion_set


def build_env(bank_dir, iterations, ls_iterations, unroll, gaits=("trot", "pace", "canter", "pronk")):
    motion_set = load_motion_set("trot_pace_canter_pronk")
    bank = io.load_device_bank(gaits, bank_dir, robot.model_hash(), motion_set.fingerprint())
    cfg = config.EnvConfig(
        gaits=gaits,
        solver=config.SolverConfig(iterations=iterations, ls_iterations=ls_iterations, substep_unroll=unroll),
    )
    return go2.Go2Env(cfg, reference.build_reference_tables(bank))


def time_env(env, num_envs, steps, seed=0):
    key = jax.random.PRNGKey(seed)
    progress = Progress.at(100.0, 2400.0)
    params = batch.make_params(key, num_envs, env.config.domain, progress)
    reset, step = batch.batched_reset(env), batch.batched_step(env)

    @jax.jit
    def run(state, key):
        def body(carry, _):
            s, k = carry
            k, ka = jax.random.split(k)
            action = jax.random.uniform(ka, (num_envs, 12), minval=-1.0, maxval=1.0)
            s = step(params, s, action)
            return (s, k), s.nonfinite.sum()

        (state, key), nonfinite = jax.lax.scan(body, (state, key), None, length=steps)
        return state, key, nonfinite.sum()

    state = jax.jit(reset)(params, jax.random.split(key, num_envs))
    t0 = time.perf_counter()
    state, key, _ = run(state, key)  # compile, and run past the first episode starts
    jax.block_until_ready(state)
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    _, _, nonfinite = run(state, key)
    jax.block_until_ready(nonfinite)
    elapsed = time.perf_counter() - t0
    return num_envs * steps / elapsed, compile_s, int(nonfinite)


def time_bare(env, num_envs, steps, seed=0):
    model = env.model
    data0 = jax.tree.map(lambda x: jnp.broadcast_to(x, (num_envs, *x.shape)), env._data0)
    data0 = data0.replace(qpos=data0.qpos.at[:, 2].set(env.standing_height))
    default = env.default_pose
    limit = env.effort_limit

    def control_step(d, action):
        target = default + 0.25 * action

        def substep(dd, _):
            tau = jnp.clip(robot.KP * (target - dd.qpos[7:]) - robot.KD * dd.qvel[6:], -limit, limit)
            return mjx.step(model, dd.replace(ctrl=tau)), None

        return jax.lax.scan(substep, d, None, length=4, unroll=env.config.solver.substep_unroll)[0]

    @jax.jit
    def run(data, key):
        def body(carry, _):
            d, k = carry
            k, ka = jax.random.split(k)
            action = jax.random.uniform(ka, (num_envs, 12), minval=-1.0, maxval=1.0)
            return (jax.vmap(control_step)(d, action), k), None

        return jax.lax.scan(body, (data, key), None, length=steps)[0]

    key = jax.random.PRNGKey(seed)
    jax.block_until_ready(run(data0, key))  # compile
    t0 = time.perf_counter()
    jax.block_until_ready(run(data0, key))  # same inputs: no retrace
    return num_envs * steps / (time.perf_counter() - t0)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--envs", type=int, nargs="+", default=[1024, 4096, 8192, 16384], help="env counts to time"
    )
    parser.add_argument("--steps", type=int, default=100, help="control steps per timed scan")
    parser.add_argument("--bank", default=str(io.DEFAULT_DIR), help="label-bank directory")
    parser.add_argument(
        "--iterations",
        type=int,
        default=config.SolverConfig.iterations,
        help="MJX Newton iterations per physics step",
    )
    parser.add_argument(
        "--ls-iterations",
        type=int,
        default=config.SolverConfig.ls_iterations,
        help="MJX line-search iterations",
    )
    parser.add_argument("--unroll", type=int, default=1, help="unroll of the substep scan")
    parser.add_argument("--out", default=None, help="write the rows as JSON here")
    args = parser.parse_args(argv)
    commit = provenance.commit()
    device = jax.devices()[0]
    print(
        f"device {device.device_kind} ({jax.default_backend()}), jax {jax.__version__}, commit {commit}, "
        f"solver iterations {args.iterations}, ls_iterations {args.ls_iterations}, unroll {args.unroll}"
    )
    env = build_env(args.bank, args.iterations, args.ls_iterations, args.unroll)
    rows = []
    for n in args.envs:
        full, compile_s, nonfinite = time_env(env, n, args.steps)
        bare = time_bare(env, n, args.steps)
        overhead = bare / full - 1.0
        rows.append(
            {
                "envs": n,
                "env_steps_per_s": full,
                "bare_steps_per_s": bare,
                "overhead": overhead,
                "compile_s": compile_s,
                "nonfinite_resets": nonfinite,
            }
        )
        print(
            f"{n:6d} envs: full step {full:12,.0f} steps/s | bare mjx.step {bare:12,.0f} steps/s | "
            f"overhead {100 * overhead:5.1f} % | compile {compile_s:5.1f} s | non-finite resets {nonfinite}",
            flush=True,
        )
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(
                {
                    "device": device.device_kind,
                    "commit": commit,
                    "host": platform.node(),
                    "solver": [args.iterations, args.ls_iterations, args.unroll],
                    "rows": rows,
                },
                fh,
                indent=1,
            )


if __name__ == "__main__":
    main()
