#!/usr/bin/env bash
# One time-limited job for a named experiment (#7's baselines and ablations): resume its latest run
# under RUNS_DIR or start one, train within LIMIT seconds, and once the run has finished evaluate it
# (PROTOCOLS, default Grid-9^3 and the reference protocol) into RUN/evaluation/. Repeat the same command
# until it prints the evaluation's table. PROTOCOLS="" leaves the evaluation to another machine: both
# protocols run on the dev CPU from the policy export (benchmarks/RESULTS.md, "Grid-9^3 on the dev
# machine's CPU"), so a GPU call can spend its time on training.
#
# NAME may be a group NAME+NAME... of experiments that differ only in their label banks or clips
# (data_r1+data_r2): they train together as one program (experiments.train NAME NAME ...), and each is
# evaluated into its own run's evaluation/.
#
#   experiments/jobs/train_and_evaluate.sh NAME[+NAME...] [LIMIT_S=540] [RUNS_DIR=runs]
#   (PYTHON=python3; TRAIN_ARGS are added to the train command; PROTOCOLS="grid9 reference")
set -eu
read -r -a names <<< "${1//+/ }"
limit=${2:-540}
runs=${3:-runs}
python=${PYTHON:-python3}
protocols=${PROTOCOLS-grid9 reference}
"$python" -m experiments.train "${names[@]}" --runs-dir "$runs" --continue --time-limit "$limit" ${TRAIN_ARGS:-}
finished=$("$python" -m experiments.runs finished "$runs" "${names[@]}" && echo yes || true)
for name in "${names[@]}"; do
  run=$("$python" -m experiments.runs latest "$runs" "$name")  # the run trained last
  if [ -z "$finished" ]; then
    echo "$run has not finished: run this command again"
  elif [ -n "$protocols" ]; then
    "$python" -m experiments.evaluate "$run" --protocols $protocols --out "$run/evaluation"
  else
    echo "$run has finished; evaluate its export elsewhere: python -m experiments.evaluate $run/policy"
  fi
done
