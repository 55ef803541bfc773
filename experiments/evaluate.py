"""Evaluate a trained policy with the paper's protocol (Sec. IV-A): actor only, deterministic, guidance,
domain randomization and noise off.

    python -m experiments.evaluate RUN_DIR_OR_EXPORT [--protocols reference grid9 fine qualitative]
                                   [--out DIR] [--chunk 16384] [--trajectories 128]

By default reference, grid9 and qualitative run, and ``fine`` too where JAX sees a GPU (it is 208,444
rollouts: about 6 minutes on an H100, about 11 hours on two CPU cores, where ``fine_sample`` estimates it
in about 15 minutes; name either to run it).

RUN_DIR_OR_EXPORT: a run directory of ``experiments.train`` (its ``policy/`` export is used) or an export
directory; the experiment config is read beside the export or one level up. Protocols:

* ``reference``: reference-aligned forward and backward tracking (q, h, x_ee, Cmd) and physical
  agreement (Force, Load, TD), see :mod:`omnimimic_jax.evaluation.reference_protocol`;
* ``grid9``: Grid-9^3, 729 commands x every gait, 1,602 control steps from standing each;
* ``fine``: the 41 x 41 x 31 grid (52,111 commands per gait), per-axis agreement per gait and over all
  gaits, ``radar.png`` (Fig. 6) and ``marginals.png`` (Fig. 5: agreement over each axis's values beside
  the reference clips' velocity distributions); run in chunks of ``--chunk`` rollouts, each saved
  under ``OUT/chunks/``, so an interrupted run continues where it stopped when started again with the
  same ``--out``;
* ``fine_sample``: the fine grid's agreement estimated on a CPU from ``--fine-sample`` of its commands
  (2,048 by default, drawn uniformly without replacement with ``--sample-seed``), each with its standard
  error (:func:`~omnimimic_jax.evaluation.metrics.sampled_agreement`); an estimate, kept apart from
  ``fine`` in ``results.json``, so that a session without a GPU can still judge the fine grid's bars;
* ``qualitative``: trot from standing for the 8 sign combinations of (+-1, +-1, +-1), mean velocity
  over 1-6 s.

Every protocol reads its targets from the common reference labels, the R3 bank (DMA's completed labels,
``motion_bank/labels``), whatever bank the policy trained on: Table IV evaluates R1 (backward physical
labels masked) and R2 (naively reversed) "with common reference labels". ``--bank`` names another R3
bank.

Writes ``OUT/results.json`` and ``OUT/table.md`` (Table II's layout, the paper's numbers beside ours).
Protocols evaluated in several calls into one OUT merge there, and grid chunks are reused, only for the
same export: each records the export's fingerprint (``policy_sha256``, of its ``policy.npz``), and an
OUT holding another export's results or chunks is refused, naming the file, before anything is mixed.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import time
from pathlib import Path

import jax
import mujoco
import numpy as np

from experiments import cli
from omnimimic_jax.core import provenance
from omnimimic_jax.core.atomic import write_atomic
from omnimimic_jax.core.errors import InputError
from omnimimic_jax.env.config import evaluation_config
from omnimimic_jax.evaluation import filmstrip, grid, metrics, paper, plots
from omnimimic_jax.evaluation.qualitative import command_text, command_tracking, velocity_text
from omnimimic_jax.evaluation.reference_protocol import evaluate_reference_tracking, reference_tracking_config
from omnimimic_jax.evaluation.rollout import export_actor, grid_velocities
from omnimimic_jax.experiment.config import common_reference_labels, find_config
from omnimimic_jax.experiment.run import build_env
from omnimimic_jax.policy import export_format

PROTOCOLS = ("reference", "grid9", "fine", "fine_sample", "qualitative")
FINE_VALUES = (41, 41, 31)
# Commands of fine_sample: about 15 min on two CPU cores, +-0.3-0.5 points a standard error.
FINE_SAMPLE = 2048


def grid_axis_mse(env, actor, gait_index: np.ndarray, commands: np.ndarray, steps: int) -> np.ndarray:
    """Per-command, per-axis mean squared tracking error [B, 3] of one batch of grid rollouts."""
    velocity, end = grid_velocities(env, actor, gait_index, commands, steps)
    return grid.per_command_axis_mse(grid.squared_errors(velocity, commands, end))


def export_fingerprint(policy_dir: Path) -> str:
    """The first 16 hex digits of the sha256 of an export's ``policy.npz`` (its weights and normalizers):
    what a results file and each grid chunk were computed for."""
    return hashlib.sha256((Path(policy_dir) / export_format.POLICY_NPZ).read_bytes()).hexdigest()[:16]


# What a later evaluation into an OUT/results.json of the same export leaves as it was.
KEPT_ON_MERGE = ("policy", "experiment")


def check_same_export(path: Path, earlier: dict, current: dict) -> None:
    """Refuse to merge into ``path`` (an OUT/results.json) the ``earlier`` results of another export than
    ``current``'s: by fingerprint, or for results made before fingerprints, by policy iteration and
    commit."""
    keys = ("policy_sha256",) if "policy_sha256" in earlier else ("policy_iteration", "policy_commit")
    differ = [(k, earlier[k], current[k]) for k in keys if k in earlier and earlier[k] != current[k]]
    if differ:
        shown = ", ".join(f"{k} {a!r} there, {b!r} here" for k, a, b in differ)
        raise InputError(
            f"{path}: holds an evaluation of another export ({shown}; this one is {current['policy']}): "
            f"merging would mix two policies' protocols; evaluate into another --out, or move "
            f"{path.parent} aside"
        )


def check_chunk(path: Path, fingerprint: str) -> None:
    """Refuse a saved grid chunk whose record (``path``'s .json) names another export's fingerprint; a
    chunk recorded before fingerprints is taken as it is."""
    record = path.with_suffix(".json")
    saved = json.loads(record.read_text()).get("policy_sha256") if record.is_file() else None
    if saved is not None and saved != fingerprint:
        raise InputError(
            f"{record}: a chunk of another export (policy_sha256 {saved!r}, this one {fingerprint!r}): "
            f"remove {path.parent} or evaluate into another --out"
        )


def run_grid(
    env,
    actor,
    commands,
    steps: int,
    chunk: int,
    chunk_dir: Path | None,
    name: str,
    fingerprint: str,
) -> np.ndarray:
    """Per-axis MSE [G, C, 3] over every gait x command of ``commands`` [C, 3] (a grid, or a sample of one),
    in chunks (saved and reused if ``chunk_dir``; only those of the export ``fingerprint`` names)."""
    gaits = len(env.config.gaits)
    all_gait = np.repeat(np.arange(gaits), len(commands))
    all_cmd = np.tile(commands, (gaits, 1))
    out = np.zeros((len(all_cmd), 3))
    for k, lo in enumerate(range(0, len(all_cmd), chunk)):
        hi = min(lo + chunk, len(all_cmd))
        path = chunk_dir / f"{name}_{k:04d}_{lo}_{hi}.npy" if chunk_dir else None
        if path is not None and path.is_file():
            check_chunk(path, fingerprint)
            out[lo:hi] = np.load(path)
            continue
        t0 = time.perf_counter()
        gi, cm = all_gait[lo:hi], all_cmd[lo:hi]
        if hi - lo < chunk and lo > 0:  # pad the last chunk to the compiled batch size
            pad = chunk - (hi - lo)
            gi, cm = np.concatenate([gi, gi[:pad]]), np.concatenate([cm, cm[:pad]])
        out[lo:hi] = grid_axis_mse(env, actor, gi, cm, steps)[: hi - lo]
        seconds = time.perf_counter() - t0
        if path is not None:
            rows = out[lo:hi].copy()
            write_atomic(path, lambda fh, rows=rows: np.save(fh, rows))
            # Each chunk's own time and device: a grid resumed over several calls still adds up.
            timing = {
                "seconds": seconds,
                "device": jax.devices()[0].device_kind,
                "commit": provenance.commit(),
                "policy_sha256": fingerprint,
            }
            text = json.dumps(timing).encode()
            write_atomic(path.with_suffix(".json"), lambda fh, text=text: fh.write(text))
        print(f"{name}: rollouts {lo}-{hi} of {len(all_cmd)} in {seconds:.1f} s", flush=True)
    return out.reshape(gaits, len(commands), 3)


def grid_of(name: str, args) -> tuple[list[int], np.ndarray, str]:
    """A grid protocol's values per axis, its commands [C, 3] and the name of its chunk directory (one per
    grid, sample and steps, so that a changed setting never reuses another's chunks)."""
    values = list(args.grid9_values if name == "grid9" else args.fine_values)
    shape = "x".join(map(str, values))
    if name == "fine_sample":
        commands = grid.sample_commands(values, args.fine_sample, args.sample_seed)
        return values, commands, f"{name}_{shape}_{args.fine_sample}_seed{args.sample_seed}_{args.steps}"
    return values, grid.grid_commands(values), f"{name}_{shape}_{args.steps}"


def agreement_entry(name: str, mse: np.ndarray, commands: np.ndarray, values, gaits, seed: int) -> dict:
    """Per-axis agreement (vx, vy, wz; %; Fig. 6's measure), per gait and over all gaits, of a grid's
    ``mse`` [G, C, 3]; the fine grid adds its marginals (Fig. 5), the sample its standard errors."""
    c_max = np.asarray(grid.C_MAX)

    def by_gait(a):
        return dict(zip(gaits, a.round(2).tolist(), strict=True))

    if name == "fine_sample":
        population = int(np.prod(values))
        est = metrics.sampled_agreement(mse, c_max, population)
        return {
            "commands": len(commands),
            "population": population,
            "seed": seed,
            "per_gait_agreement": by_gait(est["per_gait"]),
            "per_gait_agreement_se": by_gait(est["per_gait_se"]),
            "all_gaits_agreement": est["all_gaits"].round(2).tolist(),
            "all_gaits_agreement_se": est["all_gaits_se"].round(2).tolist(),
        }
    per_gait, all_gaits = metrics.grid_agreement(mse, c_max)
    entry = {"per_gait_agreement": by_gait(per_gait), "all_gaits_agreement": all_gaits.round(2).tolist()}
    if name == "fine":
        entry["marginal_agreement"] = metrics.marginal_agreement(mse, commands, c_max)
    return entry


def qualitative_filmstrips(tracking: list[dict], qpos: np.ndarray, control_dt: float, out: Path) -> list:
    """Fig. 7: a filmstrip per command (``out/qualitative_trot.png``, 2 x 4 panels) and each command's
    success (:func:`filmstrip.qualitative_success`) added to its tracking entry. Where no OpenGL backend
    can be opened (a GPU machine without libEGL or PyOpenGL), the successes are still scored and the
    figure is left out, saying why."""
    for entry in tracking:
        entry["success"] = entry["fell_at_step"] is None and filmstrip.qualitative_success(
            entry["command"], entry["mean_velocity"]
        )
    try:
        renderer = filmstrip.FilmstripRenderer()
    except (ImportError, RuntimeError, mujoco.FatalError) as err:
        print(
            f"qualitative: no filmstrip {out / 'qualitative_trot.png'}: MuJoCo cannot render here "
            f"(MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: {err}); the successes are scored without it. "
            "A headless machine needs libEGL (MUJOCO_GL=egl) or OSMesa (MUJOCO_GL=osmesa) and PyOpenGL",
            flush=True,
        )
        return tracking
    panels, captions = [], []
    for b, entry in enumerate(tracking):
        ok = entry["success"]
        panels.append(renderer.panel(qpos[:, b], control_dt))
        captions.append(
            f"v* = {command_text(entry['command'])}  {'success' if ok else 'FAIL'}\n"
            f"mean 1-6 s = {velocity_text(entry['mean_velocity'])}"
        )
    renderer.close()
    filmstrip.filmstrip_sheet(panels, captions).quantize(colors=96).save(
        out / "qualitative_trot.png", optimize=True
    )
    return tracking


def chunk_seconds(chunk_dir: Path) -> dict:
    """The rollout time of a chunked grid: per chunk (file stem -> seconds, device), and the sum over
    the chunks whose time was recorded (chunks of earlier calls count too)."""
    per_chunk = {p.stem: json.loads(p.read_text()) for p in sorted(chunk_dir.glob("*.json"))}
    return {"chunks": per_chunk, "total": sum(c["seconds"] for c in per_chunk.values())}


def grid_scores(mse: np.ndarray, gaits) -> dict:
    per_gait = {gait: grid.grid_score(m) for gait, m in zip(gaits, mse, strict=True)}
    return {"per_gait": per_gait, "mean": float(np.mean(list(per_gait.values())))}


def table_markdown(results: dict) -> str:
    ref = results.get("reference")
    at = results.get("evaluated_at", {})
    where = "; ".join(f"{name} at {value}" for name, value in at.items()) or (
        f"evaluated at {results['commit']} on {results['device']}"
    )
    lines = [
        f"Evaluation of {results['policy']} (iteration {results['policy_iteration']}, policy commit "
        f"{results['policy_commit']}; {where}).",
        "",
        "| Motion | Method | q | h | x_ee | Cmd | Grid-9^3 |",
        "|---|---|---|---|---|---|---|",
    ]
    for gait in [*results["gaits"], "mean"]:
        for method, row in paper.PER_GAIT[gait].items():
            lines.append(f"| {gait} | {method} (paper) | " + " | ".join(f"{v:.4f}" for v in row) + " |")
        ours = ["n/a" if v is None else f"{v:.4f}" for v in paper.ours(results, gait)]
        lines.append(f"| {gait} | **ours** | " + " | ".join(ours) + " |")
    if ref is not None:
        m = ref["mean"]
        lines += ["", f"Physical agreement (ours, mean): Force {m['force']:.2f} N, Load {m['load']:.4f}, "
                  f"TD {m['td']:.3f} N s."]  # fmt: skip
    if "fine" in results:
        f = results["fine"]["all_gaits_agreement"]
        p = paper.FINE_AGREEMENT
        lines += ["", f"Fine-grid all-gait agreement (%): vx {f[0]:.1f}, vy {f[1]:.1f}, wz {f[2]:.1f} "
                  f"(paper: vx {p[0]}, vy {p[1]}, wz {p[2]})."]  # fmt: skip
    if "fine_sample" in results:
        e = results["fine_sample"]
        f, se, p = e["all_gaits_agreement"], e["all_gaits_agreement_se"], paper.FINE_AGREEMENT
        axes = ", ".join(f"{a} {v:.1f} +- {s:.1f}" for a, v, s in zip(("vx", "vy", "wz"), f, se, strict=True))
        lines += [
            "",
            f"Fine-grid all-gait agreement estimated from {e['commands']:,} of its {e['population']:,} "
            f"commands (%, +- one standard error): {axes} (paper: vx {p[0]}, vy {p[1]}, wz {p[2]}).",
        ]
    if "qualitative" in results:
        lines += ["", *qualitative_markdown(results["qualitative"])]
    return "\n".join(lines) + "\n"


def qualitative_markdown(tracking: list[dict]) -> list[str]:
    """Fig. 7's commands as table lines: each command's mean base-frame velocity over 1-6 s, the step it
    fell at and whether it was followed (:func:`filmstrip.qualitative_success`), under a count."""
    followed = sum(bool(e.get("success")) for e in tracking)
    lines = [
        f"Fig. 7, trot from standing: {followed} of {len(tracking)} combined commands followed (every "
        "component of the mean base-frame velocity over 1-6 s with the command's sign and at least half its "
        "size; the paper's OmniMimic follows all eight).",
        "",
        "| command (vx, vy, wz) | mean velocity 1-6 s | fell at step | followed |",
        "|---|---|---|---|",
    ]
    for e in tracking:
        fell = "-" if e["fell_at_step"] is None else str(e["fell_at_step"])
        ok = {True: "yes", False: "no"}.get(e.get("success"), "n/a")
        lines.append(
            f"| {command_text(e['command'])} | {velocity_text(e['mean_velocity'])} | {fell} | {ok} |"
        )
    return lines


def default_protocols(backend: str) -> list[str]:
    """reference, grid9 and qualitative; ``fine`` too on a GPU (208,444 rollouts: hours on two CPU cores).
    ``fine_sample``, the CPU's estimate of ``fine``, runs only when named."""
    return [p for p in PROTOCOLS if p != "fine_sample" and (backend == "gpu" or p != "fine")]


def earlier_results(path: Path) -> dict:
    """What ``path`` (an OUT/results.json) holds from an earlier evaluation, or {} when there is none;
    a file that is not a JSON object is refused by name (it is never merged over or overwritten)."""
    if not path.is_file():
        return {}
    try:
        saved = json.loads(path.read_text())
        found = f"a JSON {type(saved).__name__}"
    except json.JSONDecodeError as err:
        saved, found = None, f"no JSON ({err})"
    if not isinstance(saved, dict):
        raise InputError(
            f"{path}: not an experiments.evaluate results file: expected a JSON object of protocols, found "
            f"{found}; move it aside and evaluate again (the grids' finished chunks beside it are reused)"
        )
    return saved


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="Default protocols: reference, grid9 and qualitative; fine as well where a GPU is present "
        "(on an H100: reference ~37 s, grid9 ~43 s, fine ~6 min; on two CPU cores: reference ~90 s, grid9 "
        "~10 min, fine about 11 h, so ask for it explicitly, or for fine_sample, its estimate in ~15 min).",
    )
    parser.add_argument("source", type=Path, help="run directory or export directory")
    parser.add_argument(
        "--protocols",
        nargs="+",
        default=None,
        choices=PROTOCOLS,
        help="protocols to run (default: reference grid9 qualitative, and fine where a GPU is present)",
    )
    parser.add_argument("--out", type=Path, help="output directory (default: SOURCE/evaluation)")
    parser.add_argument("--chunk", type=int, default=16384, help="rollouts per batch of the grids")
    parser.add_argument(
        "--trajectories", type=int, default=128, help="reference-aligned trajectories per gait and direction"
    )
    parser.add_argument("--steps", type=int, default=grid.GRID_STEPS, help="control steps per grid rollout")
    parser.add_argument(
        "--grid9-values",
        type=int,
        nargs=3,
        default=[9, 9, 9],
        help="values per axis of the coarse grid (vx vy wz)",
    )
    parser.add_argument(
        "--fine-values",
        type=int,
        nargs=3,
        default=list(FINE_VALUES),
        help="values per axis of the fine grid (vx vy wz)",
    )
    parser.add_argument(
        "--fine-sample",
        type=int,
        default=FINE_SAMPLE,
        help="commands of the fine grid that fine_sample evaluates (default %(default)s)",
    )
    parser.add_argument("--sample-seed", type=int, default=0, help="seed of fine_sample's commands")
    parser.add_argument(
        "--bank",
        help="R3 label-bank directory of the targets (default: the run config's if it holds R3 labels, else "
        "motion_bank/labels)",
    )
    args = parser.parse_args(argv)
    if args.protocols is None:
        args.protocols = default_protocols(jax.default_backend())
    policy_dir = export_format.export_dir(args.source)
    description, arrays = export_format.read_export(policy_dir)
    cfg = common_reference_labels(find_config(policy_dir), args.bank)
    actor = export_actor(description, arrays)
    out = args.out or (args.source / "evaluation")
    out.mkdir(parents=True, exist_ok=True)
    results = {
        "policy": str(policy_dir),
        "policy_iteration": description["iteration"],
        "policy_commit": description["commit"],
        "policy_sha256": export_fingerprint(policy_dir),
        "commit": provenance.commit(),
        "device": jax.devices()[0].device_kind,
        "gaits": list(cfg.env.gaits),
        "experiment": cfg.name,
        "seed": cfg.seed,
        "budget_iterations": cfg.iterations,
        "num_envs": cfg.num_envs,
    }
    results_path = out / "results.json"
    earlier = earlier_results(results_path)
    check_same_export(results_path, earlier, results)
    results = earlier | results  # keep what an earlier (partial) evaluation of this export measured
    # ...and what it names the export: experiments.ship renames a shipped run's experiment (keeping the
    # run's as trained_as), and experiments.compare places rows by it and names the path it was read at.
    results |= {key: earlier[key] for key in KEPT_ON_MERGE if key in earlier}
    timings = results.setdefault("seconds", {})
    # Each protocol's own commit and device: a results.json may merge evaluations of several calls.
    evaluated_at = results.setdefault("evaluated_at", {})
    for name in args.protocols:
        evaluated_at[name] = f"{results['commit']} on {results['device']}"

    def save():  # atomically: a call stopped mid-write (sweep.sh's TERM) leaves the last whole file
        write_atomic(results_path, lambda fh: fh.write(json.dumps(results, indent=1).encode()))
        write_atomic(out / "table.md", lambda fh: fh.write(table_markdown(results).encode()))

    if "reference" in args.protocols:
        t0 = time.perf_counter()
        env = build_env(cfg, reference_tracking_config(cfg.env))
        results["reference"] = evaluate_reference_tracking(env, actor, args.trajectories) | {
            "label_bank": cfg.bank_dir,
            "label_variant": cfg.label_variant,
        }
        timings["reference"] = time.perf_counter() - t0
        save()
    stand_env = None
    for name in ("grid9", "fine", "fine_sample"):
        if name not in args.protocols:
            continue
        t0 = time.perf_counter()
        stand_env = stand_env or build_env(cfg, evaluation_config(cfg.env, start="standing"))
        values, commands, chunk_name = grid_of(name, args)
        chunk_dir = out / "chunks" / chunk_name
        chunk_dir.mkdir(parents=True, exist_ok=True)
        mse = run_grid(
            stand_env, actor, commands, args.steps, args.chunk, chunk_dir, name, results["policy_sha256"]
        )
        entry = grid_scores(mse, cfg.env.gaits) | {"values": values, "steps": args.steps}
        entry["chunk_seconds"] = chunk_seconds(chunk_dir)
        entry |= agreement_entry(name, mse, commands, values, cfg.env.gaits, args.sample_seed)
        if name == "fine":
            plots.radar(entry["per_gait_agreement"], entry["all_gaits_agreement"], out / "radar.png")
            t = stand_env.tables
            forward = {g: np.asarray(t.command[i, 0, : int(t.num_frames[i])]) for i, g in enumerate(t.gaits)}
            plots.marginals(
                entry["marginal_agreement"], forward, np.asarray(grid.C_MAX), out / "marginals.png"
            )
        results[name] = entry
        timings[name] = time.perf_counter() - t0
        save()
    if "qualitative" in args.protocols:
        t0 = time.perf_counter()
        stand_env = stand_env or build_env(cfg, evaluation_config(cfg.env, start="standing"))
        tracking, qpos = command_tracking(stand_env, actor, poses=True)
        results["qualitative"] = qualitative_filmstrips(tracking, qpos, cfg.env.control_dt, out)
        timings["qualitative"] = time.perf_counter() - t0
        save()
    print((out / "table.md").read_text())
    return results


if __name__ == "__main__":
    cli.run(main)
