"""python artifacts/diagnostics/lateral/pair_rule.py RUN [RUN ...] [--json OUT.json] (CPU, about 2 s).

The pair's decision rule (README, "Pronk's two gaps"), fixed before its result, applied to what
``followup.sh`` and the GPU's protocols wrote into each RUN (a run directory or an unpacked sweep
variant), so that the verdict is read off the files, not composed by hand:

* the wide lin-vel kernel keeps its gain: the forward pronk follows >= 0.5 of a 1 m/s lateral command
  (``lateral_magnitude_probe.json`` in RUN or beside it, the policy whose path ends in RUN's name);
* the decay floor keeps its gain: pronk's hop period is the clip's within 0.01 s, with a height
  correlation >= +0.5, on both clips (``pronk_height_probe.json``, guidance off);
* #43's bars: Grid-9^3 <= 0.288, fine-grid vy agreement >= 86 % (``evaluation/results.json``: the fine
  grid, or else its CPU estimate ``fine_sample``, which decides only when its estimate +- 2 standard
  errors lies on one side of the bar: ``metrics.meets_at_least``),
  q / h / x_ee <= 0.263 / 0.036 / 0.057 (the reference protocol, means over gaits and clips),
  qualitative 8/8, and no gait with more native-MuJoCo falls than MJX falls (``sim2sim.json``).

A measurement that is missing is reported as missing and fails nothing, but a verdict that needs it says
"not measured". Prints one markdown row per RUN (the pair table's columns, then the verdicts)."""

import argparse
import json
import math
from pathlib import Path

from experiments.sweep import evaluation_scores
from omnimimic_jax.evaluation.metrics import meets_at_least

BARS = {"grid9": 0.288, "fine_vy": 86.0, "q": 0.263, "h": 0.036, "x_ee": 0.057, "qualitative": 8}
WIDE_GAIN = 0.5  # forward pronk v_y / c_y at c_y = 1 m/s
FLOOR_PERIOD_TOL, FLOOR_CORRELATION = 0.01, 0.5  # s; height correlation with the clip


def _read(path: Path):
    return json.loads(path.read_text()) if path.is_file() else None


def lateral_rows(run: Path) -> dict | None:
    """This run's rows of the lateral-magnitude probe: one file may hold several policies, in the run or
    beside it (a snapshot's folder of runs keeps one)."""
    for path in (run / "lateral_magnitude_probe.json", run.parent / "lateral_magnitude_probe.json"):
        probe = _read(path)
        for policy in probe["policies"] if probe else []:
            if Path(policy["policy"]).name == run.name:
                return {"lateral": probe["lateral"], **policy}
    return None


def measurements(run: Path) -> dict:
    """What the rule reads, from the files in ``run``; None where a file or protocol is missing."""
    out: dict = {"run": str(run)}
    # Grid-9^3, the reference protocol's means and the qualitative successes as a sweep's summary reads them.
    scores = evaluation_scores(run)
    for key, name in (
        ("grid9", "grid9"),
        ("reference", "reference"),
        ("qualitative_successes", "qualitative"),
    ):
        if key in scores:
            out[name] = scores[key]
    results = _read(run / "evaluation" / "results.json") or {}
    if "fine" in results:
        out["fine_agreement"] = results["fine"]["all_gaits_agreement"]
    elif "fine_sample" in results:  # the CPU's estimate, with its standard errors
        out["fine_agreement"] = results["fine_sample"]["all_gaits_agreement"]
        out["fine_agreement_se"] = results["fine_sample"]["all_gaits_agreement_se"]
    pronk = results.get("reference", {}).get("per_gait", {}).get("pronk", {})
    if pronk:
        out["pronk_reference"] = {k: sum(c[k] for c in pronk.values()) / len(pronk) for k in ("q", "h")}
    lateral = lateral_rows(run)
    if lateral is not None:
        at = {c: i for i, c in enumerate(lateral["lateral"])}
        pronk_fwd = next(r for r in lateral["rows"] if (r["gait"], r["clip"]) == ("pronk", "forward"))
        out["pronk_forward_ratio"] = {c: pronk_fwd["ratio"][i] for c, i in at.items()}
        out["mean_ratio"] = lateral.get("mean_ratio")
    height = _read(run / "pronk_height_probe.json")
    if height is not None:
        # The probe may hold other policies beside this run (the decay-0.99 run's holds four), and the
        # same rollouts with the prior held on: the rule reads this run's, guidance off.
        rows = [r for r in height["rows"] if not r.get("prior_d_t") and Path(r["policy"]).name == run.name]
        out["pronk_hop"] = {
            r["clip"]: {
                "period": r["hop_period_s"],
                "clip_period": r["ref_hop_period_s"],
                "corr": r["correlation"],
            }
            for r in rows
        }
    sim = _read(run / "sim2sim.json")
    if sim is not None:
        out["sim2sim"] = {
            "mjx": sim["mjx_mean_rmse"],
            "native": sim["native_mean_rmse"],
            "falls": {g: (v["mjx"]["falls"], v["native"]["falls"]) for g, v in sim["gaits"].items()},
        }
    return out


