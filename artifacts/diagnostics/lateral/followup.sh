#!/usr/bin/env bash
# The CPU half of a #43 full-budget run, after the GPU has trained it (and run grid9, and fine where time
# allowed): for each RUN (a run directory or an unpacked sweep variant), the protocols the GPU left undone
# among grid9, reference and qualitative (experiments.evaluate merges them into RUN/evaluation), and where
# the GPU ran no fine grid (about 11 h on 2 cores) its estimate fine_sample (2,048 of its 52,111 commands,
# with standard errors; about 16 min), and where the run kept an export at iteration 2,000 its reference
# protocol (RUN/evaluation_iteration_2000: one export is a noisy sample near the bars, so the clock pair's
# rule reads two), then the lateral diagnostics this README's tables are made of, each written into RUN:
#   lateral_magnitude_probe.json  v_y / c_y per gait and clip at 0.25-1.5 m/s (all RUNs in one process)
#   pronk_height_probe.json       pronk's height offset, amplitude, correlation and hop period
#   canter_height_probe.json      the same for canter (its forward clip's phase lock, the x_ee bar)
#   command_sensitivity.json      the action's response to each command entry
#   advantage_probe.json          each reward group's slope in v_y at +1 m/s lateral
#   phase_probe.json              how much of q / x_ee / h is phase: lag, drift, errors at the best offset
#   sim2sim.json / .md            MJX against native MuJoCo, Grid-9^3 commands
#   learning_report.json, curves.png, contact_patterns.png
# and, last, the pair's decision rule read off those files for every RUN (pair_rule.py; printed).
# and, where the run kept its exports (policy_history_every), the lateral-magnitude and pronk-height
# probes and the advantage probe of each kept iteration: lateral_magnitude_history.json,
# pronk_height_history.json, advantage_history/iteration_N.json.
# Every probe runs from the repository root with RUN's path relative to it, so the files name no
# machine's folders. About 9 min a RUN on 2 cores, plus 4-6 min for each of reference and qualitative left
# undone, about 10 min for grid9, 16 for fine_sample, and 2 min a kept export.
#
#   [FINE_SAMPLE=0] artifacts/diagnostics/lateral/followup.sh RUN [RUN ...]
# (FINE_SAMPLE=0: no fine_sample; run it later for the run that needs it, e.g. the better of a pair.)
set -eu
[ "$#" -ge 1 ] || { echo "usage: followup.sh RUN [RUN ...]" >&2; exit 2; }
here=$(cd "$(dirname "$0")" && pwd)
python=${PYTHON:-python}
root=$(cd "$here/../../.." && pwd)
probes=${here#"$root"/}
runs=()
for run in "$@"; do
  [ -f "$run/config.json" ] || { echo "followup.sh: $run/config.json not found (a run directory?)" >&2; exit 2; }
  runs+=("$(realpath --relative-to="$root" "$run")")
done
cd "$root"
for run in "${runs[@]}"; do
  missing=$(FINE_SAMPLE=${FINE_SAMPLE:-1} "$python" - "$run/evaluation/results.json" <<'EOF'
import json, os, sys
try:
    done = json.load(open(sys.argv[1]))
except FileNotFoundError:
    done = {}
missing = [p for p in ("grid9", "reference", "qualitative") if p not in done]
sample = os.environ["FINE_SAMPLE"] != "0" and "fine" not in done and "fine_sample" not in done
print(" ".join(missing + (["fine_sample"] if sample else [])))
EOF
)
  if [ -n "$missing" ]; then
    # shellcheck disable=SC2086  # one word a protocol
    "$python" -m experiments.evaluate "$run" --protocols $missing --out "$run/evaluation"
  fi
  early=$run/policy_history/iteration_02000
  if [ -d "$early" ] && [ ! -f "$run/evaluation_iteration_2000/results.json" ]; then
    "$python" -m experiments.evaluate "$early" --protocols reference --out "$run/evaluation_iteration_2000"
  fi
done
"$python" "$probes/lateral_magnitude_probe.py" "${runs[0]}/lateral_magnitude_probe.json" "${runs[@]}"
for run in "${runs[@]}"; do
  if [ "${#runs[@]}" -gt 1 ] && [ "$run" != "${runs[0]}" ]; then
    cp "${runs[0]}/lateral_magnitude_probe.json" "$run/lateral_magnitude_probe.json"
  fi
  "$python" "$probes/pronk_height_probe.py" "$run/pronk_height_probe.json" "$run"
  "$python" "$probes/pronk_height_probe.py" "$run/canter_height_probe.json" "$run" --gait canter
  "$python" "$probes/command_sensitivity_probe.py" "$run/command_sensitivity.json" "$run"
  "$python" "$probes/advantage_probe.py" "$run/advantage_probe.json" "$run"
  "$python" "$probes/phase_probe.py" "$run/phase_probe.json" "$run"
  "$python" -m experiments.sim2sim "$run" --out "$run/sim2sim.json"
  "$python" -m experiments.learning_report "$run"
  kept=("$run"/policy_history/iteration_*)
  if [ -d "${kept[0]}" ]; then
    "$python" "$probes/lateral_magnitude_probe.py" "$run/lateral_magnitude_history.json" "${kept[@]}"
    "$python" "$probes/pronk_height_probe.py" "$run/pronk_height_history.json" "${kept[@]}"
    mkdir -p "$run/advantage_history"
    for k in "${kept[@]}"; do
      "$python" "$probes/advantage_probe.py" "$run/advantage_history/$(basename "$k").json" "$k"
    done
  fi
done
"$python" "$probes/pair_rule.py" "${runs[@]}"
