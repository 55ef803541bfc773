"""Gather evaluation results into the paper's Tables II, III and IV, with the paper's numbers beside ours.

    python -m experiments.compare EVAL_DIR [EVAL_DIR ...] [--out FILE.md]

Each EVAL_DIR holds the ``results.json`` of ``experiments.evaluate``; its ``experiment`` name places it:
Table II (``trot_pace_canter_pronk`` / ``ablation_d`` / ``data_r3`` as OmniMimic, ``apex_baseline`` as
APEX, ``amp_baseline`` as AMP), Table III (``ablation_a`` .. ``ablation_d``; A is also ``apex_baseline``)
and Table IV (``data_r1``, ``data_r2``, ``data_r3``; R3 is the full method); Table II's methods also in
Fig. 7 (the ``qualitative`` protocol, with the paper's words for each). Every cell of ours carries its
difference from the paper in percent, computed here; a cell with no run says so. Under each table:
the run (experiment, policy iteration, seed, policy commit, and the devices and commits it trained on
from its ``sessions.jsonl``), the device and commit of the evaluation of every row, the policy's path
and the results file read, and a mark where the reference protocol's Force / Load / TD targets were
not the common R3 labels. A run trained on fewer iterations or envs than its named experiment's config
is marked "reduced budget" in its row and under the table, and a table whose rows of ours depart from
their experiments' budgets unequally says so. A run whose saved
``config.json`` (beside its EVAL_DIR, or in it) trains other settings than its named experiment's
config now (e.g. one made before ``PAPER_DEPARTURES`` changed the default) is marked "other settings",
and the fields are listed under the table. Two results of one experiment are refused.
"""

from __future__ import annotations

import argparse
import functools
import json
from pathlib import Path

from experiments import cli, configs
from omnimimic_jax.evaluation import paper as published
from omnimimic_jax.evaluation.qualitative import command_text, velocity_text
from omnimimic_jax.evaluation.reference_protocol import FORCE_SAMPLE, RMSE_POOLING
from omnimimic_jax.experiment.config import COMMON_LABEL_VARIANT
from omnimimic_jax.experiment.run import NOT_TRAINED

FULL = ("trot_pace_canter_pronk", "ablation_d", "data_r3")
RESULTS_FILE = "results_file"  # the key main() adds to each results.json it reads: the file's path
RUN_CONFIG = "run_config"  # the key main() adds where it found the run's config.json: that dict
RUN_SESSIONS = "run_sessions"  # and where it found the run's sessions.jsonl: its lines, in order
TABLE2_ROWS = {"AMP": ("amp_baseline",), "APEX": ("apex_baseline", "ablation_a"), "OmniMimic": FULL}
TABLE3_PAPER = {
    "A": (0.2841, 0.0394, 0.0657, 0.2442, 0.7814),
    "B": (0.2893, 0.0381, 0.0653, 0.2265, 0.3406),
    "C": (0.2879, 0.0366, 0.0645, 0.2163, 0.2866),
    "D": (0.2627, 0.0357, 0.0572, 0.2266, 0.2880),
}
# Each variant's own run first: a reduced-budget ablation set has its own D (and R3 below).
TABLE3_ROWS = {"A": ("ablation_a", "apex_baseline"), "B": ("ablation_b",), "C": ("ablation_c",)}
TABLE3_ROWS["D"] = ("ablation_d", *FULL)
TABLE4_PAPER = {
    "R1": (0.2832, 0.0407, 0.0641, 0.2229, 0.3286, 34.584, 0.3292, 2.504),
    "R2": (0.2816, 0.0451, 0.0643, 0.2229, 0.2865, 35.158, 0.3391, 2.440),
    "R3": (0.2627, 0.0357, 0.0572, 0.2266, 0.2880, 33.202, 0.3245, 2.267),
}
TABLE4_ROWS = {"R1": ("data_r1",), "R2": ("data_r2",), "R3": ("data_r3", *FULL)}
KINEMATIC_COLUMNS = ("q", "h", "x_ee", "cmd", "grid9")
PHYSICAL_COLUMNS = ("force", "load", "td")
HEADERS = {"q": "q", "h": "h", "x_ee": "x_ee", "cmd": "Cmd", "grid9": "Grid-9^3", "force": "Force"}
HEADERS |= {"load": "Load", "td": "TD"}