def verdicts(m: dict) -> dict:
    """The rule's three answers (True / False, or None where a measurement is missing) and the failed bars."""
    wide = None
    if "pronk_forward_ratio" in m:
        wide = m["pronk_forward_ratio"].get(1.0, -math.inf) >= WIDE_GAIN
    floor = None
    if "pronk_hop" in m:
        hops = [m["pronk_hop"].get(clip) for clip in ("forward", "reversed")]
        floor = all(
            h is not None
            and abs(h["period"] - h["clip_period"]) <= FLOOR_PERIOD_TOL + 1e-9
            and h["corr"] >= FLOOR_CORRELATION
            for h in hops
        )
    checks = {}
    if "grid9" in m:
        checks["grid9"] = m["grid9"] <= BARS["grid9"]
    if "fine_agreement" in m:
        se = m.get("fine_agreement_se", [0.0] * 3)[1]
        fine_vy = meets_at_least(m["fine_agreement"][1], se, BARS["fine_vy"])
        if fine_vy is not None:  # else a sample too small to tell: left missing
            checks["fine_vy"] = fine_vy
    for k in ("q", "h", "x_ee"):
        if "reference" in m:
            checks[k] = m["reference"][k] <= BARS[k]
    if "qualitative" in m:
        checks["qualitative"] = m["qualitative"] >= BARS["qualitative"]
    if "sim2sim" in m:
        checks["native_falls"] = all(native <= mjx for mjx, native in m["sim2sim"]["falls"].values())
    missing = [k for k in (*BARS, "native_falls") if k not in checks]
    failed = [k for k, ok in checks.items() if not ok]
    bars = False if failed else (None if missing else True)
    return {
        "keeps_wide_gain": wide,
        "keeps_floor_gain": floor,
        "meets_bars": bars,
        "failed": failed,
        "missing": missing,
    }


def _cell(x, fmt="{:.3f}") -> str:
    return "n/m" if x is None else fmt.format(x)


def _answer(x) -> str:
    return "not measured" if x is None else ("yes" if x else "no")


def _estimated(m: dict) -> str:
    se = m.get("fine_agreement_se")
    return "" if se is None else " (sampled, s.e. " + " / ".join(f"{s:.1f}" for s in se) + ")"


def row(m: dict, v: dict) -> str:
    ref, pronk = m.get("reference"), m.get("pronk_reference")
    hop = m.get("pronk_hop", {})
    hop_cell = " / ".join(_cell(hop.get(c, {}).get("period"), "{:.2f}") for c in ("forward", "reversed"))
    corr_cell = " / ".join(_cell(hop.get(c, {}).get("corr"), "{:+.2f}") for c in ("forward", "reversed"))
    ratio = m.get("pronk_forward_ratio", {})
    sim = m.get("sim2sim")
    falls = (
        "n/m"
        if sim is None
        else ", ".join(f"{g} {n}/{x}" for g, (x, n) in sim["falls"].items() if n or x) or "none"
    )
    fine = m.get("fine_agreement")
    bars = _answer(v["meets_bars"]) + (f" (fails {', '.join(v['failed'])})" if v["failed"] else "")
    cells = [
        Path(m["run"]).name,
        _cell(m.get("grid9"), "{:.3f}"),
        "n/m" if fine is None else " / ".join(f"{a:.1f}" for a in fine) + _estimated(m),
        "n/m" if ref is None else " / ".join(f"{ref[k]:.3f}" for k in ("q", "h", "x_ee")),
        "n/m" if pronk is None else f"{pronk['q']:.3f} / {pronk['h']:.3f}",
        f"{hop_cell}, {corr_cell}",
        " / ".join(_cell(ratio.get(c), "{:.2f}") for c in (0.25, 1.0, 1.5)),
        _cell(m.get("qualitative"), "{}/8"),
        "n/m" if sim is None else f"{sim['mjx']:.3f} / {sim['native']:.3f}, falls native/MJX: {falls}",
        _answer(v["keeps_wide_gain"]),
        _answer(v["keeps_floor_gain"]),
        bars,
    ]
    return "| " + " | ".join(cells) + " |"


HEADER = (
    "| run | Grid-9^3 | fine vx / vy / wz % | q / h / x_ee | pronk q / h | pronk hop period fwd / rev (s), "
    "correlation | forward pronk v_y / c_y at 0.25 / 1 / 1.5 m/s | qualitative | sim2sim MJX / native | "
    "wide keeps gain | floor keeps gain | #43's bars |\n" + "|---" * 12 + "|"
)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--json", type=Path, help="also write the measurements and verdicts here")
    args = parser.parse_args()
    report = []
    print(HEADER)
    for run in args.runs:
        m = measurements(run.resolve())
        v = verdicts(m)
        print(row(m, v))
        report.append({"measurements": m, "verdicts": v})
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=str))
