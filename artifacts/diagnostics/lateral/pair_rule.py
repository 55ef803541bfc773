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

The floor pair's rule (``experiments/jobs/lateral_floor_pair.sh``), fixed before its result, from the
same files and the run's ``metrics.jsonl.gz``:

* a variant rescues the floor's lateral steps: >= 7 of 8 qualitative commands, trot's forward clip
  follows >= 0.8 of a 1 m/s lateral command, the floor's pronk hop (above) and q / h <= 0.263 / 0.036;
* the gated arm's reading for trot's and pronk's forward clips, with g(i) the mean of
  ``by_gait/lateral_gain_forward/<gait>`` over iterations i - 100 to i and p its clip's
  ``by_gait/expansion_p_forward/<gait>`` over the same window at 2,100: "held, kept" if p <= 0.9 and
  g(2,100) > g(1,300) / 2, "held, lost" if p <= 0.9 and g(2,100) <= g(1,300) / 2, "not held" if p > 0.9.

The clock pair's rule (``experiments/jobs/lateral_clock_pair.sh``), fixed before its result:

* a variant is a candidate if the reference protocol meets q / h / x_ee on both its final export and its
  iteration-2,000 export (``evaluation_iteration_2000/results.json``, which ``followup.sh`` writes), with
  Grid-9^3 <= 0.288, qualitative 8/8 and trot's forward v_y / c_y >= 0.8 at 1 m/s; candidates rank by
  q + 4 x_ee, the mean of the two exports (``clock_score``, lower first);
* the clock locks trot's phase if ``phase_probe.json``'s mean |lag| before the seam is <= 0.05 s on both
  trot clips.