def percent_difference(ours: float, paper: float) -> float:
    """100 (ours - paper) / paper: negative is better (every metric here is lower-is-better)."""
    return 100.0 * (ours - paper) / paper


def value(results: dict | None, column: str, gait: str = "mean") -> float | None:
    """One cell of ours from a results.json: ``gait`` "mean" or a gait name; None if not measured."""
    if results is None:
        return None
    if column == "grid9":
        g9 = results.get("grid9")
        return None if g9 is None else (g9["mean"] if gait == "mean" else g9["per_gait"].get(gait))
    ref = results.get("reference")
    if ref is None:
        return None
    row = ref["mean"] if gait == "mean" else ref["gait_mean"].get(gait, {})
    return row.get(column)


def cell(ours: float | None, paper: float) -> str:
    if ours is None:
        return "no run"
    return f"{ours:.4f} ({percent_difference(ours, paper):+.1f} %)"


def pick(by_experiment: dict[str, dict], names: tuple[str, ...]) -> dict | None:
    for name in names:
        if name in by_experiment:
            return by_experiment[name]
    return None


TABLE_PROTOCOLS = ("reference", "grid9")  # the protocols behind the tables' columns
# The reference protocol's conventions, as saved with its results: (key, current value, the mark under a
# table for an evaluation made before it).
OLDER_REFERENCE = (
    (
        "force_sample",
        FORCE_SAMPLE,
        "Force / Load / TD from step-end force samples (an evaluation before step means)",
    ),
    (
        "rmse_pooling",
        RMSE_POOLING,
        "x_ee / Force / TD as per-foot Euclidean RMSEs (sqrt(3) x component-pooled)",
    ),
)


@functools.cache
def named_config(experiment: str) -> configs.ExperimentConfig | None:
    """A named experiment's config; None for a custom one."""
    make = configs.EXPERIMENTS.get(experiment)
    return None if make is None else make()


def named_budget(experiment: str) -> tuple[int, int] | None:
    """(iterations, num_envs) of a named experiment's config; None for a custom one (no named budget)."""
    cfg = named_config(experiment)
    return None if cfg is None else (cfg.iterations, cfg.num_envs)


def reference_label_variant(results: dict) -> str | None:
    """The label variant of the reference protocol's targets: as recorded with its results, or for an
    evaluation made before it was recorded, the run's own (that evaluation read its config's bank); None
    for a custom experiment that recorded none."""
    recorded = results["reference"].get("label_variant")
    if recorded is not None:
        return recorded
    cfg = named_config(results["experiment"])
    return None if cfg is None else cfg.label_variant


def reference_marks(results: dict) -> list[str]:
    """The marks of a reference evaluation made with older conventions, or against other targets than
    the common R3 labels (Table IV compares R1, R2 and R3 on the same labels)."""
    marks = [marker for key, now, marker in OLDER_REFERENCE if results["reference"].get(key) != now]
    variant = reference_label_variant(results)
    if variant not in (None, COMMON_LABEL_VARIANT):
        marks.append(
            f"Force / Load / TD against the run's own {variant} labels, not the common "
            f"{COMMON_LABEL_VARIANT} labels (re-run experiments.evaluate)"
        )
    return marks


def budget_departure(results: dict) -> tuple[str, str] | None:
    """How a run's training budget departs from its named experiment's config: ("reduced budget" or
    "changed budget", the budgets), or None if it does not.

    The run's budget is ``budget_iterations`` x ``num_envs`` of its results.json (``num_envs`` is absent
    from evaluations made before it was recorded: then only the iterations are compared)."""
    named = named_budget(results["experiment"])
    if named is None:
        return None
    named_iterations, named_envs = named
    iterations, envs = results.get("budget_iterations"), results.get("num_envs")
    if iterations == named_iterations and envs in (None, named_envs):
        return None
    reduced = iterations * (envs or named_envs) < named_iterations * named_envs
    budgets = f"{iterations} iterations x {envs or '?'} envs"
    budgets += f", not the experiment's {named_iterations} x {named_envs}"
    return ("reduced budget" if reduced else "changed budget"), budgets


