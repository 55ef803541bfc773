"""XLA's compiled cost of the PPO update, one run against K variants as one program (issue #44).

    python -m benchmarks.compiled_cost [--envs 4096] [--sweep 2 4] [--experiment NAME] [--out FILE]
                                     [--phase update] [--by-kind N] [--set key=value ...]

A sweep's update costs more than K solo updates on an H100 (``benchmarks/RESULTS.md``). This asks
the compiler whether the vmapped program does more work, or the same work less efficiently: each
phase is lowered and compiled, never run, on abstract arrays of the full size (``jax.eval_shape``),
so it runs on the CPU as well as on the GPU (each backend compiles its own program: CPU numbers
describe the traced computation, GPU numbers also the GPU's fusion). Per row, XLA's ``flops`` and
``bytes accessed`` (``Compiled.cost_analysis()``) and their ratio per variant to the single run's:
1.00 means a variant does exactly a solo run's work. XLA counts a loop's body once (the update's
epochs x minibatches scan counts as one minibatch step) and both branches of a ``lax.cond``, so the
ratios compare like with like, the absolute numbers are per loop step. The sweep's variants are
``benchmarks.train_throughput.sweep_configs`` (the prior decay spread), with the settings they share
unbatched (``shared``) and, with ``--all-batched``, every setting batched as well. Each row also holds
the optimized program's bytes by instruction kind (``benchmarks.hlo_bytes``: which kernels move the
memory); ``--by-kind N`` prints, per K, the N kinds whose bytes exceed K x the single run's the most.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax

from benchmarks import excess, hlo_bytes, program_header
from benchmarks.train_throughput import PHASE_BATCHED_ARGS, phase_functions, sweep_configs
from experiments import cli, configs
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.experiment.run import build_trainer
from omnimimic_jax.learn.stacked import StackedTrainer

PHASES = ("update", "advantage", "shuffles")


def compiled_cost(fn, *args) -> dict:
    """``flops`` and ``bytes`` of ``jax.jit(fn)`` compiled for ``args`` (arrays or ShapeDtypeStructs),
    and the seconds the lowering and compile took."""
    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    seconds = time.perf_counter() - t0
    analysis = compiled.cost_analysis()
    analysis = analysis[0] if isinstance(analysis, list) else analysis  # a list on older JAX
    return {
        "flops": float(analysis["flops"]),
        "bytes": float(analysis["bytes accessed"]),
        "compile_s": seconds,
        "bytes_by_kind": hlo_bytes.bytes_by_kind(compiled.as_text()),
    }


def excess_by_kind(row: dict, one: dict, k: int) -> list[tuple[str, int, int, int]]:
    """``(kind, bytes of the K-variant program, K x the single run's, count)`` per instruction kind,
    largest excess first (a kind the single run lacks counts 0 there)."""

    def bytes_of(r):
        return {kind: t["bytes"] for kind, t in r["bytes_by_kind"].items()}

    counts = {kind: t["count"] for kind, t in row["bytes_by_kind"].items()}
    return [
        (kind, mine, solo, counts.get(kind, 0))
        for kind, mine, solo in excess(bytes_of(row), bytes_of(one), k)
    ]


def phase_inputs(phase: str, functions: dict, state, run):
    """Abstract inputs of ``phase`` (``state``, ``run`` abstract or concrete): the samples come from
    the rollout and advantage phases of ``functions`` (one policy's, or mapped over a policy axis)
    evaluated on shapes only."""
    traj = jax.eval_shape(functions["rollout"], state, run)
    if phase == "advantage":
        return state, traj, run
    samples = jax.eval_shape(functions["advantage"], state, traj, run)
    return (state, samples, run) if phase == "update" else (samples, run)


def single_cost(cfg, phase: str) -> dict:
    trainer = build_trainer(cfg)
    functions = phase_functions(trainer)
    state = jax.eval_shape(lambda: trainer.init(jax.random.PRNGKey(cfg.seed)))
    run = trainer.run_params()
    return compiled_cost(functions[phase], *phase_inputs(phase, functions, state, run))


def sweep_cost(cfgs: list, phase: str, share_common: bool = True) -> dict:
    trainers = [build_trainer(cfg) for cfg in cfgs]
    program = StackedTrainer(trainers, share_common_settings=share_common)
    functions = {
        name: program.over_policies(fn, PHASE_BATCHED_ARGS[name])
        for name, fn in phase_functions(program.base).items()
    }
    keys = [jax.random.PRNGKey(c.seed) for c in cfgs]
    state = jax.eval_shape(lambda: program.stack([t.init(k) for t, k in zip(trainers, keys, strict=True)]))
    inputs = phase_inputs(phase, functions, state, program.run_params)
    return compiled_cost(functions[phase], *inputs)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=4096, help="envs of the run and of each variant")
    parser.add_argument("--sweep", type=int, nargs="+", default=[2, 4], metavar="K", help="variant counts")
    parser.add_argument("--phase", choices=PHASES, default="update", help="which phase to compile")
    parser.add_argument(
        "--all-batched", action="store_true", help="also each K with every setting batched, shared ones too"
    )
    parser.add_argument("--experiment", default="trot_pace_canter_pronk", choices=sorted(configs.EXPERIMENTS))
    parser.add_argument(
        "--by-kind", type=int, default=0, metavar="N", help="print the N kinds of most excess bytes"
    )
    parser.add_argument("--out", type=Path, help="write the rows as JSON here")
    cli.add_config_options(parser, "the compiled runs")
    args = parser.parse_args(argv)
    result = {
        **program_header(args.experiment, args.set),
        "phase": args.phase,
        "envs": args.envs,
        "rows": [],
    }
    device = result["device"]
    print(f"{args.phase} of {args.experiment}, {args.envs} envs a run, compiled for {device}", flush=True)
    cfg = configs.requested(args.experiment, args.set, num_envs=args.envs, bank_dir=args.bank)
    one = single_cost(cfg, args.phase)
    result["rows"].append({"variants": 1, **one})

    def report(row):
        print(
            f"K = {row['variants']}{' (all batched)' if row.get('settings') == 'all batched' else ''}: "
            f"{row['flops'] / 1e9:9.2f} GFLOP, {row['bytes'] / 1e9:7.3f} GB; per variant over one run: "
            f"flops {row.get('flops_per_variant_over_one', 1.0):.4f}, bytes "
            f"{row.get('bytes_per_variant_over_one', 1.0):.4f} (compile {row['compile_s']:.0f} s)",
            flush=True,
        )
        k = row["variants"]
        for kind, mine, solo, count in excess_by_kind(row, one, k)[: args.by_kind if k > 1 else 0]:
            print(
                f"    {kind:40s} {mine / 1e9:8.3f} GB against {k} x one run {solo / 1e9:8.3f} GB"
                f" ({count} instructions)"
            )
        if args.out:
            write_atomic(args.out, lambda fh: fh.write(json.dumps(result, indent=1).encode()))

    report(result["rows"][0])
    for k in args.sweep:
        variants = sweep_configs(args.experiment, k, args.envs, args.bank, args.set)
        for share in (True, False) if args.all_batched else (True,):
            row = {"variants": k, "settings": "shared" if share else "all batched"}
            row |= sweep_cost(variants, args.phase, share_common=share)
            row["flops_per_variant_over_one"] = row["flops"] / (k * one["flops"])
            row["bytes_per_variant_over_one"] = row["bytes"] / (k * one["bytes"])
            result["rows"].append(row)
            report(row)
    return result


if __name__ == "__main__":
    main()
