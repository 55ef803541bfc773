#!/usr/bin/env bash
# The four tracking_<gait> runs on one GPU as one time-limited job (#8's tracked labels): one process
# trains them together as one vmapped program (experiments.train with several NAMEs), each in its own
# run directory, resuming their latest runs under RUNS_DIR or starting them (--continue), and stops with
# a checkpoint before LIMIT seconds; runs that have ended say so and train nothing. Repeat the same
# command until all four have finished, then record their seeds (see README.md).
#
#   experiments/jobs/tracking_one_gpu.sh [LIMIT_S=540] [RUNS_DIR=runs]      log: RUNS_DIR/logs/tracking.log
#   (PYTHON=python3; TRAIN_ARGS are added to the train command, e.g. TRAIN_ARGS="--num-envs 8
#   --iterations 1" for a CPU smoke run)
set -u
limit=${1:-540}
runs=${2:-runs}
python=${PYTHON:-python3}
mkdir -p "$runs/logs"
names="tracking_trot tracking_pace tracking_canter tracking_pronk"
# The time limit is checked between iterations; the kill 60 s later only guards against a hang.
# shellcheck disable=SC2086  # NAMEs and TRAIN_ARGS are word lists
timeout -s TERM $((limit + 60)) "$python" -m experiments.train $names --runs-dir "$runs" --continue \
  --time-limit "$limit" ${TRAIN_ARGS:-} >>"$runs/logs/tracking.log" 2>&1
status=$?
[ $status -eq 0 ] || echo "tracking: exit status $status (see $runs/logs/tracking.log)"
for name in $names; do
  echo "$name: $(grep -E "^$name it |/$name/.* has finished" "$runs/logs/tracking.log" | tail -n 1 | cut -c1-140)"
done
exit $status