def budget_note(results: dict) -> str | None:
    """The departure of :func:`budget_departure` as one phrase ("reduced budget: 300 iterations x ..")."""
    departure = budget_departure(results)
    return None if departure is None else ": ".join(departure)


# Fields compared by budget_departure (budget), or that name the run, not what it trains.
NOT_SETTINGS = (*NOT_TRAINED, "name", "iterations", "num_envs")


def settings_departure(results: dict) -> list[tuple[str, object, object]]:
    """(dotted key, the run's value, the named experiment's value now) for every trained setting where the
    run's saved config (``RUN_CONFIG``) departs from its named experiment's config; [] for a custom
    experiment or a run whose config was not found."""
    named = named_config(results["experiment"])
    saved = results.get(RUN_CONFIG)
    if named is None or saved is None:
        return []
    differ = configs.config_differences(configs.from_dict(saved), named)
    return [d for d in differ if d[0] not in NOT_SETTINGS]


def settings_note(results: dict) -> str | None:
    """The departure of :func:`settings_departure` as one phrase, or None."""
    differ = settings_departure(results)
    if not differ:
        return None
    shown = ", ".join(f"{key} {ours!r} (now {now!r})" for key, ours, now in differ)
    return f"other settings than `{results['experiment']}` has now: {shown}"


def ours_label(label: str, results: dict | None) -> str:
    """The row label of ours: ``X (ours)``, or ``X (ours, reduced budget, other settings)`` for a run
    marked so."""
    marks = []
    if results is not None:
        departure = budget_departure(results)
        marks += [] if departure is None else [departure[0]]
        marks += ["other settings"] if settings_departure(results) else []
    return f"{label} ({', '.join(['ours', *marks])})"


def budget_lines(used: list[tuple[str, dict | None]]) -> list[str]:
    """A line under a table whose rows of ours depart from their named budgets unequally (some full, some
    reduced, or reduced differently): their numbers do not compare at equal budget. Rows at their
    experiments' own budgets are equal even where those differ (AMP's 10,000 iterations, as the paper's)."""
    notes = {label: budget_note(r) for label, r in used if r is not None}
    if len(set(notes.values())) <= 1:
        return []
    own = "its experiment's budget"
    listed = "; ".join(f"{label}: {note or own}" for label, note in notes.items())
    return [f"- **Unequal budgets** across the rows of ours ({listed})."]


def results_file(results: dict) -> str:
    """The suffix naming FILE when :func:`main` read ``results`` from FILE (a results.json's policy path is
    where it was evaluated, e.g. a GPU machine's run directory; FILE is where a reader finds it now)."""
    return f"; results {results[RESULTS_FILE]}" if RESULTS_FILE in results else ""


def training_note(results: dict) -> str:
    """Where the run trained, from its ``sessions.jsonl`` (a line per invocation: device, commit, start
    iteration): "trained on DEVICE at COMMIT (iterations a-b)" for each stretch of invocations on one
    device at one commit, in order, up to the policy's iteration."""
    sessions = results.get(RUN_SESSIONS)
    if not sessions:
        return "training device not recorded (no sessions.jsonl beside the evaluation)"
    stretches: list[tuple[tuple[str, str], int]] = []
    for session in sessions:
        where = (str(session.get("device", "?")), str(session.get("commit", "?"))[:7])
        if not stretches or stretches[-1][0] != where:
            stretches.append((where, int(session.get("start_iteration", 0))))
    ends = [start for _, start in stretches[1:]] + [results.get("policy_iteration", "?")]
    parts = [
        f"{device} at {commit} (iterations {start}-{end})"
        for ((device, commit), start), end in zip(stretches, ends, strict=True)
    ]
    return "trained on " + ", then ".join(parts)


