"""Where an iteration's device time goes: every kernel of one run's compiled iteration and of K variants'
as one program, timed under JAX's profiler, by phase and by kind (issue #44).

    python -m benchmarks.kernel_time [--envs 4096] [--sweep 4] [--iterations 3] [--experiment NAME]
                                     [--top 12] [--out FILE] [--bank DIR] [--set key=value ...]

``benchmarks.compiled_cost`` says what the compiler plans (flops and bytes per instruction); this says
what the device spent. Each program (one run's ``Trainer.iteration``, then K variants of
``train_throughput.sweep_configs`` mapped over the policy axis as ``StackedTrainer`` maps them) is
compiled once, run once, then run ``--iterations`` times under ``jax.profiler.trace``. Every kernel the
trace holds is attributed to the HLO instruction that launched it (the event's ``hlo_op``, or a kernel
named after its fusion), and through the optimized HLO text (``benchmarks.hlo_bytes``) to its kind
(``fusion:kLoop``, ``custom-call:__cublas$gemm``, ...), its phase (the iteration's named scopes:
rollout, advantage, update; ``other`` for the bookkeeping between them) and the JAX primitive it came
from. Per program: wall time and kernel time per iteration (their difference is time the device sat
idle: launches and host work), the times by phase and by kind, and the ``--top`` instructions. For
each K, the phases and kinds whose time exceeds K x the single run's the most: where a variant costs
more than a solo run. On the CPU the same trace holds the thunks the CPU backend ran (the tests use
it); the figures that matter come from the GPU.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import re
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import jax

from benchmarks import excess, hlo_bytes, program_header
from benchmarks.train_throughput import stacked_program, sweep_configs
from experiments import cli, configs
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.experiment.run import build_trainer

PHASES = ("rollout", "amp", "advantage", "update")
_PHASE = re.compile(r"\b(" + "|".join(PHASES) + r")\b")
_CONTROL_FLOW = re.compile(r"^\s*(?:ROOT\s+)?%?([\w.\-]+)\s*=.*?\s(?:while|conditional|call)\(", re.MULTILINE)
# A GPU command buffer (a CUDA graph of many kernels) is one trace event named after the buffer, which no
# instruction, phase or kind can be read from.
COMMAND_BUFFER = "command-buffer"
_COMMAND_BUFFER = re.compile(r"^command_buffer_\d+$")
_COMMAND_BUFFER_FLAG = "--xla_gpu_enable_command_buffer"


def without_command_buffers(xla_flags: str) -> str:
    """``XLA_FLAGS`` with XLA's GPU command buffers off (``--xla_gpu_enable_command_buffer=``), so that
    every kernel is traced under its own instruction: on one H200 at a819bee, with them on, 75 % of one
    run's kernel time sat in ``command_buffer_N`` events. A caller's own setting of the flag is kept."""
    if _COMMAND_BUFFER_FLAG in xla_flags:
        return xla_flags
    return f"{xla_flags} {_COMMAND_BUFFER_FLAG}=".strip()


def op_seconds(xspace_path: str) -> dict[str, float]:
    """Seconds per HLO instruction over the whole trace at ``xspace_path`` (an ``.xplane.pb``): the
    kernels of the device planes (``/device:...``), each under its event's ``hlo_op`` or, without one,
    its own kernel name; where no device plane has a kernel (the CPU backend) the host threads'
    events that carry an ``hlo_op``."""
    from jax.profiler import ProfileData

    data = ProfileData.from_file(xspace_path)
    device, host = defaultdict(float), defaultdict(float)
    for plane in data.planes:
        on_device = plane.name.startswith("/device:")
        if not on_device and not plane.name.startswith("/host:CPU"):
            continue
        for line in plane.lines:
            # a device plane's derived lines (XLA Ops, XLA Modules, ...) repeat its streams' kernels
            if on_device and not line.name.startswith("Stream"):
                continue
            for event in line.events:
                stats = dict(event.stats)
                if on_device:
                    device[str(stats.get("hlo_op") or event.name)] += event.duration_ns * 1e-9
                elif "hlo_op" in stats:
                    host[str(stats["hlo_op"])] += event.duration_ns * 1e-9
    return dict(device or host)


def _normalized(name: str) -> str:
    # a fusion's kernel is named after it with '.' and '-' as '_' ("loop_add_fusion.3" -> "loop_add_fusion_3")
    return re.sub(r"[.\-]", "_", name)


def attribute(seconds: dict[str, float], hlo_text: str, iterations: int) -> list[dict]:
    """One row per traced instruction but loops and branches, largest first: ``name``, ``seconds`` per
    iteration, ``kind`` (``hlo_bytes``'s; ``kernel`` for a kernel no instruction of ``hlo_text`` names),
    ``phase`` (the first of :data:`PHASES` in its JAX op name, else ``other``) and ``primitive`` (the op
    name's last part). A GPU command buffer's event is kind and phase :data:`COMMAND_BUFFER`: time that
    stays unattributed."""
    by_name = {}
    for ins in hlo_bytes.instructions(hlo_text):
        by_name[ins.name] = ins
        by_name.setdefault(_normalized(ins.name), ins)
    # A loop or branch is no kernel: the CPU's trace times it around the kernels of its body, counted apart.
    control = set(_CONTROL_FLOW.findall(hlo_text))
    rows = []
    for name, total in seconds.items():
        if name in control:
            continue
        ins = by_name.get(name) or by_name.get(_normalized(name))
        op_name = ins.op_name if ins else ""
        phase = _PHASE.search(op_name)
        buffer = ins is None and _COMMAND_BUFFER.match(name) is not None
        rows.append(
            {
                "name": name,
                "seconds": total / iterations,
                "kind": COMMAND_BUFFER if buffer else ins.kind if ins else "kernel",
                "phase": COMMAND_BUFFER if buffer else phase.group(1) if phase else "other",
                "primitive": op_name.rsplit("/", 1)[-1] if op_name else "",
                "op_name": op_name,
            }
        )
    return sorted(rows, key=lambda r: -r["seconds"])


def totals(rows: list[dict], key: str) -> dict[str, float]:
    """Seconds per iteration summed over ``rows`` by ``key`` (``phase``, ``kind`` or ``primitive``),
    largest first."""
    out: dict[str, float] = defaultdict(float)
    for r in rows:
        out[r[key]] += r["seconds"]
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def profile(fn, state, run, iterations: int, top: int) -> dict:
    """``fn(state, run) -> (state, metrics)`` compiled (``state`` donated), run once, then ``iterations``
    times under the profiler: wall and kernel seconds per iteration, the times by phase, kind and
    primitive, and the ``top`` instructions."""
    t0 = time.perf_counter()
    compiled = jax.jit(fn, donate_argnums=0).lower(state, run).compile()
    compile_s = time.perf_counter() - t0
    state, metrics = compiled(state, run)
    jax.block_until_ready(metrics)
    with tempfile.TemporaryDirectory() as trace_dir:
        with jax.profiler.trace(trace_dir):
            t0 = time.perf_counter()
            for _ in range(iterations):
                state, metrics = compiled(state, run)
            jax.block_until_ready(metrics)
            wall = (time.perf_counter() - t0) / iterations
        (path,) = glob.glob(f"{trace_dir}/**/*.xplane.pb", recursive=True)
        rows = attribute(op_seconds(path), compiled.as_text(), iterations)
    return {
        "compile_s": compile_s,
        "wall_s": wall,
        "kernel_s": sum(r["seconds"] for r in rows),
        "kernels": len(rows),
        "by_phase": totals(rows, "phase"),
        "by_kind": totals(rows, "kind"),
        "by_primitive": totals(rows, "primitive"),
        "top": rows[:top],
    }


def single(cfg, iterations: int, top: int) -> dict:
    trainer = build_trainer(cfg)
    state = trainer.init(jax.random.PRNGKey(cfg.seed))
    return profile(trainer.iteration, state, jax.device_put(trainer.run_params()), iterations, top)


def sweep(cfgs: list, iterations: int, top: int) -> dict:
    program, state = stacked_program(cfgs)
    fn = program.over_policies(program.base.iteration)
    return profile(fn, state, program.run_params, iterations, top)


def _print_row(row: dict, one: dict | None, shown: int) -> None:
    k = row["variants"]
    head = f"K = {k}" if k > 1 else "one run"
    over = f" = {row['wall_s'] / one['wall_s']:.2f} x one run" if one else ""
    print(
        f"{head}: wall {row['wall_s'] * 1e3:.1f} ms an iteration{over}, kernels {row['kernel_s'] * 1e3:.1f}"
        f" ms ({row['kernels']} instructions), idle {max(row['wall_s'] - row['kernel_s'], 0) * 1e3:.1f} ms"
        f" | compile {row['compile_s']:.0f} s",
        flush=True,
    )
    print("    by phase: " + ", ".join(f"{p} {s * 1e3:.1f}" for p, s in row["by_phase"].items()) + " ms")
    if COMMAND_BUFFER in row["by_phase"]:
        print(
            f"    {row['by_phase'][COMMAND_BUFFER] * 1e3:.1f} ms ran in GPU command buffers, unattributed:"
            f" run with {_COMMAND_BUFFER_FLAG}= in XLA_FLAGS before the device starts"
        )
    if one is None:
        for r in row["top"][:shown]:
            print(f"    {r['seconds'] * 1e3:8.2f} ms  {r['phase']:9s} {r['kind']:32s} {r['name']}")
        return
    for key in ("by_phase", "by_kind"):
        for name, mine, solo in excess(row[key], one[key], k)[:shown]:
            print(f"    {name:40s} {mine * 1e3:8.2f} ms against {k} x one run {solo * 1e3:8.2f} ms")


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=4096, help="envs of the run and of each variant")
    parser.add_argument("--sweep", type=int, nargs="*", default=[4], metavar="K", help="variant counts")
    parser.add_argument("--iterations", type=int, default=3, help="traced iterations of each program")
    parser.add_argument("--experiment", default="trot_pace_canter_pronk", choices=sorted(configs.EXPERIMENTS))
    parser.add_argument("--top", type=int, default=12, help="instructions kept (and groups printed) per row")
    parser.add_argument("--out", type=Path, help="write the rows as JSON here (after each row)")
    parser.add_argument(
        "--keep-command-buffers",
        action="store_true",
        help="leave XLA's GPU command buffers on (their kernels are then traced as one unattributed event)",
    )
    cli.add_config_options(parser, "the profiled runs")
    args = parser.parse_args(argv)
    if not args.keep_command_buffers:
        # XLA reads its flags when the device first starts: in `python -m benchmarks.kernel_time`, below.
        os.environ["XLA_FLAGS"] = without_command_buffers(os.environ.get("XLA_FLAGS", ""))
    result = {
        **program_header(args.experiment, args.set),
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
        "envs": args.envs,
        "iterations": args.iterations,
        "rows": [],
    }
    device = result["device"]
    print(f"{args.experiment}, {args.envs} envs a run, {args.iterations} traced iterations on {device}")

    def save():
        if args.out:
            write_atomic(args.out, lambda fh: fh.write(json.dumps(result, indent=1).encode()))

    cfg = configs.requested(args.experiment, args.set, num_envs=args.envs, bank_dir=args.bank)
    one = {"variants": 1, **single(cfg, args.iterations, args.top)}
    result["rows"].append(one)
    save()
    _print_row(one, None, args.top)
    for k in args.sweep:
        variants = sweep_configs(args.experiment, k, args.envs, args.bank, args.set)
        row = {"variants": k, **sweep(variants, args.iterations, args.top)}
        row["over_one"] = row["wall_s"] / one["wall_s"]
        result["rows"].append(row)
        save()
        _print_row(row, one, args.top)
    return result


if __name__ == "__main__":
    main()