A measurement that is missing is reported as missing and fails nothing, but a verdict that needs it says
"not measured". Prints one markdown row per RUN (the pair table's columns, then the verdicts)."""

import argparse
import json
import math
from pathlib import Path

from experiments.sweep import evaluation_scores
from omnimimic_jax.evaluation.metrics import meets_at_least
from omnimimic_jax.experiment.run import RunError, read_metrics

BARS = {"grid9": 0.288, "fine_vy": 86.0, "q": 0.263, "h": 0.036, "x_ee": 0.057, "qualitative": 8}
WIDE_GAIN = 0.5  # forward pronk v_y / c_y at c_y = 1 m/s
FLOOR_PERIOD_TOL, FLOOR_CORRELATION = 0.01, 0.5  # s; height correlation with the clip
RESCUE = {"qualitative": 7, "trot_forward_ratio": 0.8, "q": 0.263, "h": 0.036}  # the floor pair's rule
TIMING_AT, TIMING_WINDOW = (1300, 2100), 100  # iterations g(i) is read at; its averaging window
TIMING_GAITS, HELD_P = ("trot", "pronk"), 0.9
CLOCK_EXPORT, TROT_LOCK_S = 2000, 0.05  # the second export the clock rule reads; trot's |lag| bound (s)


def gain_at(rows: list[dict], key: str, i: int, window: int = TIMING_WINDOW) -> float | None:
    """g(i): the mean of ``key`` over the metrics rows of iterations i - window to i - 1 (None where the
    run logged it for fewer than half of them)."""
    values = [r[key] for r in rows if i - window <= r["iteration"] < i and key in r]
    return sum(values) / len(values) if 2 * len(values) >= window else None


def gated_reading(g1300: float | None, g2100: float | None, p2100: float | None) -> str | None:
    """The gated arm's reading of one gait's forward clip: its lateral gain g at 1,300 and 2,100 and its
    DOCE p at 2,100 (None where one is missing, as in a run logged before the per-clip p)."""
    if g1300 is None or g2100 is None or p2100 is None:
        return None
    if p2100 > HELD_P:
        return "not held"
    return "held, kept" if g2100 > g1300 / 2 else "held, lost"


def _metrics_rows(run: Path) -> list[dict]:
    """The run's metrics rows (``read_metrics``: metrics.jsonl or a committed run's .gz), none without."""
    try:
        return read_metrics(run)
    except RunError:
        return []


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
        trot_fwd = next(r for r in lateral["rows"] if (r["gait"], r["clip"]) == ("trot", "forward"))
        out["trot_forward_ratio"] = {c: trot_fwd["ratio"][i] for c, i in at.items()}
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
    rows = _metrics_rows(run)
    out["forward_gain"] = {
        g: [gain_at(rows, f"by_gait/lateral_gain_forward/{g}", i) for i in TIMING_AT] for g in TIMING_GAITS
    }
    out["forward_p"] = {g: gain_at(rows, f"by_gait/expansion_p_forward/{g}", 2100) for g in TIMING_GAITS}
    early = _read(run / f"evaluation_iteration_{CLOCK_EXPORT}" / "results.json")
    if early is not None and "reference" in early:
        out["reference_early"] = {k: early["reference"]["mean"][k] for k in ("q", "h", "x_ee")}
    phase = _read(run / "phase_probe.json")
    for policy in phase["policies"] if phase else []:
        if Path(policy["policy"]).name == run.name:
            out["trot_lag"] = {r["clip"]: r["abs_lag_s"] for r in policy["rows"] if r["gait"] == "trot"}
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
    rescue = None
    needs = ("qualitative", "trot_forward_ratio", "reference")
    if floor is not None and all(k in m for k in needs):
        rescue = (
            floor
            and m["qualitative"] >= RESCUE["qualitative"]
            and m["trot_forward_ratio"].get(1.0, -math.inf) >= RESCUE["trot_forward_ratio"]
            and all(m["reference"][k] <= RESCUE[k] for k in ("q", "h"))
        )
    timing = {
        g: gated_reading(*m.get("forward_gain", {}).get(g, [None] * 2), m.get("forward_p", {}).get(g))
        for g in TIMING_GAITS
    }
    candidate, score = None, None
    exports = [m.get("reference"), m.get("reference_early")]
    if all(e is not None for e in exports) and all(
        k in m for k in ("grid9", "qualitative", "trot_forward_ratio")
    ):
        candidate = (
            all(e[k] <= BARS[k] for e in exports for k in ("q", "h", "x_ee"))
            and m["grid9"] <= BARS["grid9"]
            and m["qualitative"] >= BARS["qualitative"]
            and m["trot_forward_ratio"].get(1.0, -math.inf) >= RESCUE["trot_forward_ratio"]
        )
        score = sum(e["q"] + 4.0 * e["x_ee"] for e in exports) / len(exports)
    lag = m.get("trot_lag")
    locks = None if lag is None else all(lag.get(c, math.inf) <= TROT_LOCK_S for c in ("forward", "reversed"))
    missing = [k for k in (*BARS, "native_falls") if k not in checks]
    failed = [k for k, ok in checks.items() if not ok]
    bars = False if failed else (None if missing else True)
    return {
        "keeps_wide_gain": wide,
        "keeps_floor_gain": floor,
        "meets_bars": bars,
        "rescues_floor": rescue,
        "gated_reading": timing,
        "clock_candidate": candidate,
        "clock_score": score,
        "clock_locks_trot": locks,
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
        _cell(m.get("trot_forward_ratio", {}).get(1.0), "{:.2f}"),
        _answer(v["rescues_floor"]),
        ", ".join(
            f"{g} "
            + " / ".join(_cell(x, "{:.2f}") for x in m.get("forward_gain", {}).get(g, [None] * 2))
            + f", p {_cell(m.get('forward_p', {}).get(g), '{:.2f}')}: {v['gated_reading'][g] or 'n/m'}"
            for g in TIMING_GAITS
        ),
        bars,
        "n/m"
        if m.get("reference_early") is None
        else " / ".join(f"{m['reference_early'][k]:.3f}" for k in ("q", "h", "x_ee")),
        "n/m"
        if m.get("trot_lag") is None
        else " / ".join(_cell(m["trot_lag"].get(c), "{:.2f}") for c in ("forward", "reversed"))
        + f": {_answer(v['clock_locks_trot'])}",
        _answer(v["clock_candidate"]) + ("" if v["clock_score"] is None else f" ({v['clock_score']:.3f})"),
    ]
    return "| " + " | ".join(cells) + " |"


HEADER = (
    "| run | Grid-9^3 | fine vx / vy / wz % | q / h / x_ee | pronk q / h | pronk hop period fwd / rev (s), "
    "correlation | forward pronk v_y / c_y at 0.25 / 1 / 1.5 m/s | qualitative | sim2sim MJX / native | "
    "wide keeps gain | floor keeps gain | forward trot v_y / c_y at 1 m/s | rescues the floor | "
    "forward gain g(1,300) / g(2,100), p at 2,100: gated reading | #43's bars | q / h / x_ee at 2,000 | "
    "trot mean \\|lag\\| fwd / rev (s): locked | clock candidate (q + 4 x_ee) |\n" + "|---" * 18 + "|"
)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--json", type=Path, help="also write the measurements and verdicts here")
    args = parser.parse_args()
    report = []
    print(HEADER)
    for run in args.runs:
        m = measurements(run)
        v = verdicts(m)
        print(row(m, v))
        report.append({"measurements": m, "verdicts": v})
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=str))