def provenance_lines(used: list[tuple[str, dict | None]]) -> list[str]:
    lines = []
    for label, r in used:
        if r is None:
            lines.append(f"- {label}: no run.")
            continue
        # A results.json can merge protocols evaluated in several calls: name each table protocol's own.
        at = r.get("evaluated_at", {})
        where = [f"{p} at {at[p]}" for p in TABLE_PROTOCOLS if p in at and p in r]
        evaluated = "; ".join(where) if where else f"evaluated on {r['device']} at commit {r['commit']}"
        if "reference" in r:
            evaluated += "".join(f"; {mark}" for mark in reference_marks(r))
        note = budget_note(r)
        settings = settings_note(r)
        evaluated += "" if settings is None else f"; **{settings}**"
        lines.append(
            f"- {label}: `{r['experiment']}`, policy iteration {r['policy_iteration']} of a "
            f"{r.get('budget_iterations', '?')}-iteration budget"
            f"{'' if note is None else f' (**{note}**)'}, seed {r.get('seed', '?')}, policy commit "
            f"{r['policy_commit']}, {training_note(r)}; {evaluated} ({r['policy']}{results_file(r)})."
        )
    return [*lines, *budget_lines(used)]


def table2(by_experiment: dict) -> list[str]:
    cols = KINEMATIC_COLUMNS
    lines = ["## Table II: comparison with AMP and APEX (mean of four gaits)", ""]
    header = "| Motion | Method | " + " | ".join(HEADERS[c] for c in cols) + " |"
    lines += [header, "|---|---|" + "---|" * len(cols)]
    used = []
    for method, names in TABLE2_ROWS.items():
        used.append((method, pick(by_experiment, names)))
    for gait in ("trot", "pace", "canter", "pronk", "mean"):
        for method, r in used:
            paper = published.PER_GAIT[gait][method]
            paper_cells = " | ".join(f"{p:.4f}" for p in paper)
            lines.append(f"| {gait} | {method} (paper) | {paper_cells} |")
            mine = None if r is None else r
            ours = [
                cell(None if mine is None else value(mine, c, gait), p)
                for c, p in zip(cols, paper, strict=True)
            ]
            lines.append(f"| {gait} | {ours_label(method, r)} | " + " | ".join(ours) + " |")
    return [*lines, "", *provenance_lines(used), ""]


def fig7(by_experiment: dict) -> list[str]:
    """Fig. 7 beside Table II: for each of its methods, each command's mean base-frame velocity over 1-6 s
    and whether it was followed (the ``qualitative`` protocol), with the paper's words for each method."""
    used = [(method, pick(by_experiment, names)) for method, names in TABLE2_ROWS.items()]
    lines = [
        "## Fig. 7: trot from standing, the eight combined commands (+-1 m/s, +-1 m/s, +-1 rad/s)",
        "",
        "Ours: mean base-frame velocity over 1-6 s, and whether the command was followed (every component "
        "with its sign and at least half its size). The paper in words: "
        + "; ".join(f"{method} {published.FIG7_WORDS[method]}" for method, _ in used)
        + ".",
        "",
        "| command (vx, vy, wz) | " + " | ".join(f"{method} (ours)" for method, _ in used) + " |",
        "|---|" + "---|" * len(used),
    ]
    # Each method's entries by command: the protocol's order is fixed, but a row should not depend on it.
    tracked = [
        None if not (r or {}).get("qualitative") else {tuple(e["command"]): e for e in r["qualitative"]}
        for _, r in used
    ]
    absent = ["no run" if r is None else "not evaluated" for _, r in used]
    commands = next((list(t) for t in tracked if t), [])
    for c in commands:
        row = []
        for t, missing in zip(tracked, absent, strict=True):
            entry = None if t is None else t.get(c)
            if entry is None:
                row.append(missing if t is None else "not evaluated")
                continue
            fell = entry["fell_at_step"]
            mark = {True: "followed", False: "not followed"}.get(entry.get("success"), "not scored")
            row.append(
                f"{velocity_text(entry['mean_velocity'])} {mark}"
                + ("" if fell is None else f", fell at {fell}")
            )
        lines.append(f"| {command_text(c)} | " + " | ".join(row) + " |")
    counts = [
        missing if t is None else f"{sum(bool(e.get('success')) for e in t.values())} of {len(t)}"
        for t, missing in zip(tracked, absent, strict=True)
    ]
    lines.append("| followed | " + " | ".join(counts) + " |")
    return [*lines, ""]


