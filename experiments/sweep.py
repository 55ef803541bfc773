"""Train several variants of a named experiment as one vmapped program on one device: a sweep.

    python -m experiments.sweep NAME --vary KEY=V1,V2[,...] [--vary KEY=...] [--product] [--seeds N]
                                [--set KEY=VALUE ...] [--iterations N] [--num-envs N] [--seed S]
                                [--runs-dir DIR] [--time-limit SECONDS] [--continue]
                                [--evaluate PROTOCOL ...] [--dry-run]
    python -m experiments.sweep --summarize SWEEP_DIR

Each ``--vary`` gives one setting's values (a dotted config key, as ``--set`` takes them; tuple values in
parentheses: ``--vary env.command.c_max=(2,2,1.5),(1,1,1)``). Several ``--vary`` are zipped (variant i
takes every key's i-th value; they must give equally many) or, with ``--product``, crossed. ``--seeds
N`` repeats every variant with seeds S, S+1, ..., S+N-1. The variants may differ in any numeric setting
of ``env`` and ``learner`` (reward scales and kernel widths, guidance, DOCE, PPO, randomization ranges,
on/off switches) and in ``bank_dir`` / ``label_variant`` / ``motion_set`` (their tables); a structural
setting (sizes, kinds, gaits, actor, steps per env; :mod:`omnimimic_jax.core.settings`) shapes the program
and is refused, named.

A sweep writes ``RUNS_DIR/sweeps/NAME/<YYYY-mm-dd_HH-MM-SS>/``: one run directory per variant (its own
``config.json`` with its own values, metrics, checkpoints and policy export, so ``evaluate``,
``export``, ``compare`` and ``train --resume`` treat it as any run), and the summary ``sweep.json`` and
``sweep.md``: each variant's values, its final training metrics (means over the last iterations) and,
once evaluated, Grid-9^3 with per-axis agreement. ``--continue`` continues the latest sweep of NAME
under ``RUNS_DIR`` asked with the same variants (all in lockstep), and starts one when there is none;
``--time-limit`` stops with a checkpoint as in ``experiments.train``. ``--evaluate grid9`` (or other
protocols of ``experiments.evaluate``) evaluates every finished variant into ``RUN/evaluation/`` and
adds its scores to the summary; a variant already evaluated is not evaluated again. A finished variant
needs no state: a sweep carried from another machine without its variants' checkpoints and portable
states (``experiments/jobs/sweep.sh`` packs a finished variant so) is finished by its policy exports,
and is summarised and evaluated as it stands. ``--dry-run`` lists the variants it would train, with
their values, and stops (check a job script's sweep before spending a GPU call on it); with
``--continue`` it also finds the sweep that would be continued and checks each variant's saved config
against this code's, as the real continuation does, saying where each stands (a sweep state carried to
a GPU machine is checked on the CPU first, so a change that breaks its continuation costs no call).
``--summarize SWEEP_DIR`` rewrites a sweep's summary from its variants' directories as they stand (after
evaluating them one by one, or after moving the sweep: its variants' ``metrics.jsonl.gz`` are read too).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import re
import subprocess
import sys
from pathlib import Path

from experiments import cli, configs
from omnimimic_jax.core import settings
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.experiment import run as runs_lib
from omnimimic_jax.experiment.config import check_settings
from omnimimic_jax.experiment.progress import trained_iteration
from omnimimic_jax.learn.checkpoint import PORTABLE_FILE, saved_iteration

SWEEP_FILE = "sweep.json"
# Top-level fields a variant may change: they select its tables (label bank, clips) or its seed.
TABLE_KEYS = ("bank_dir", "label_variant", "motion_set", "seed")
# Final training metrics of the summary: means over this many last iterations (or all, when fewer).
LAST_ITERATIONS = 50
SUMMARY_METRICS = (
    ("style_reward", "style r"),
    ("task_reward", "task r"),
    ("lin_vel_error", "|v err| m/s"),
    ("yaw_rate_error", "|w err| rad/s"),
    ("terminations", "falls/it"),
)


@dataclasses.dataclass(frozen=True)
class Variant:
    label: str  # the run directory's name inside the sweep
    values: dict  # varied key -> value text, as given
    cfg: configs.ExperimentConfig


def split_values(text: str) -> list[str]:
    """``V1,V2,...`` split at the commas outside parentheses and brackets: ``(2,2,1.5),(1,1,1)`` is two."""
    out, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        depth += (ch in "([") - (ch in ")]")
        if ch == "," and depth == 0:
            out.append(text[start:i])
            start = i + 1
    out.append(text[start:])
    values = [v.strip() for v in out]
    if not all(values):
        raise SystemExit(f"--vary ...={text}: an empty value (expected V1,V2[,...])")
    return values


def parse_vary(items: list[str], base: configs.ExperimentConfig) -> list[tuple[str, list[str]]]:
    """``KEY=V1,V2`` items as (key, values), refusing unknown, repeated and structural keys."""
    out = []
    statics = {f"env.{p}" for p in settings.static_paths(base.env)}
    statics |= {f"learner.{p}" for p in settings.static_paths(base.learner)}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"--vary {item}: expected KEY=V1,V2[,...]")
        key, text = item.split("=", 1)
        if key not in configs.valid_keys():
            raise SystemExit(
                f"--vary {key}: unknown key; valid keys:\n  " + "\n  ".join(configs.valid_keys())
            )
        structural = key in statics or any(key.startswith(s + ".") for s in statics)
        if structural or not (key.startswith(("env.", "learner.")) or key in TABLE_KEYS):
            raise SystemExit(
                f"--vary {key}: a structural setting (it shapes the program: sizes, kinds, gaits, actor, "
                "steps per env, budget); variants of one sweep may differ only in numeric env and learner "
                f"settings and in {', '.join(TABLE_KEYS)}. Train a separate run for each {key} instead."
            )
        if key in (k for k, _ in out):
            raise SystemExit(f"--vary {key}: given twice (give all its values in one --vary)")
        out.append((key, split_values(text)))
    return out


def _label_part(key: str, keys: list[str]) -> str:
    parts = key.split(".")
    for n in range(1, len(parts) + 1):  # the shortest suffix of the key that no other key shares
        tail = ".".join(parts[-n:])
        if sum(k.split(".")[-n:] == parts[-n:] for k in keys) == 1:
            return tail
    return key


def _at(cfg, key: str):
    for name in key.split("."):
        cfg = getattr(cfg, name)
    return cfg


def _clean(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.]+", "-", text).strip("-") or "x"


def variants(
    name: str, vary: list[tuple[str, list[str]]], product: bool, seeds: int, overrides: list[str], **fields
) -> list[Variant]:
    """The sweep's variants, in order: the zipped (or crossed) values, each repeated over ``seeds`` seeds
    (the variant's seed, +1, ...). ``fields`` are top-level settings of every variant (None: as the
    experiment has them)."""
    keys = [k for k, _ in vary]
    if "seed" in keys and fields.get("seed") is not None:
        raise SystemExit("--vary seed=... and --seed: give the seeds one way")
    if product:
        combos = list(itertools.product(*(v for _, v in vary)))
    else:
        counts = {k: len(v) for k, v in vary}
        if len(set(counts.values())) > 1:
            raise SystemExit(
                f"--vary: zipped keys need equally many values, got {counts}; --product crosses them instead"
            )
        combos = list(zip(*(v for _, v in vary), strict=True))
    base = configs.requested(name, overrides, **fields)
    out = []
    for combo in combos:
        values = dict(zip(keys, combo, strict=True))
        cfg = configs.requested(name, [*overrides, *(f"{k}={v}" for k, v in values.items())], **fields)
        # The label names the values that depart from the experiment's own ("base" where none does).
        parts = [
            f"{_label_part(k, keys)}-{_clean(v)}" for k, v in values.items() if _at(cfg, k) != _at(base, k)
        ]
        parts = parts or ["base"]
        for s in range(seeds):
            if seeds == 1:
                out.append(Variant(f"v{len(out)}_" + "_".join(parts), values, cfg))
                continue
            seeded = dataclasses.replace(cfg, seed=cfg.seed + s)
            label = f"v{len(out)}_" + "_".join([*parts, f"seed-{seeded.seed}"])
            out.append(Variant(label, values | {"seed": str(seeded.seed)}, seeded))
    return out


def _spec(args: argparse.Namespace) -> dict:
    """What identifies a sweep for ``--continue``: its options, less the ``--set`` of fields that change
    what a run keeps, not what it trains (``KEEPING_ONLY``: a sweep under way may be continued with
    another ``policy_history_every`` or ``checkpoint_every``)."""
    trains = [item for item in args.set if item.split("=", 1)[0] not in runs_lib.KEEPING_ONLY]
    return {
        "vary": args.vary,
        "product": args.product,
        "seeds": args.seeds,
        "set": trains,
        "num_envs": args.num_envs,
        "seed": args.seed,
        "bank": args.bank,
    }


def latest_sweep(sweeps_dir: Path, spec: dict) -> Path | None:
    """The latest sweep under ``sweeps_dir`` asked with ``spec`` (its ``sweep.json``), or None."""
    found = []
    for path in sweeps_dir.glob(f"*/{SWEEP_FILE}"):
        saved = json.loads(path.read_text())
        if saved.get("spec") == spec:
            found.append(path.parent)
    return max(found, key=lambda d: d.name) if found else None


def final_metrics(run_dir: Path, last: int = LAST_ITERATIONS) -> dict:
    """Means of the summary's training metrics over the run's last ``last`` iterations (``metrics.jsonl``)."""
    try:
        rows = runs_lib.read_metrics(run_dir)  # metrics.jsonl, or a committed run's metrics.jsonl.gz
    except runs_lib.RunError:
        rows = []  # not started yet
    if not rows:
        return {}
    rows = rows[-last:]
    out = {key: sum(r[key] for r in rows) / len(rows) for key, _ in SUMMARY_METRICS if key in rows[0]}
    return out | {"iteration": int(rows[-1]["iteration"]), "over_iterations": len(rows)}


REFERENCE_ERRORS = ("q", "h", "x_ee")  # the reference protocol's motion-fidelity errors in the summary


def evaluation_scores(run_dir: Path) -> dict:
    """The scores of ``RUN/evaluation/results.json`` that the summary shows, for the protocols it holds:
    Grid-9^3 (mean, per gait, per-axis agreement over all gaits); the qualitative protocol's successes
    (of its 8 sign combinations) and lateral response (mean of sign(vy*) x mean vy over them: 1 follows
    the +-1 m/s lateral commands, 0 ignores them; a fall before the mean's window counts 0); the
    reference protocol's q, h, x_ee (means over gaits and both directions)."""
    path = run_dir / "evaluation" / "results.json"
    if not path.is_file():
        return {}
    results = json.loads(path.read_text())
    out = {}
    grid9 = results.get("grid9")
    if grid9:
        out |= {
            "grid9": grid9["mean"],
            "grid9_per_gait": grid9["per_gait"],
            "agreement": grid9.get("all_gaits_agreement"),  # (vx, vy, wz) %, over all gaits
        }
    qualitative = results.get("qualitative")
    if qualitative:
        out["qualitative_successes"] = sum(bool(r["success"]) for r in qualitative)
        # A command whose robot fell before the 1-6 s window has no mean velocity (NaN): it did not follow.
        out["lateral_response"] = sum(
            (1.0 if r["command"][1] > 0 else -1.0) * r["mean_velocity"][1]
            for r in qualitative
            if math.isfinite(r["mean_velocity"][1])
        ) / len(qualitative)
    reference = results.get("reference")
    if reference:
        cells = [d for per_gait in reference["per_gait"].values() for d in per_gait.values()]
        out["reference"] = {k: sum(c[k] for c in cells) / len(cells) for k in REFERENCE_ERRORS}
    return out


def summarize(sweep_dir: Path, name: str, spec: dict, variants_: list[Variant]) -> dict:
    """Write ``sweep.json`` and ``sweep.md`` (atomically) from the variants' run directories."""
    rows = []
    for v in variants_:
        row = {"label": v.label, "values": v.values, "iterations": v.cfg.iterations}
        rows.append(row | _run_state(sweep_dir / v.label))
    return _write_summary(sweep_dir, {"experiment": name, "spec": spec, "variants": rows})


def refresh_summary(sweep_dir: Path) -> dict:
    """Rewrite a sweep's ``sweep.json`` and ``sweep.md`` from its variants' run directories as they stand
    now, wherever the sweep has been moved (a sweep brought back from a GPU machine and committed, whose
    variants were then evaluated one by one with ``experiments.evaluate``)."""
    path = sweep_dir / SWEEP_FILE
    if not path.is_file():
        raise SystemExit(f"sweep --summarize {sweep_dir}: no {SWEEP_FILE} there; is it a sweep's directory?")
    saved = json.loads(path.read_text())
    rows = []
    for row in saved["variants"]:
        run = sweep_dir / row["label"]
        if not run.is_dir():
            raise SystemExit(f"{path}: variant {row['label']} has no run directory {run}")
        rows.append(row | _run_state(run))
    return _write_summary(sweep_dir, saved | {"variants": rows})


def _run_state(run: Path) -> dict:
    """A summary row's fields read from the variant's run directory as it stands: how far it trained, its
    final training metrics and its evaluation scores."""
    return {
        "run_dir": str(run),
        "done": trained_iteration(run) or 0,
        "training": final_metrics(run),
        "evaluation": evaluation_scores(run),
    }


def _write_summary(sweep_dir: Path, summary: dict) -> dict:
    write_atomic(sweep_dir / SWEEP_FILE, lambda fh: fh.write(json.dumps(summary, indent=1).encode()))
    write_atomic(sweep_dir / "sweep.md", lambda fh: fh.write(sweep_markdown(summary).encode()))
    return summary


def _fmt(x, digits=3) -> str:
    return "" if x is None else f"{x:.{digits}f}"


def sweep_markdown(summary: dict) -> str:
    keys = list(summary["variants"][0]["values"]) if summary["variants"] else []
    head = [
        "variant",
        *keys,
        "iterations",
        *(h for _, h in SUMMARY_METRICS),
        "Grid-9^3",
        "vx %",
        "vy %",
        "wz %",
        "qualitative",
        "lateral",
        *REFERENCE_ERRORS,
    ]
    lines = [
        f"# Sweep of `{summary['experiment']}`",
        "",
        f"Training metrics: means over the last {LAST_ITERATIONS} iterations of each run's `metrics.jsonl`; "
        "from `RUN/evaluation/results.json`: Grid-9^3 and its per-axis agreement over all gaits; the "
        "qualitative protocol's successes of 8 and its lateral response (mean of sign(vy*) x mean vy: 1 "
        "follows the +-1 m/s lateral commands, 0 ignores them); the reference protocol's q (rad), h (m), "
        "x_ee (m), means over gaits and directions.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for row in summary["variants"]:
        t, e = row["training"], row["evaluation"]
        agreement = e.get("agreement") or [None] * 3
        cells = [
            row["label"],
            *(row["values"][k] for k in keys),
            f"{row['done']}/{row['iterations']}",
            *(_fmt(t.get(k), 4 if k.endswith("reward") else 3) for k, _ in SUMMARY_METRICS),
            _fmt(e.get("grid9"), 4),
            *(_fmt(a, 1) for a in agreement),
            "" if "qualitative_successes" not in e else f"{e['qualitative_successes']}/8",
            _fmt(e.get("lateral_response"), 2),
            *(_fmt(e.get("reference", {}).get(k), 3) for k in REFERENCE_ERRORS),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "name", metavar="NAME", nargs="?", help=f"experiment: {', '.join(sorted(configs.EXPERIMENTS))}"
    )
    parser.add_argument(
        "--vary", action="append", default=[], metavar="KEY=V1,V2", help="a setting and its values"
    )
    parser.add_argument("--product", action="store_true", help="cross the --vary keys instead of zipping")
    parser.add_argument("--seeds", type=int, default=1, help="repeat each variant over this many seeds")
    cli.add_run_options(
        parser,
        "every variant",
        "sweeps go to RUNS_DIR/sweeps/NAME/<stamp>/",
        "continue the latest sweep of NAME asked with the same variants, else start one",
    )
    parser.add_argument(
        "--evaluate",
        nargs="+",
        default=[],
        metavar="PROTOCOL",
        help="evaluate each finished variant (grid9 ...)",
    )
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help="list the variants and their settings, then stop: nothing is trained or written",
    )
    parser.add_argument(
        "--summarize",
        type=Path,
        metavar="SWEEP_DIR",
        help="rewrite that sweep's summary from its run directories as they stand, then stop",
    )
    args = parser.parse_args(argv)
    if args.summarize is not None:
        summary = refresh_summary(args.summarize)
        print((args.summarize / "sweep.md").read_text(), flush=True)
        return summary
    if args.name is None:
        parser.error("NAME is required (or --summarize SWEEP_DIR)")
    if not args.vary:
        raise SystemExit("sweep: give at least one --vary KEY=V1,V2")
    if args.seeds < 1:
        raise SystemExit(f"--seeds {args.seeds}: expected 1 or more")
    fields = {
        "iterations": args.iterations,
        "num_envs": args.num_envs,
        "seed": args.seed,
        "bank_dir": args.bank,
    }
    base = configs.requested(args.name, args.set, **fields)
    vary = parse_vary(args.vary, base)
    todo = variants(args.name, vary, args.product, args.seeds, args.set, **fields)
    if len(todo) < 2:
        raise SystemExit(
            f"sweep: {len(todo)} variant; a sweep trains two or more (use experiments.train for one)"
        )
    for v in todo:  # before a dry run's list too: it is there to check a sweep before a GPU call
        check_settings(v.cfg, f"variant {v.label}")
    spec = _spec(args)
    sweeps_dir = args.runs_dir / "sweeps" / args.name
    sweep_dir = latest_sweep(sweeps_dir, spec) if args.continue_latest else None
    if args.dry_run:
        for v in todo:
            print(f"{v.label}: {v.values}", flush=True)
        return {"name": args.name, "variants": [{"label": v.label, "config": v.cfg} for v in todo]} | (
            _dry_continuation(sweep_dir, sweeps_dir, todo) if args.continue_latest else {}
        )
    if sweep_dir is None:
        sweep_dir = runs_lib.new_run_dir(sweeps_dir)
    else:
        todo = [_continued(sweep_dir / v.label, v) for v in todo]
    sweep_dir.mkdir(parents=True, exist_ok=True)
    print(f"sweep of {args.name}: {len(todo)} variants in {sweep_dir}", flush=True)
    for v in todo:
        print(f"  {v.label}: {v.values}", flush=True)
    summarize(sweep_dir, args.name, spec, todo)
    runs = [sweep_dir / v.label for v in todo]
    done = [trained_iteration(r) or 0 for r in runs]
    if any(d < v.cfg.iterations for d, v in zip(done, todo, strict=True)):
        _refuse_lost_states(runs, done)
        runs_lib.train_together([v.cfg for v in todo], runs, [d > 0 for d in done], args.time_limit)
    finished = [(trained_iteration(r) or 0) >= v.cfg.iterations for r, v in zip(runs, todo, strict=True)]
    failed = []
    if args.evaluate and all(finished):
        failed = evaluate_all(runs, args.evaluate)
    elif args.evaluate:
        print("sweep: not every variant has finished; evaluate after the last --continue", flush=True)
    summary = summarize(sweep_dir, args.name, spec, todo)
    print((sweep_dir / "sweep.md").read_text(), flush=True)
    if failed:
        raise SystemExit(
            f"sweep: the evaluation of {len(failed)} variant(s) failed (its output above): "
            f"{', '.join(failed)}; the others are in the summary, and --continue --evaluate runs what is "
            "missing again"
        )
    return summary


def evaluate_all(runs: list[Path], protocols: list[str]) -> list[str]:
    """Each run's protocols missing from its ``evaluation/results.json``; a failed evaluation does not stop
    the next run's. Returns the failed runs' names."""
    failed = []
    for run in runs:
        results = run / "evaluation" / "results.json"
        have = set(json.loads(results.read_text())) if results.is_file() else set()
        missing = [p for p in protocols if p not in have]
        if not missing:
            continue
        try:
            evaluate_run(run, missing)
        except subprocess.CalledProcessError as err:
            print(f"sweep: evaluating {run.name} failed (exit status {err.returncode})", flush=True)
            failed.append(run.name)
    return failed


def _refuse_lost_states(runs: list[Path], done: list[int]) -> None:
    """Refuse to continue variants that trained but whose state is not here (only their export is)."""
    lost = [
        f"{r} (exported at iteration {d})"
        for r, d in zip(runs, done, strict=True)
        if d and saved_iteration(r) is None
    ]
    if lost:
        raise SystemExit(
            f"sweep: cannot continue: {len(lost)} variant(s) hold a policy export but neither checkpoints/ "
            f"nor {PORTABLE_FILE} to resume from: {', '.join(lost)}. Copy each one's {PORTABLE_FILE} "
            "from the machine that trained it, or start the sweep again without --continue"
        )


def evaluate_run(run_dir: Path, protocols: list[str]) -> None:
    """``python -m experiments.evaluate RUN --protocols ... --out RUN/evaluation`` in its own process."""
    argv = [sys.executable, "-m", "experiments.evaluate", str(run_dir), "--protocols", *protocols]
    subprocess.run([*argv, "--out", str(run_dir / "evaluation")], check=True)


def _dry_continuation(sweep_dir: Path | None, sweeps_dir: Path, todo: list[Variant]) -> dict:
    """What ``--continue`` would do, checked as it would be and printed: the sweep it continues (each
    variant's config against this code's, its iteration and whether its state is there) or a new one."""
    if sweep_dir is None:
        print(f"--continue: no sweep asked so under {sweeps_dir}: a new one would start", flush=True)
        return {"continues": None}
    print(f"--continue: would continue {sweep_dir}", flush=True)
    standing = {}
    for v in todo:
        run = sweep_dir / v.label
        _continued(run, v)
        done = trained_iteration(run) or 0
        if done >= v.cfg.iterations:
            state = "finished"
        elif saved_iteration(run) is not None:
            state = "its state is here"
        else:
            state = "not started" if done == 0 else "NO STATE to resume from"
        print(f"  {v.label}: iteration {done} of {v.cfg.iterations}, {state}; its config matches", flush=True)
        standing[v.label] = done
    runs = [sweep_dir / v.label for v in todo]
    _refuse_lost_states(runs, [standing[v.label] for v in todo])
    return {"continues": sweep_dir, "iterations": standing}


def _continued(run_dir: Path, v: Variant) -> Variant:
    """A variant of a continued sweep: refused if its run directory holds other settings."""
    saved_path = run_dir / "config.json"
    if saved_path.is_file():
        runs_lib.check_continued_config(run_dir, json.loads(saved_path.read_text()), v.cfg)
    return v


if __name__ == "__main__":
    cli.run(main)
