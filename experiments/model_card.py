"""Write a shipped policy's model card (``README.md`` beside its export) from its results files.

    python -m experiments.model_card POLICY_DIR [--artifacts DIR] [--out FILE]

Reads the export (``policy.json``, ``config.json``), and from ``--artifacts`` (default
``artifacts/<experiment>/``) the training sessions (``sessions.jsonl``: commit, device), the evaluation
(``evaluation/results.json``: Table II row, fine-grid agreement per axis, the qualitative 8-sign result)
and the sim-to-sim check (``sim2sim.json``). Every number in the card is read from these files; the
known limits are those where the results fall short of the paper or of the robot staying up.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from experiments import cli, configs
from omnimimic_jax.core.errors import InputError
from omnimimic_jax.evaluation import paper
from omnimimic_jax.evaluation.paper import COLUMNS, FINE_AGREEMENT, PER_GAIT
from omnimimic_jax.motion.sources import REPO_ROOT
from omnimimic_jax.policy import export_format

AXES = ("vx", "vy", "wz")


def _shown(path: Path) -> Path:
    """``path`` relative to the repository where it lies inside it (the card is committed)."""
    path = Path(path).absolute()
    return path.relative_to(REPO_ROOT) if path.is_relative_to(REPO_ROOT) else path


def _read_json(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.is_file() else None


def _sessions(path: Path) -> list[dict]:
    return (
        [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.is_file() else []
    )


def _table_rows(results: dict) -> list[str]:
    rows = ["| gait | q (rad) | h (m) | x_ee (m) | Cmd | Grid-9^3 |", "|---|---|---|---|---|---|"]
    for gait in [*results["gaits"], "mean"]:
        pairs = zip(paper.ours(results, gait), PER_GAIT[gait]["OmniMimic"], strict=True)
        rows.append(
            f"| {gait} | " + " | ".join("n/a" if v is None else f"{v:.4f} ({p:.4f})" for v, p in pairs) + " |"
        )
    return rows


def known_limits(results: dict, sim2sim: dict | None) -> list[str]:
    """Where the results fall short: the paper's Table II mean row and fine-grid agreement, the
    qualitative 8-sign protocol, and falls in native MuJoCo."""
    limits = []
    ref, g9, fine = results.get("reference"), results.get("grid9"), results.get("fine")
    paper = dict(zip(COLUMNS, PER_GAIT["mean"]["OmniMimic"], strict=True))
    if g9 is not None and g9["mean"] > paper["grid9"]:
        limits.append(
            f"Grid-9^3 {g9['mean']:.4f} against the paper's {paper['grid9']:.4f} (lower is better)."
        )
    if ref is not None:
        worse = [c for c in ("q", "h", "x_ee", "cmd") if ref["mean"][c] > paper[c]]
        if worse:
            limits.append(
                "Reference-aligned "
                + ", ".join(f"{c} {ref['mean'][c]:.4f} (paper {paper[c]:.4f})" for c in worse)
                + "."
            )
    if fine is not None:
        for axis, ours, theirs in zip(AXES, fine["all_gaits_agreement"], FINE_AGREEMENT, strict=True):
            if ours < theirs:
                i = AXES.index(axis)
                per_gait = ", ".join(f"{g} {a[i]:.1f}" for g, a in fine["per_gait_agreement"].items())
                limits.append(
                    f"{axis} agreement {ours:.1f} % on the fine grid, the paper's {theirs} % ({per_gait})."
                )
    qualitative = results.get("qualitative")
    if qualitative:
        failed = [q for q in qualitative if not q["success"]]
        if failed:
            shown = "; ".join(
                f"{tuple(q['command'])} -> ({', '.join(f'{v:+.2f}' for v in q['mean_velocity'])})"
                for q in failed
            )
            limits.append(
                f"Qualitative protocol (trot from standing, mean velocity over 1-6 s): {len(failed)} of "
                f"{len(qualitative)} sign combinations fail: {shown}."
            )
    if sim2sim is not None:
        falls = {g: v["native"]["falls"] for g, v in sim2sim["gaits"].items() if v["native"]["falls"]}
        if falls:
            limits.append(
                "Native MuJoCo (sim2sim, 27 commands per gait): falls in "
                + ", ".join(f"{g} {n}" for g, n in falls.items())
                + f" of {len(sim2sim['commands'])} rollouts; MJX had "
                + ", ".join(f"{g} {sim2sim['gaits'][g]['mjx']['falls']}" for g in falls)
                + "."
            )
    return limits


def observation_contents(description: dict) -> str:
    """What the export's observation holds, from its terms: proprioception, the command, the gait code,
    and the optional base linear velocity and clip clock (with the stride periods that advance it)."""
    names = {t["name"] for t in description["observation"]["terms"]}
    parts = ["proprioception", "command", "gait code"]
    if "base_lin_vel" in names:
        parts.append("base linear velocity (base frame, from an estimator on a robot)")
    if "clip_clock" in names:
        periods = description["clock"]["stride_period_s"]
        shown = ", ".join(f"{g} {t:.3f} s" for g, t in periods.items())
        parts.append(
            f"the clip clock (sin / cos of a cycle progress advanced at each gait's stride period: {shown}; "
            "`NumpyPolicy.advance_clock`)"
        )
    if "reference_lead" in names:
        parts.append("the reference lead s_r (+1, the default: the clip's own; -1 its mirror image)")
    return ", ".join(parts) + ("; no reference" if "clip_clock" in names else "; no reference, no phase")


def _about(description: dict, policy_dir: Path) -> str:
    d = description
    bounds = ", ".join(f"+-{c}" for c in d["command"]["max_abs"])
    return (
        f"One {d['network']['kind'].upper()} actor for the gaits {', '.join(d['gaits'])} of a Unitree Go2: "
        f"{d['observation']['size']} observations ({observation_contents(d)}), "
        f"{len(d['joints'])} joint-position offsets at {1 / d['control_dt']:.0f} Hz through "
        f"`{d['pd_law']}` (Kp {d['kp']}, Kd {d['kd']}). Commands vx, vy, wz within {bounds} (m/s, m/s, "
        f"rad/s). Play it: `python -m experiments.play {policy_dir} --gait trot --command 1 0 0`."
    )


def _training(cfg: configs.ExperimentConfig, description: dict, sessions: list[dict]) -> str:
    steps = cfg.learner.ppo.steps_per_env
    devices = sorted({s["device"] for s in sessions}) or ["(no sessions.jsonl)"]
    commits = sorted({s["commit"] for s in sessions}) or [description["commit"]]
    n = len(sessions)
    # A run shipped under another name (ship --name: a variant whose settings became that experiment's).
    trained_as = description["experiment"]
    as_run = "" if trained_as == cfg.name else f", trained as `{trained_as}`"
    return (
        f"Experiment `{cfg.name}` (`experiments/configs.py`{as_run}), {cfg.iterations} iterations x "
        f"{cfg.num_envs} "
        f"envs x {steps} steps ({cfg.iterations * cfg.num_envs * steps / 1e6:.0f}M env steps), seed "
        f"{cfg.seed}, label variant {cfg.label_variant}; policy iteration {description['iteration']}, "
        f"trained at commit {', '.join(commits)} on {', '.join(devices)} "
        f"({n} session{'s' if n != 1 else ''})."
    )


def _evaluation(results: dict) -> list[str]:
    where = "; ".join(f"{k} at {v}" for k, v in results.get("evaluated_at", {}).items())
    lines = [f"Table II row (ours, the paper's OmniMimic in parentheses; lower is better; {where}).", ""]
    lines += _table_rows(results)
    if results.get("reference"):
        m = results["reference"]["mean"]
        lines += [
            "",
            f"Physical agreement (mean): Force {m['force']:.2f} N, Load {m['load']:.4f}, "
            f"TD {m['td']:.3f} N s.",
        ]
    if results.get("fine"):
        f = results["fine"]
        paper = zip(f["all_gaits_agreement"], FINE_AGREEMENT, strict=True)
        lines += [
            "",
            "Fine-grid agreement (%, 41 x 41 x 31 commands per gait; the paper's in parentheses):",
            "",
            "| gait | vx | vy | wz |",
            "|---|---|---|---|",
            *(
                f"| {g} | " + " | ".join(f"{v:.1f}" for v in a) + " |"
                for g, a in f["per_gait_agreement"].items()
            ),
            "| all gaits | " + " | ".join(f"{v:.1f} ({p})" for v, p in paper) + " |",
        ]
    if results.get("qualitative"):
        q = results["qualitative"]
        ok = sum(e["success"] for e in q)
        lines += [
            "",
            f"Qualitative protocol: {ok} of {len(q)} sign combinations of (+-1, +-1, +-1) followed.",
        ]
    return lines


def model_card(policy_dir: Path, artifacts: Path) -> str:
    """The card's Markdown for the export in ``policy_dir`` and the results files in ``artifacts``."""
    description, _ = export_format.read_export(policy_dir)
    cfg = configs.find_config(policy_dir)
    results_path = artifacts / "evaluation" / "results.json"
    results = _read_json(results_path)
    if results is None:
        raise InputError(
            f"{results_path}: missing (evaluate the policy: python -m experiments.evaluate {policy_dir} "
            f"--out {results_path.parent})"
        )
    sessions = _sessions(artifacts / "sessions.jsonl")
    sim2sim = _read_json(artifacts / "sim2sim.json")
    sources = ["evaluation/results.json", "sessions.jsonl"] + (["sim2sim.json"] if sim2sim else [])
    limits = known_limits(results, sim2sim) or ["None found against the paper's numbers."]
    lines = [
        f"# Model card: `{cfg.name}`",
        "",
        f"Generated by `python -m experiments.model_card {_shown(policy_dir)}` from "
        f"{', '.join(f'`{x}`' for x in sources)} in `{_shown(artifacts)}`; do not edit by hand.",
        "",
        "## What it is",
        _about(description, _shown(policy_dir)),
        "",
        "## Training",
        _training(cfg, description, sessions),
        "",
        "## Evaluation",
        *_evaluation(results),
        "",
        "## Known limits",
        "",
        *(f"- {x}" for x in limits),
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy_dir", type=Path, help="export directory of a shipped policy")
    parser.add_argument(
        "--artifacts", type=Path, help="results directory (default: artifacts/<the config's name>/)"
    )
    parser.add_argument("--out", type=Path, help="card to write (default: POLICY_DIR/README.md)")
    args = parser.parse_args(argv)
    # The experiment the export is shipped as (its config.json's name, which ship sets; the export's own
    # "experiment" is the name of the run that trained it).
    artifacts = args.artifacts or REPO_ROOT / "artifacts" / configs.find_config(args.policy_dir).name
    text = model_card(args.policy_dir, artifacts)
    out = args.out or args.policy_dir / "README.md"
    out.write_text(text)
    print(f"wrote {out}")
    return out


if __name__ == "__main__":
    cli.run(main)