def simple_table(title: str, paper_rows: dict, row_names: dict, by_experiment: dict, cols) -> list[str]:
    header = "| Var. | " + " | ".join(HEADERS[c] for c in cols) + " |"
    lines = [title, "", header, "|---|" + "---|" * len(cols)]
    used = []
    for var, paper in paper_rows.items():
        r = pick(by_experiment, row_names[var])
        used.append((var, r))
        lines.append(f"| {var} (paper) | " + " | ".join(f"{p:g}" for p in paper) + " |")
        ours = [cell(value(r, c), p) for c, p in zip(cols, paper, strict=True)]
        lines.append(f"| {ours_label(var, r)} | " + " | ".join(ours) + " |")
    return [*lines, "", *provenance_lines(used), ""]


def compare(results: list[dict]) -> str:
    by_experiment = {}
    for r in results:
        if "experiment" not in r:
            where = r.get("policy", "?")
            raise SystemExit(f"{where}: results.json has no 'experiment' (re-run experiments.evaluate)")
        if r["experiment"] in by_experiment:
            first = by_experiment[r["experiment"]].get(RESULTS_FILE, "?")
            raise SystemExit(
                f"{r.get(RESULTS_FILE, '?')}: a second result of experiment {r['experiment']!r} (the "
                f"first: {first}); pass one evaluation per experiment"
            )
        by_experiment[r["experiment"]] = r
    parts = [
        "# Comparison with the paper",
        "",
        "Ours: value (difference from the paper's value, %); lower is better for every metric.",
        "",
        *table2(by_experiment),
        *fig7(by_experiment),
        *simple_table(
            "## Table III: learning-module ablation",
            TABLE3_PAPER,
            TABLE3_ROWS,
            by_experiment,
            KINEMATIC_COLUMNS,
        ),
        *simple_table(
            "## Table IV: backward physical-label ablation",
            TABLE4_PAPER,
            TABLE4_ROWS,
            by_experiment,
            KINEMATIC_COLUMNS + PHYSICAL_COLUMNS,
        ),
    ]
    return "\n".join(parts)


def run_config(eval_dir: Path) -> dict:
    """``{RUN_CONFIG: the run's saved config}`` from ``config.json`` in ``eval_dir`` or beside it (a run
    or artifact directory holds ``config.json`` and ``evaluation/``), and ``{RUN_SESSIONS: its lines}``
    from ``sessions.jsonl`` found so; {} where there is neither."""

    def beside(name: str) -> Path | None:
        return next((p for p in (eval_dir / name, eval_dir.parent / name) if p.is_file()), None)

    found = {}
    if (config := beside("config.json")) is not None:
        found[RUN_CONFIG] = json.loads(config.read_text())
    if (sessions := beside("sessions.jsonl")) is not None:
        lines = sessions.read_text().splitlines()
        found[RUN_SESSIONS] = [json.loads(line) for line in lines if line.strip()]
    return found


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "eval_dirs",
        type=Path,
        nargs="+",
        help="evaluation directories, each holding a results.json of experiments.evaluate",
    )
    parser.add_argument("--out", type=Path, help="write the tables as Markdown here (default: print them)")
    args = parser.parse_args(argv)
    results = []
    for d in args.eval_dirs:
        path = d / "results.json" if d.is_dir() else d
        if not path.is_file():
            raise SystemExit(f"{path}: missing; pass directories written by experiments.evaluate")
        results.append({**json.loads(path.read_text()), RESULTS_FILE: str(path), **run_config(path.parent)})
    text = compare(results)
    if args.out:
        args.out.write_text(text)
    print(text)
    return text


if __name__ == "__main__":
    cli.run(main)
